# The default: each case drawn (from the seed) among the SurgT-like case presets (case 13: suturing),
# each scaled down from its native resolution to at most 400 px wide, 200 frames per video, so that
# `python generate.py --n 50` is a short job on a CPU (docs/performance.md).
mix: [rigid-cadaver, kidney-probe, nephrectomy-lowres, beating-heart, handheld-abdomen]
# the main job's last case (its last two videos) is a suturing scene: none of the SurgT-like presets
# brings a needle and thread over the keypoint (event n_o) or fast image motion (f); with it every
# event type of the taxonomy occurs in `generate.py --n 50` (docs/presets.md)
cases: {13: suturing}
max_width_px: 400
video: {n_frames: 200}
