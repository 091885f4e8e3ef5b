# SCARED-like: rigid porcine cadaver abdomen, no deformation, no instruments in view; a robotic
# camera moving between views (SurgT validation case 1, test cases 1-2). Native 1280x1024 at 25 Hz.
video: {width_px: 1280, height_px: 1024, fps_hz: 25, n_frames: 750, spp: 2}
tissue: {texture: abdomen, dome_mm: [6, 14], bumps: 9, roughness: [0.15, 0.35]}
motion: {rigid: true}
tools: {passes_per_min: 0}
camera: {path: robotic, distance_mm: [50, 90], move_s: [1.0, 2.0], hold_s: [0.5, 2.0], move_mm: [20, 40], wander_mm: 25,
         zoom_mm: [-15, 15]}
optics: {vignetting: 0.35, noise_levels: 1.5, auto_exposure: true, exposure_target: 0.42}
