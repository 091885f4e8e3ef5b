# SCARED-like: rigid porcine cadaver abdomen, no deformation, no instruments in view; a robotic
# camera moving between views (SurgT validation case 1, test cases 1-2). Native 1280x1024 at 25 Hz.
# Lobes (bowel loops, fat) lie over the surface: their flanks and creases are depth edges whose look
# changes as the camera moves between views.
video: {width_px: 1280, height_px: 1024, fps_hz: 25, n_frames: 750, spp: 2}
tissue: {texture: peritoneum, grid: 140, dome_mm: [6, 14], bumps: 9, lobes: 4, roughness: [0.15, 0.35]}
# organs: a solid organ (liver), bowel loops, fat and a fascia sheet, each its own mesh and material (they
# cover much of the bed, so the bed is a coarser grid)
organs: {solid: 1, bowel: 3, fat: 1, fascia: 1}
motion: {rigid: true}
tools: {passes_per_min: 0}
camera: {path: robotic, distance_mm: [55, 85], move_s: [1.5, 2.5], hold_s: [0.2, 1.0], move_mm: [15, 25], wander_mm: 12,
         zoom_mm: [-10, 10]}
optics: {vignetting: 0.35, noise_levels: 1.5, auto_exposure: true, exposure_target: 0.42}
