"""The tissue texture library, NAME_{albedo,roughness,bump,vessels}.png, shipped as package data
(`synthsurg.textures` in an installed wheel); `python -m synthsurg.world.make_textures` remakes it."""
