"""Procedural tissue appearance: albedo (mottled mucosa, a vessel network, fat, blood staining), a
roughness map (wet film: sharp highlights; dry tissue: broad ones), a bump map (fine relief) and the vessel
layer painted into the albedo (so that a video can paint more of it: `with_vessels`).

Every map tiles (noise is synthesised on a torus by FFT, vessels wrap around the edges), so a video
can place a library texture at its own offset and rotation. Deterministic from the generator.
synthsurg/world/make_textures.py writes the committed library (textures/NAME_{albedo,roughness,bump,vessels}.png).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, replace
from pathlib import Path

import cv2 as cv
import numpy as np

from synthsurg.spec import MAP_NAMES, TEXTURES_DIR
from synthsurg.world.blocks import in_blocks


@dataclass(frozen=True)
class Palette:
    """Colours as sRGB fractions; amounts in [0, 1]."""

    mucosa: tuple[float, float, float]
    vessel: tuple[float, float, float]
    fat: tuple[float, float, float]
    fat_amount: float
    blood_amount: float
    vessels: int
    wet: float  # share of the surface under a wet film
    capillaries: int = 16  # fine capillaries per vessel tree
    vessel_width: float = 1.0  # calibre of the vessel trees, times
    patchy: float = 0.0  # 0: vessels everywhere; towards 1: they thin out over large patches of the organ
    lobular: float = 0.0  # fat lobules (bright, rounded) separated by darker septa, over the whole texture
    even: bool = False  # less mottled than mucosa (fat, fascia)
    grain: float = 1.0  # amount of the mm-scale colour grain (0: smooth serosa)
    violet: float = 0.0  # share of the surface under violet-grey patches (thin serosa over dark tissue)
    sharp: float = 0.0  # towards 1: crisper vessels (less blur) and capillaries drawn up to 1.4x wider, as on real serosa


PALETTES = {  # after the real clip: smooth pale serosa under sharp red capillaries, violet-grey patches, cream fat
    "abdomen": Palette((0.86, 0.60, 0.63), (0.70, 0.10, 0.14), (0.93, 0.86, 0.72), 0.2, 0.2, 8, 0.6),
    # kidney capsule and epicardium: smooth, a few large vessels over a sharp capillary net
    "kidney": Palette((0.74, 0.46, 0.56), (0.45, 0.03, 0.12), (0.94, 0.86, 0.72), 0.2, 0.2, 8, 0.7, capillaries=12,
                      grain=0.3, violet=0.3, sharp=0.8),
    "heart": Palette((0.78, 0.42, 0.52), (0.45, 0.04, 0.13), (0.95, 0.88, 0.76), 0.3, 0.15, 7, 0.8, capillaries=12,
                     grain=0.35, violet=0.3, sharp=0.8),
    # the solid organ: smooth, glossy, sparse large vessels whose density varies over the organ
    "liver": Palette((0.50, 0.23, 0.30), (0.34, 0.05, 0.10), (0.82, 0.70, 0.55), 0.05, 0.25, 5, 0.8, capillaries=5,
                     vessel_width=1.8, patchy=0.7, sharp=0.6),
    # bowel serosa: salmon pink, vessels running across it over a fine net, a little fat
    "bowel": Palette((0.90, 0.58, 0.66), (0.52, 0.05, 0.16), (0.95, 0.86, 0.70), 0.08, 0.1, 6, 0.8, capillaries=14,
                     patchy=0.3, even=True, violet=0.25, sharp=0.8),
    # fat: cream-white lobules, few vessels, drier
    "fat": Palette((0.95, 0.88, 0.80), (0.70, 0.22, 0.28), (0.97, 0.92, 0.86), 0.0, 0.03, 2, 0.45, capillaries=3,
                   vessel_width=0.8, patchy=0.6, lobular=1.0, even=True),
    # fascia and peritoneum: thin whitish sheets with fine vessels
    "fascia": Palette((0.93, 0.78, 0.82), (0.72, 0.20, 0.22), (0.95, 0.90, 0.80), 0.05, 0.03, 3, 0.5, capillaries=12,
                      vessel_width=0.6, patchy=0.5, even=True, sharp=0.8),
    # the bed under the organs: pale pink peritoneum, vessels in patches
    "peritoneum": Palette((0.90, 0.66, 0.72), (0.50, 0.03, 0.13), (0.95, 0.88, 0.78), 0.1, 0.1, 8, 0.8, capillaries=16,
                          patchy=0.4, grain=0.15, violet=0.45, sharp=1.0),
}


@dataclass(frozen=True, eq=False)
class TissueMaps:
    albedo: np.ndarray  # sRGB uint8 (H, W, 3), RGB
    roughness: np.ndarray  # uint8 (H, W): 0 wet film ... 255 dry tissue (the renderer's blend weight)
    bump: np.ndarray  # uint8 (H, W): relief height, 0 low ... 255 high
    vessels: np.ndarray  # uint8 (H, W): the vessel layer, 255: the albedo there is 0.9 the vessel colour


def byte(x: np.ndarray) -> np.ndarray:
    """Fractions in [0, 1] as rounded uint8 code values (clipped), in blocks on the process's cores."""
    out = np.empty(x.shape, np.uint8)
    flat, out_flat = x.reshape(-1), out.reshape(-1)
    in_blocks(lambda r: _code(flat[r], out_flat[r]), len(flat), 1 << 16)
    return out


def _code(x: np.ndarray, out: np.ndarray) -> None:
    """out (uint8) = byte(x), on this thread."""
    y = x * 255
    y += 0.5
    out[...] = np.clip(y, 0, 255, out=y)  # the cast truncates, as astype does


@functools.lru_cache(maxsize=4)
def frequency_radius(size: int) -> np.ndarray:
    """(size, size) read-only: each FFT bin's frequency in cycles per tile, made once per size (a fifth of
    periodic_noise's time). A video draws noise of up to three sizes (its texture, the vessel patches', its blood
    map's): all of them stay cached."""
    f = np.fft.fftfreq(size) * size
    k = np.hypot(*np.meshgrid(f, f, indexing="ij"))
    k.setflags(write=False)
    return k


def periodic_noise(rng: np.random.Generator, size: int, slope: float = 2.0, lowest: int = 2) -> np.ndarray:
    """Tileable fractal noise in [0, 1]: random phases, amplitude ~ 1 / frequency^slope, no
    frequencies below `lowest` cycles per tile. On the process's cores (blocks.in_blocks)."""
    k = frequency_radius(size)
    phase = rng.random((size, size))
    phase *= 2 * np.pi
    spectrum = np.empty((size, size), complex)  # a 1024 px noise's arrays are 16 MB each: made once, filled in place

    def rows(r: slice) -> None:  # the amplitude times e^(i phase), then the inverse FFT along the rows (ifft2's first)
        amp = np.maximum(k[r], 1)
        amp **= slope  # the operator: numpy takes its shortcuts for it (** 2 is a square)
        np.divide(1.0, amp, out=amp)
        amp[k[r] < lowest] = 0.0
        np.cos(phase[r], out=spectrum.real[r])  # cos + i sin: the values np.exp gives a pure imaginary, in half the time
        np.sin(phase[r], out=spectrum.imag[r])
        spectrum[r] *= amp
        np.fft.ifft(spectrum[r], axis=1, out=spectrum[r])

    in_blocks(rows, size)
    del phase
    in_blocks(lambda c: np.fft.ifft(spectrum[:, c], axis=0, out=spectrum[:, c]), size)
    x = spectrum.real.astype(np.float32)
    del spectrum
    return stretch(x)


def stretch(x: np.ndarray) -> np.ndarray:
    """x scaled in place to [0, 1] (x - min over max - min; 0 where x is constant)."""
    x -= x.min()
    x /= max(float(x.max()), 1e-9)
    return x


def contrast(x: np.ndarray, gain: float) -> np.ndarray:
    """x's deviations from its mean times gain, around 0.5, clipped to [0, 1]."""
    return np.clip(0.5 + gain * (x - x.mean()), 0, 1)


def vessel_mask(rng: np.random.Generator, size: int, count: int, capillaries: int = 16, width: float = 1.0,
                sharp: float = 0.0) -> np.ndarray:
    """Branching, meandering vessels in [0, 1], wrapping around the tile's edges: `count` trees of
    varied calibre (times `width`) and depth (contrast), over `capillaries` times as many finer capillaries
    (`sharp` widens them by up to 1.4x before their line width rounds to whole texels, and cuts the
    size-dependent part of every vessel's edge blur by up to 70 %: crisp lines that stay visible a pixel
    wide at the working distance)."""
    mask = np.zeros((size, size), np.float32)  # the 3 x 3 canvas the lines are drawn on, folded onto one tile
    trees = [(rng.uniform(0, size, 2), rng.uniform(0, 2 * np.pi), rng.uniform(1.5, 7.0) * size / 512 * width, 0,
              rng.uniform(0.4, 1.0)) for _ in range(count)]
    trees += [(rng.uniform(0, size, 2), rng.uniform(0, 2 * np.pi), (1 + 0.4 * sharp) * size / 512, 2,
               rng.uniform(0.5, 0.9))
              for _ in range(capillaries * count)]
    stack = trees
    step = 6 * size / 512
    while stack:
        p, ang, width, depth, strength = stack.pop()
        x, y = p  # in Python floats: the same arithmetic as numpy's (and libm's cos and sin), a fraction of its time
        pts = [(x, y)]
        for _ in range(int(rng.integers(20, 60))):
            ang += rng.normal(0, 0.25)
            x, y = x + step * math.cos(ang), y + step * math.sin(ang)
            pts.append((x, y))
            if depth < 3 and rng.random() < 0.04:
                stack.append(((x, y), ang + rng.choice([-1, 1]) * rng.uniform(0.4, 1.0), width * 0.6, depth + 1,
                              strength * 0.8))
        line = np.array(pts)
        line -= np.floor(line[0] / size) * size  # start inside the middle tile of the 3 x 3 canvas
        _draw_max(mask, np.round(line + size).astype(np.int32), max(1, int(round(width))), strength)
    sigma = (1 - 0.7 * sharp) * 0.8 * size / 512 + 0.3
    pad = min(size, 4 * int(np.ceil(sigma)) + 4)  # past the kernel's reach: the blur of a tiling mask
    return cv.GaussianBlur(np.pad(mask, pad, mode="wrap"), (0, 0), sigma)[pad:pad + size, pad:pad + size]


def _draw_max(tile: np.ndarray, line_px: np.ndarray, thickness: int, strength: float) -> None:
    """tile (size, size) = max(tile, strength x the anti-aliased polyline) folded onto it, the polyline on a 3 x 3
    canvas of tiles: drawn on a layer of its bounding box only (the same pixels as a layer the canvas's size, a
    fraction of its cost and memory); a line that leaves the canvas is drawn on the whole of it, so OpenCV
    clips it as before."""
    size = tile.shape[0]
    pad = thickness + 2
    lo = line_px.min(axis=0) - pad
    hi = line_px.max(axis=0) + pad + 1
    if lo.min() < 0 or hi.max() > 3 * size:
        lo, hi = np.zeros(2, line_px.dtype), np.full(2, 3 * size, line_px.dtype)
    layer = np.zeros((hi[1] - lo[1], hi[0] - lo[0]), tile.dtype)
    cv.polylines(layer, [line_px - lo], False, 1.0, thickness=thickness, lineType=cv.LINE_AA)
    layer *= strength
    for y0, y1 in _tile_spans(int(lo[1]), int(hi[1]), size):  # the layer's pieces in each tile of the canvas
        for x0, x1 in _tile_spans(int(lo[0]), int(hi[0]), size):
            window = tile[y0 % size:(y0 % size) + y1 - y0, x0 % size:(x0 % size) + x1 - x0]
            np.maximum(window, layer[y0 - lo[1]:y1 - lo[1], x0 - lo[0]:x1 - lo[0]], out=window)


def _tile_spans(start: int, stop: int, size: int) -> list[tuple[int, int]]:
    """[start, stop) cut where it crosses a multiple of size."""
    cuts = [start, *range((start // size + 1) * size, stop, size), stop]
    return list(zip(cuts[:-1], cuts[1:]))


def lobules(rng: np.random.Generator, size: int, count: int) -> np.ndarray:
    """Tiling lobules in [0, 1]: 1 at `count` random centres, falling to 0 at the septa between them
    (distance to the nearest centre, over its typical spacing)."""
    seeds = np.ones((3 * size, 3 * size), np.uint8)
    pts = rng.uniform(0, size, (count, 2)).astype(np.int64)
    for dy in (0, size, 2 * size):
        for dx in (0, size, 2 * size):
            seeds[pts[:, 1] + dy, pts[:, 0] + dx] = 0
    dist = cv.distanceTransform(seeds, cv.DIST_L2, 5)[size:2 * size, size:2 * size]
    spacing = size / np.sqrt(count)
    return np.clip(1 - (dist / (0.8 * spacing)) ** 2, 0, 1).astype(np.float32)


# a cotton thread's sRGB colour, and how dark the open weave between threads is against it: dry, and soaked
# with blood (the gaps fill with it, so they darken less)
GAUZE_DRY = ((0.93, 0.93, 0.90), 0.72)
GAUZE_SOAKED = ((0.48, 0.05, 0.06), 0.78)


def gauze_albedo(look: tuple = GAUZE_DRY, size: int = 256, period_px: int = 8) -> np.ndarray:
    """A gauze swab's sRGB uint8 albedo (tiling once over the swab): threads of the look's colour crossing every
    period_px, the open weave between them darker by its gap factor."""
    colour, gap = look
    i = np.arange(size)
    thread = np.abs(((i % period_px) - period_px / 2) / (period_px / 2))  # 1 on a thread, 0 between
    weave = np.maximum.outer(thread, thread) ** 2
    return byte(np.array(colour, np.float32) * (gap + (1 - gap) * weave[..., None]))


def recolour(maps: TissueMaps, hue_deg: float, saturation: float) -> TissueMaps:
    """The maps with the albedo's hue turned by hue_deg and its saturation scaled (domain randomisation)."""
    return with_vessels(maps, (0.0, 0.0, 0.0), 1.0, None, hue_deg, saturation)


def _turned(rgb8: np.ndarray, hue_deg: float, saturation: float) -> np.ndarray:
    """(rows, W, 3) sRGB uint8 with the hue turned by hue_deg and the saturation scaled, on this thread."""
    fractions = rgb8.astype(np.float32, order="C")
    fractions /= 255
    hsv = cv.cvtColor(fractions, cv.COLOR_RGB2HSV)  # H in degrees
    del fractions
    h, s = hsv[..., 0], hsv[..., 1]
    h += hue_deg
    below, above = h < 0, h >= 360  # h % 360 of numpy (the same bits), in a fraction of its time
    np.add(h, 360, out=h, where=below)
    np.subtract(h, 360, out=h, where=above)
    s *= saturation
    np.clip(s, 0, 1, out=s)
    out = np.empty(hsv.shape, np.uint8)
    _code(cv.cvtColor(hsv, cv.COLOR_HSV2RGB), out)
    return out


def vessel_patches(rng: np.random.Generator, size: int, share: float) -> np.ndarray:
    """(size, size) weights in [0, 1] that tile: soft-edged patches, a few per tile, covering about `share`
    of it (the noise's share quantile is their edge's middle)."""
    return _patches(*_patch_noise(rng, size, share))


def _patch_noise(rng: np.random.Generator, size: int, share: float) -> tuple[np.ndarray, float]:
    """vessel_patches' noise and its share quantile. Drawn at an eighth of the size where that divides it and
    the size is at least 64, and enlarged across the wrap-around so the patches tile too."""
    step = 8 if size % 8 == 0 and size >= 64 else 1
    noise = periodic_noise(rng, size // step, 2.0, 2)
    if step > 1:
        big = cv.resize(np.pad(noise, 1, mode="wrap"), (size + 2 * step,) * 2, interpolation=cv.INTER_LINEAR)
        noise = big[step:step + size, step:step + size]
    return noise, float(np.quantile(noise, share))


def _patches(noise: np.ndarray, edge: float) -> np.ndarray:
    """The patches' weights over (part of) their noise: 1 well under the edge value, 0 well over it."""
    return np.clip((edge - noise) * 20 + 0.5, 0, 1)


def with_vessels(maps: TissueMaps, colour: tuple[float, float, float], density: float,
                 rng: np.random.Generator | None, hue_deg: float = 0.0, saturation: float = 1.0) -> TissueMaps:
    """The maps with about `density` times their vessels per area (domain randomisation; density in [0, 2]),
    in soft patches, so the density also varies within an organ; then recoloured by hue_deg and saturation
    (recolour). Only the albedo changes (the vessels' relief stays); it still tiles. density 1, hue_deg 0 and
    saturation 1: the maps themselves.
    - Above 1: a copy of their vessel layer, turned by a multiple of 90 degrees and shifted, painted in the
      vessel colour over patches covering density - 1 of the tile.
    - Below 1: the layer's paint taken off over patches covering 1 - density of it. The albedo was painted
      as rest x (1 - 0.9 layer) + 0.9 layer x colour, so the rest is recovered (to about 5 byte levels where
      the layer is near 1; fat's septa, drawn over its vessels, are not undone). Outside the patches the
      albedo is what it was: the rest is not clipped above 1 (where the painted byte was clipped at 255).
    The vessels are painted and coded to bytes, and the bytes recoloured, block by block of rows (in_blocks):
    the same bytes as the whole albedo painted, then recoloured."""
    turn = hue_deg != 0 or saturation != 1
    if density == 1 and not turn:
        return maps
    size = maps.albedo.shape[0]
    colour = rgb(colour)
    if density > 1:  # painted over patches; np.roll keeps rot90's transposed layout, slow to combine row-wise
        copy = np.ascontiguousarray(np.roll(np.rot90(maps.vessels, int(rng.integers(1, 4))),
                                            tuple(int(i) for i in rng.integers(0, size, 2)), (0, 1)))
    if density != 1:
        noise, edge = _patch_noise(rng, size, abs(density - 1))
    out = np.empty_like(maps.albedo)

    def repaint(r: slice) -> None:
        rgb8 = maps.albedo[r]
        if density != 1:
            im = rgb8.transpose(2, 0, 1).astype(np.float32)  # planar, as tissue_maps paints it
            im /= 255
            patches = _patches(noise[r], edge)
            if density > 1:
                weight = 0.9 * (copy[r].astype(np.float32) / 255) * patches
            else:  # the layer's paint kept outside patches, and taken off inside them
                lay = maps.vessels[r].astype(np.float32) / 255
                weight = 0.9 * lay * (1 - patches)
                im -= 0.9 * lay * colour  # the rest, under the layer's paint
                im /= 1 - 0.9 * lay
                np.maximum(im, 0, out=im)
            im *= 1 - weight
            im += colour * weight
            rgb8 = np.empty(im.shape, np.uint8)
            _code(im, rgb8)
            rgb8 = rgb8.transpose(1, 2, 0)
        out[r] = _turned(rgb8, hue_deg, saturation) if turn else rgb8

    in_blocks(repaint, size)
    return replace(maps, albedo=out)


def tissue_maps(rng: np.random.Generator, size: int, palette: Palette) -> TissueMaps:
    mottle = periodic_noise(rng, size, 1.6, 2)
    fine = contrast(periodic_noise(rng, size, 1.5, size // 32), 2.0)  # mm-scale colour grain (palette.grain)
    relief_noise = periodic_noise(rng, size, 1.5, size // 64)  # relief: coarser than the colour grain, no glitter
    fat = np.clip((periodic_noise(rng, size, 2.0, 2) - (1 - palette.fat_amount)) * 6, 0, 1)
    blood = np.clip((periodic_noise(rng, size, 1.8, 3) - (1 - palette.blood_amount)) * 4, 0, 1)
    v = vessel_mask(rng, size, palette.vessels, palette.capillaries, palette.vessel_width, palette.sharp)
    # wet where the film pools (and on blood), dry elsewhere; fat lobules and vessels stand out in relief
    wet = np.clip((periodic_noise(rng, size, 2.0, 2) - (1 - palette.wet)) * 5 + blood, 0, 1)
    roughness = byte(1 - wet)
    del wet
    if palette.patchy:  # drawn after the rest, so palettes without it are what they were
        v = v * np.clip((periodic_noise(rng, size, 2.0, 2) - palette.patchy) * 4 + 1, 0, 1)
    violet = np.clip((periodic_noise(rng, size, 2.2, 2) - (1 - palette.violet)) * 3, 0, 1) if palette.violet else None
    cells = lobules(rng, size, int(0.0008 * size * size)) if palette.lobular else None
    g = palette.grain
    img = np.empty((3, size, size), np.float32)  # planar: each colour's plane broadcast over whole rows (fast)
    relief = np.empty((size, size), np.float32)

    def paint(r: slice) -> None:  # texel by texel, so on the process's cores (blocks.in_blocks)
        m, f, fa, b, vv = mottle[r], fine[r], fat[r], blood[r], v[r]
        if palette.even:  # fat and sheets: less mottled than mucosa
            im = rgb(palette.mucosa) * (0.85 + 0.25 * m) * (1 - 0.1 * g + 0.2 * g * f)
        else:
            im = rgb(palette.mucosa) * (0.5 + 0.7 * m) * (1 - 0.3 * g + 0.6 * g * f)
        im = im * (1 - fa) + rgb(palette.fat) * (0.8 + 0.2 * f) * fa
        im = im * (1 - 0.6 * b) + rgb((0.35, 0.04, 0.04)) * 0.6 * b
        if violet is not None:
            patch = violet[r]
            im = im * (1 - 0.7 * patch) + 0.7 * patch * rgb((0.60, 0.50, 0.66)) * (0.6 + 0.5 * m)
        relief[r] = 0.5 * relief_noise[r] + 0.3 * fa + 0.4 * vv + 0.2 * m
        im = im * (1 - 0.9 * vv) + rgb(palette.vessel) * 0.9 * vv
        if cells is not None:
            c = cells[r]
            septa = palette.lobular * (1 - c) ** 6  # thin, pinkish-orange, with small vessels
            im = im * (0.8 + 0.2 * c) * (1 - 0.5 * septa) + 0.5 * septa * rgb((0.85, 0.55, 0.35))
            relief[r] += 0.8 * palette.lobular * c
        img[:, r] = im

    in_blocks(paint, size)
    stretch(relief)
    del mottle, fine, relief_noise, fat, blood, violet, cells
    return TissueMaps(cv.merge(list(byte(img))), roughness, byte(relief), byte(v))


def rgb(colour: tuple[float, float, float]) -> np.ndarray:
    """A colour as float32 (3, 1, 1): over (rows, columns) it broadcasts to a planar image."""
    return np.array(colour, np.float32)[:, None, None]


def save_maps(maps: TissueMaps, folder: Path, name: str) -> None:
    for m in MAP_NAMES:
        img = getattr(maps, m)
        cv.imwrite(str(Path(folder) / f"{name}_{m}.png"), img[..., ::-1] if img.ndim == 3 else img)


@functools.lru_cache(maxsize=16)
def load_maps(name: str, folder: Path = TEXTURES_DIR) -> TissueMaps:
    """A library texture (textures/NAME_*.png; spec validation has checked that it exists), read
    once per process (read-only arrays)."""
    out = {}
    for m in MAP_NAMES:
        path = Path(folder) / f"{name}_{m}.png"
        img = cv.imread(str(path), cv.IMREAD_COLOR if m == "albedo" else cv.IMREAD_GRAYSCALE)
        if img is None:
            raise FileNotFoundError(f"{path}: missing or unreadable")
        out[m] = img[..., ::-1].copy() if m == "albedo" else img
        out[m].setflags(write=False)
    return TissueMaps(**out)
