# Robotic partial nephrectomy, in-vivo human: deforming tissue, graspers passing and pushing, a
# slowly moving robotic camera (SurgT validation case 3). Native 480x270 at 25 Hz.
video: {width_px: 480, height_px: 270, fps_hz: 25, n_frames: 750, spp: 2}
tissue: {palette: kidney, texture_px: 1024, grid: 140, lobes: 4}
organs: {bowel: 1, fat: 2, fascia: 1}
motion: {breathing_mm: [1.5, 3.0], breathing_slide_mm: [1.5, 3.0]}
tools: {passes_per_min: [10, 16], kind: instruments, jaw_hz: [0.3, 1.0], gauze: 0.3, pass_s: [1.5, 3.0], dwell_s: [1.0, 3.0], height_mm: [1.0, 6.0], touch_fraction: 0.7}
camera: {path: robotic, distance_mm: [50, 80], move_s: [2.0, 4.0], hold_s: [2.0, 5.0], move_mm: [6, 14],
         zoom_mm: [-15, 15]}
optics: {vignetting: 0.4, noise_levels: 3.0, auto_exposure: true, smoke: 0.2}
blood: {bleeds_per_min: [3, 6], streams_per_min: [1, 2]}
truth: {difficult_smoke: 0.182}
