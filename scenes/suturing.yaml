# Robotic suturing (renorrhaphy-like), in-vivo: a needle driver sets stitches beside the target, its
# needle and thread crossing over it (event n_o), and the camera is repositioned in quick jerks
# between stitches (event f). Not a SurgT case: it brings the needle and fast-motion events into the
# mixed main job. 480x270 at 25 Hz, as the da Vinci low-resolution cases.
video: {width_px: 480, height_px: 270, fps_hz: 25, n_frames: 750, spp: 2}
tissue: {texture: kidney, grid: 100, dome_mm: [10, 18], bumps: 5}
organs: {fat: 1}
motion: {breathing_mm: [1.5, 3.0], breathing_slide_mm: [1.0, 2.0]}
tools: {passes_per_min: [18, 24], kind: needle_driver, pass_s: [1.0, 2.0], dwell_s: [0.8, 1.5], height_mm: [0.5, 1.5],
        offset_mm: [0, 1], touch_fraction: 0.5, sweep_deg: [60, 120]}
camera: {path: robotic, distance_mm: [50, 70], move_s: [0.3, 0.5], hold_s: [1.0, 2.5], move_mm: [12, 20],
         zoom_mm: [-10, 10]}
optics: {vignetting: 0.4, noise_levels: 3.0, auto_exposure: true}
