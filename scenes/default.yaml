# Default preset: in-vivo abdominal tissue (breathing, a faint heartbeat), one grasper pass that
# may touch and push the tissue, a robotic camera moving between views and zooming.
# Sized so that `python generate.py --n 50` finishes in about 20 minutes on a 2-core CPU.
video: {width_px: 480, height_px: 270, fps_hz: 25, n_frames: 200, spp: 2}
camera: {path: robotic}
tools: {count: 1, kind: grasper}
