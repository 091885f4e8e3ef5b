# In-vivo porcine abdomen seen through a handheld laparoscope (tremor, drift), with instruments
# touching and pushing the tissue (SurgT test case 5). Native 720x288 at 25 Hz.
video: {width_px: 720, height_px: 288, fps_hz: 25, n_frames: 750, spp: 2}
tissue: {texture: peritoneum, grid: 140, lobes: 4}
organs: {solid: 1, bowel: 3, fat: 1, fascia: 1}
motion: {breathing_mm: [2.0, 4.0]}
tools: {passes_per_min: [4, 8], kind: instruments, jaw_hz: [0.3, 1.0], gauze: 0.3, pass_s: [2.0, 4.0], dwell_s: [0.5, 2.0], height_mm: [0.5, 4.0], touch_fraction: 1.0,
        push_mm: [2.0, 4.0], offset_mm: [0, 4]}
camera: {path: handheld, distance_mm: [45, 75], tremor_deg: 0.4, drift_mm: 12.0}
blood: {bleeds_per_min: [1, 3], hold_s: [1, 3], streams_per_min: [1, 2]}
# two keypoints drawn per kept one, the clearer over the video kept: a drifting hand hides points behind
# the organs' flanks at times, and an annotator picks one they can follow (docs/presets.md)
truth: {difficult_motion_px: 12, span_gap_frames: 3, draw_candidates: 2}
optics: {vignetting: 0.35, noise_levels: 2.5, auto_exposure: true}
