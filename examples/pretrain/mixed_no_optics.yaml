# The `mixed` preset with every image-formation effect after the render off (vignetting, sensor noise,
# auto-exposure, smoke, interlacing, motion blur): the ablation in docs/pretraining.md. Same scenes, rigs,
# motion and tools as `mixed` under the same seed.
mix: [rigid-cadaver, kidney-probe, nephrectomy-lowres, beating-heart, handheld-abdomen]
max_width_px: 400
video: {n_frames: 200}
optics: {vignetting: 0.0, noise_levels: 0.0, auto_exposure: false, smoke: 0.0, interlace: false, motion_blur_px: 0.0}
