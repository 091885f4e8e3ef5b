"""The scene presets, NAME.yaml, shipped as package data (`synthsurg.scenes` in an installed wheel)."""
