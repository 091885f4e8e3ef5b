# Default preset: in-vivo abdomen (a liver-like organ, bowel loops, fat and fascia on the peritoneum;
# breathing, a faint heartbeat), graspers passing that
# may touch and push the tissue, a robotic camera moving between views and zooming.
video: {width_px: 480, height_px: 270, fps_hz: 25, n_frames: 200, spp: 2}
tissue: {texture: peritoneum, grid: 140}
organs: {solid: 1, bowel: 2, fat: 1, fascia: 1}
camera: {path: robotic}
tools: {kind: instruments, jaw_hz: [0.3, 1.0]}
