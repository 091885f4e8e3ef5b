"""Tissue maps: they tile, they are what the library script makes, and they are deterministic."""

import numpy as np

from synthsurg.world import make_textures
from synthsurg.world.texture import (MAP_NAMES, PALETTES, frequency_radius, load_maps, periodic_noise, tissue_maps,
                                     vessel_mask)


def seam_step(img: np.ndarray) -> float:
    """Mean |difference| across the wrap-around seam, relative to that between neighbouring columns."""
    a = img.astype(np.float64)
    inner = np.abs(np.diff(a, axis=1)).mean()
    return float(np.abs(a[:, 0] - a[:, -1]).mean() / inner)


def test_maps_tile_without_seams():
    rng = np.random.default_rng(0)
    for img in (periodic_noise(rng, 128), vessel_mask(rng, 128, 6), tissue_maps(rng, 128, PALETTES["kidney"]).albedo):
        assert seam_step(img) < 1.5 and seam_step(np.swapaxes(img, 0, 1)) < 1.5
    # a non-periodic image of the same kind shows its seam: the check can fail
    assert seam_step(np.cumsum(rng.random((128, 128)), axis=1)) > 10


def test_library_is_what_the_script_makes_and_maps_are_deterministic():
    for name in PALETTES:
        made, stored = make_textures.library_maps(name), load_maps(name)
        for m in MAP_NAMES:
            assert np.array_equal(getattr(made, m), getattr(stored, m)), (name, m)
    a, b = (tissue_maps(np.random.default_rng(3), 64, PALETTES["heart"]) for _ in range(2))
    assert np.array_equal(a.albedo, b.albedo) and a.albedo.shape == (64, 64, 3) and a.bump.dtype == np.uint8


def test_recolour_turns_hue_and_scales_saturation():
    from synthsurg.world.texture import TissueMaps, recolour

    grey = np.zeros((2, 2), np.uint8)
    red = TissueMaps(np.full((2, 2, 3), (255, 0, 0), np.uint8), grey, grey, grey)
    assert recolour(red, 0.0, 1.0) is red
    assert np.array_equal(recolour(red, 120.0, 1.0).albedo[0, 0], (0, 255, 0))  # red turned by 120 deg: green
    assert np.array_equal(recolour(red, 0.0, 0.5).albedo[0, 0], (255, 128, 128))  # half the saturation: V (1 - S)
    assert recolour(red, 120.0, 1.0).roughness is grey  # only the albedo changes
    # hues wrap around 360 deg both ways: red turned back by 120 deg is blue, blue (240) on by 150 is yellow (30)
    assert np.array_equal(recolour(red, -120.0, 1.0).albedo[0, 0], (0, 0, 255))
    blue = TissueMaps(np.full((2, 2, 3), (0, 0, 255), np.uint8), grey, grey, grey)
    assert np.array_equal(recolour(blue, 150.0, 1.0).albedo[0, 0], (255, 128, 0))


def test_vessels_and_recolouring_in_one_pass_are_the_two_in_turn():
    """with_vessels(..., hue_deg, saturation), the blocks painting and recolouring in one pass, gives the bytes of
    with_vessels then recolour over the whole albedo, for more vessels, fewer and the same number."""
    from synthsurg.world.texture import recolour, with_vessels

    liver = load_maps("liver")
    colour = PALETTES["liver"].vessel
    for density in (0.6, 1.0, 1.4):
        fused = with_vessels(liver, colour, density, np.random.default_rng(2), -25.0, 1.2)
        apart = recolour(with_vessels(liver, colour, density, np.random.default_rng(2)), -25.0, 1.2)
        assert fused.albedo.tobytes() == apart.albedo.tobytes() and fused.roughness is liver.roughness
    assert not np.array_equal(fused.albedo, liver.albedo)


def test_the_vessel_layer_is_what_the_albedo_was_painted_with():
    """Two palettes alike but for a white and a black vessel colour draw the same texture but for the vessels'
    paint: their albedos differ by 0.9 x the layer in every channel (to the rounding of three byte values)."""
    from dataclasses import replace

    white, black = (tissue_maps(np.random.default_rng(1), 64, replace(PALETTES["kidney"], vessel=c))
                    for c in ((1.0, 1.0, 1.0), (0.0, 0.0, 0.0)))
    assert np.array_equal(white.vessels, black.vessels) and white.vessels.max() > 200
    diff = white.albedo.astype(float) - black.albedo.astype(float)
    assert np.abs(diff - 0.9 * white.vessels[..., None]).max() <= 1.5


def test_vessel_patches_cover_their_share_and_tile():
    from synthsurg.world.texture import vessel_patches

    for share in (0.25, 0.5):
        w = vessel_patches(np.random.default_rng(0), 256, share)
        assert w.min() == 0.0 and w.max() == 1.0 and abs(w.mean() - share) < 0.03
        assert seam_step(w) < 1.5 and seam_step(w.T) < 1.5


def test_with_vessels_paints_a_turned_shifted_copy_of_the_layer_and_nothing_else():
    from synthsurg.world.texture import TissueMaps, with_vessels

    layer = np.zeros((64, 64), np.uint8)
    layer[:, 10] = 255  # one vertical vessel
    grey = np.full((64, 64, 3), 200, np.uint8)
    grey[:, 10] = 20  # painted black: 200 x (1 - 0.9)
    maps = TissueMaps(grey, layer, layer, layer)
    assert with_vessels(maps, (0.0, 0.0, 0.0), 1.0, np.random.default_rng(0)) is maps
    out = with_vessels(maps, (0.0, 0.0, 0.0), 2.0, np.random.default_rng(0))
    assert out.roughness is maps.roughness and out.bump is maps.bump and out.vessels is maps.vessels
    changed = np.argwhere(((out.albedo != 200) & (maps.albedo == 200)).any(axis=2))
    turned = len(np.unique(changed[:, 0])) == 1  # turned by 90 or 270 degrees: a row; by 180: a column
    line = changed[:, 0] if turned else changed[:, 1]
    assert len(np.unique(line)) == 1 and len(changed) > 32  # one line, painted over most of it at density 2
    # painted black with weight 0.9 x the patch weight, which is at least 0.5 at density 2: 200 x (1 - 0.45) at most
    assert out.albedo[tuple(changed.T)].max() <= 110 and out.albedo.min() >= 2  # 20 x (1 - 0.9) where they cross
    assert (out.albedo[:, 10] != maps.albedo[:, 10]).any(axis=1).sum() <= 1  # the vessel that was there stays
    # density 0: the vessel's paint is taken off over patches covering all of it (weights 0.5 to 1): the column
    # back to at least 200 x (1 - 0.9 x 0.5), the rest untouched
    bare = with_vessels(maps, (0.0, 0.0, 0.0), 0.0, np.random.default_rng(0)).albedo
    assert bare[:, 10].min() >= 110 and bare[:, 10].max() <= 200 and (bare[:, 10] == 200).mean() > 0.5
    assert np.array_equal(np.delete(bare, 10, axis=1), np.delete(maps.albedo, 10, axis=1))


def test_lobules_peak_at_their_centres_and_tile():
    from synthsurg.world.texture import lobules

    cells = lobules(np.random.default_rng(0), 64, 16)
    assert cells.shape == (64, 64) and cells.max() == 1.0 and 0 <= cells.min() < 0.5
    assert (cells == 1.0).sum() <= 16  # 1 only at the centres (fewer if two fall on one pixel)
    # a lobule straddling the edge continues on the other side: rolling the tile changes nothing there
    seam = np.abs(cells[:, 0] - cells[:, -1]).max()
    inner = np.abs(np.diff(cells, axis=1)).max()
    assert seam <= inner + 1e-6


def test_grain_zero_leaves_only_the_mottle():
    """No vessels, fat or blood and no grain: the albedo is the mucosa colour times (0.5 + 0.7 mottle), the
    mottle being the first noise drawn from the generator."""
    from dataclasses import replace

    pal = replace(PALETTES["peritoneum"], vessels=0, fat_amount=0.0, blood_amount=0.0, grain=0.0, violet=0.0,
                  patchy=0.0)
    got = tissue_maps(np.random.default_rng(5), 64, pal).albedo
    mottle = periodic_noise(np.random.default_rng(5), 64, 1.6, 2)
    want = np.clip(np.array(pal.mucosa, np.float32) * (0.5 + 0.7 * mottle[..., None]) * 255 + 0.5, 0, 255)
    assert np.array_equal(got, want.astype(np.uint8))


def test_sharp_widens_capillaries_only_where_their_width_rounds_up():
    def ink(size, sharp):  # the blur keeps a mask's sum: it measures line width times length
        return vessel_mask(np.random.default_rng(2), size, 1, 16, 1.0, sharp).sum()

    # capillaries are size / 512 texels wide, 1.4x that when sharp; the line width rounds to whole texels
    assert np.isclose(ink(512, 1.0), ink(512, 0.0), rtol=1e-5)  # 1.4 rounds to 1, as 1 does: the same lines
    assert 1.5 < ink(640, 1.0) / ink(640, 0.0) < 2.0  # 1.25 -> 1 texel, 1.75 -> 2: the capillaries (most of the
    # ink beside one larger tree, where they overlap it or each other) double in width


def test_sharp_vessels_have_crisper_edges_and_violet_patches_turn_blue():
    import cv2 as cv
    from dataclasses import replace

    soft, crisp = (vessel_mask(np.random.default_rng(2), 256, 4, 4, 1.0, s) for s in (0.0, 1.0))
    assert np.abs(np.diff(crisp, axis=1)).max() > 1.5 * np.abs(np.diff(soft, axis=1)).max()
    assert np.corrcoef(soft.ravel(), crisp.ravel())[0, 1] > 0.8  # the same trees, only their edges differ

    def mean_b(violet):
        albedo = tissue_maps(np.random.default_rng(1), 128, replace(PALETTES["peritoneum"], violet=violet)).albedo
        return cv.cvtColor(albedo.astype(np.float32) / 255, cv.COLOR_RGB2Lab)[..., 2].mean()

    assert mean_b(0.6) < mean_b(0.0) - 1  # CIELAB b*: violet-grey patches move the tissue towards blue


def test_lines_folded_from_their_bounding_box_are_the_lines_drawn_on_the_whole_canvas_folded():
    """The vessels' lines lie on a 3 x 3 canvas of tiles: each drawn on its bounding box and folded onto the
    tile is the whole canvas drawn, then folded (the maximum over its 9 tiles)."""
    import cv2 as cv

    from synthsurg.world.texture import _draw_max

    lines = [np.array([[40, 44], [60, 70], [50, 50]], np.int32),  # inside the middle tile
             np.array([[20, 40], [70, 50]], np.int32),  # across three tiles
             np.array([[80, 50], [100, 20]], np.int32),  # leaves the canvas on the right: clipped there
             np.array([[3, 30], [20, 31]], np.int32),  # its box reaches the left edge (thickness 1) or past it
             np.array([[40, 95], [90, 95]], np.int32)]  # on the canvas's bottom row
    for thickness in (1, 3):
        tile = np.full((32, 32), 0.2, np.float32)
        canvas = np.zeros((96, 96), np.float32)
        for line in lines:
            layer = np.zeros_like(canvas)
            cv.polylines(layer, [line], False, 1.0, thickness=thickness, lineType=cv.LINE_AA)
            canvas = np.maximum(canvas, 0.7 * layer)
            _draw_max(tile, line, thickness, 0.7)
        expected = np.maximum(0.2, canvas.reshape(3, 32, 3, 32).max(axis=(0, 2)))
        assert np.array_equal(tile, expected) and (expected > 0.2).sum() > 60 * thickness


def test_taking_vessels_off_leaves_the_albedo_outside_its_patches_even_where_a_byte_was_clipped():
    from synthsurg.world.texture import TissueMaps, vessel_patches, with_vessels

    layer = np.full((64, 64), 128, np.uint8)  # half a vessel's paint everywhere
    albedo = np.zeros((64, 64, 3), np.uint8) + np.array([255, 100, 100], np.uint8)  # red clipped at 255
    maps = TissueMaps(albedo, layer, layer, layer)
    out = with_vessels(maps, (0.72, 0.2, 0.22), 0.5, np.random.default_rng(0)).albedo
    w = vessel_patches(np.random.default_rng(0), 64, 0.5)  # the patches it drew
    assert (w == 0).any() and (w == 1).any()
    assert np.array_equal(out[w == 0], albedo[w == 0])  # the rest is 1.23 in red there, not clipped to 1
    # where all of the paint comes off: green (100/255 - 0.9 x 0.502 x 0.2) / (1 - 0.9 x 0.502) x 255 = 140.4, blue 136.2
    assert np.all(out[w == 1] == [255, 140, 136])


def test_frequency_radius_is_each_bins_cycles_per_tile_and_shared_read_only():
    # fftfreq(4) * 4 = (0, 1, -2, -1): bin (i, j) lies sqrt(f_i^2 + f_j^2) cycles from the origin
    f = [0, 1, -2, -1]
    assert np.array_equal(frequency_radius(4), [[np.hypot(a, b) for b in f] for a in f])
    assert frequency_radius(4) is frequency_radius(4) and not frequency_radius(4).flags.writeable


def test_noise_is_the_real_part_of_the_inverse_fft_of_its_spectrum_to_the_last_bit():
    """The noise as its docstring defines it, written out plainly (np.exp of the phases, ifft2): the same bits
    as periodic_noise's (cos and sin, in blocks of rows and columns)."""
    size, slope, lowest = 64, 1.7, 3
    r = np.random.default_rng(9).random((size, size))
    f = np.fft.fftfreq(size) * size
    k = np.hypot(*np.meshgrid(f, f, indexing="ij"))
    amp = np.where(k < lowest, 0.0, 1 / np.maximum(k, 1) ** slope)
    x = np.fft.ifft2(np.exp(2j * np.pi * r) * amp).real.astype(np.float32)
    want = (x - x.min()) / (x.max() - x.min())
    assert periodic_noise(np.random.default_rng(9), size, slope, lowest).tobytes() == want.tobytes()
