# TECAB beating heart, in-vivo human, static camera over periodically deforming myocardium
# (SurgT test case 4). Native 360x288 at 25 Hz.
video: {width_px: 360, height_px: 288, fps_hz: 25, n_frames: 750, spp: 2}
tissue: {texture: heart, dome_mm: [12, 20], bumps: 4, roughness: [0.06, 0.2], bump_mm: 0.3}
# epicardial fat along the heart's surface, fixed to it (no slide of its own: a sliding lobule would cover and
# uncover the surface beside it with every breath)
organs: {fat: 2, fat_radius_mm: [2, 4], spread_mm: 20, slide_mm: [0, 0]}
motion: {breathing_mm: [0.3, 0.8], breathing_slide_mm: [0.2, 0.5], heartbeat_hz: [1.0, 1.4], heartbeat_mm: [5.0, 7.0],
         heartbeat_lateral_mm: [2.0, 3.5]}
tools: {passes_per_min: 0}
rig: {hfov_deg: [50, 60]}
camera: {path: static, distance_mm: [30, 45]}
optics: {vignetting: 0.5, noise_levels: 4.0}
