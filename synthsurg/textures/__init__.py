"""The tissue texture library, NAME_{albedo,roughness,bump,vessels}.png, shipped as package data (make_textures.py)."""
