"""The point-tracking pretraining study on synthsurg video: see README.md and docs/pretraining.md."""
