# In-vivo porcine kidney boundary with an ultrasound probe sweeping over the target and fast camera
# distance changes (SurgT validation case 2, test case 3). Native 1280x1024 at 30 Hz, interlaced.
video: {width_px: 1280, height_px: 1024, fps_hz: 30, n_frames: 900, spp: 2}
tissue: {texture: kidney, dome_mm: [10, 18], bumps: 5, bump_height_mm: [-3, 6]}
# perirenal fat and fascia lying over the kidney's surface
organs: {fat: 2, fascia: 1}
motion: {breathing_mm: [1.0, 2.5], heartbeat_mm: [0.0, 0.3]}
tools: {passes_per_min: [6, 10], kind: probe, shaft_radius_mm: 4.0, pass_s: [2.0, 4.0], height_mm: [0.5, 3.0],
        touch_fraction: 0.6, sweep_deg: [0, 40]}
camera: {path: robotic, distance_mm: [55, 95], move_s: [0.6, 1.2], hold_s: [0.2, 1.0], move_mm: [6, 16],
         zoom_mm: [-30, 30]}
blood: {bleeds_per_min: [1, 3], hold_s: [1, 3]}
optics: {vignetting: 0.3, noise_levels: 2.0, interlace: true, auto_exposure: true}
