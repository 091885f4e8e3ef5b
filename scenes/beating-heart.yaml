# TECAB beating heart, in-vivo human, static camera over periodically deforming myocardium
# (SurgT test case 4). Native 360x288 at 25 Hz.
video: {width_px: 360, height_px: 288, fps_hz: 25, n_frames: 750, spp: 2}
tissue: {texture_px: 1024, dome_mm: [12, 20], bumps: 4, vessels: 18, roughness: [0.08, 0.15]}
motion: {breathing_mm: [0.3, 0.8], heartbeat_hz: [1.0, 1.4], heartbeat_mm: [2.0, 3.5]}
tools: {count: 0}
camera: {path: static, distance_mm: [45, 65]}
optics: {vignetting: 0.5, noise_levels: 4.0}
