"""Unsupervised deep tracking (UDT-style) pretrained on synthsurg video: see README.md."""
