"""Worked examples built on synthsurg (not part of the installed package; run from the repository root)."""
