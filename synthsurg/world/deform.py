"""Tissue deformation as a pure function of rest vertices and time: breathing, heartbeat, tool push.

Breathing raises the surface and slides it sideways (the organ moves with the diaphragm); the
heartbeat bulges it and, in systole, contracts it towards the heart's centre with a twist; a tool
tip dents it. Amplitudes in mm, frequencies in Hz.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from synthsurg.rng import uniform
from synthsurg.spec import MotionSpec

HEART_CORE_MM = 10.0  # within about this distance of the heart's centre, systole contracts less than elsewhere


@dataclass(frozen=True)
class DeformParams:
    breathing_hz: float
    breathing_mm: float
    breathing_phase: float
    breathing_slide_mm: tuple[float, float]  # (x, y) slide at full breath
    heartbeat_hz: float
    heartbeat_mm: float
    heartbeat_lateral_mm: float
    heartbeat_phase: float
    heart_centre_mm: tuple[float, float]
    heart_radius_mm: float
    push_radius_mm: float
    rigid: bool


def sample_deform(spec: MotionSpec, size_mm: float, rng: np.random.Generator) -> DeformParams:
    return DeformParams(
        breathing_hz=uniform(rng, spec.breathing_hz), breathing_mm=uniform(rng, spec.breathing_mm),
        breathing_phase=float(rng.uniform(0, 2 * np.pi)),
        breathing_slide_mm=_direction(rng, uniform(rng, spec.breathing_slide_mm)),
        heartbeat_hz=uniform(rng, spec.heartbeat_hz), heartbeat_mm=uniform(rng, spec.heartbeat_mm),
        heartbeat_lateral_mm=uniform(rng, spec.heartbeat_lateral_mm),
        heartbeat_phase=float(rng.uniform(0, 2 * np.pi)),
        heart_centre_mm=tuple(float(c) for c in rng.uniform(-0.2, 0.2, 2) * size_mm),
        heart_radius_mm=0.3 * size_mm, push_radius_mm=spec.push_radius_mm, rigid=spec.rigid,
    )


def _direction(rng: np.random.Generator, length: float) -> tuple[float, float]:
    a = rng.uniform(0, 2 * np.pi)
    return float(length * np.cos(a)), float(length * np.sin(a))


def heartbeat_wave(phase: np.ndarray | float) -> np.ndarray | float:
    """Contraction in [0, 1] over the cardiac cycle (phase in radians): 0 at end-diastole, 1 at end-systole.

    A raised cosine: the heart moves over its whole cycle, so the peak speed is pi/2 times the mean (a
    short systolic pulse reaches several times the mean and passes the motion-difficulty threshold while
    the mean speed is still low).
    """
    return 0.5 - 0.5 * np.cos(phase)


def deform(rest_mm: np.ndarray, t_s: float, p: DeformParams,
           contacts: list[tuple[float, float, float]] = ()) -> np.ndarray:
    """Vertices at time t. contacts: (x_mm, y_mm, depth_mm) of tool tips pressing the surface."""
    if p.rigid:
        return rest_mm.copy()
    x, y = rest_mm[:, 0], rest_mm[:, 1]
    out = rest_mm.copy()
    b = np.sin(2 * np.pi * p.breathing_hz * t_s + p.breathing_phase)
    out[:, 2] += p.breathing_mm * b
    out[:, 0] += p.breathing_slide_mm[0] * b
    out[:, 1] += p.breathing_slide_mm[1] * b
    hx, hy = p.heart_centre_mm
    beat = heartbeat_wave(2 * np.pi * p.heartbeat_hz * t_s + p.heartbeat_phase)
    dx, dy = x - hx, y - hy
    g = beat * np.exp(-(dx ** 2 + dy ** 2) / (2 * p.heart_radius_mm ** 2))
    out[:, 2] += p.heartbeat_mm * g
    if p.heartbeat_lateral_mm:  # in towards the centre by about heartbeat_lateral_mm, twisted by half that
        k = p.heartbeat_lateral_mm * g / np.sqrt(dx ** 2 + dy ** 2 + HEART_CORE_MM ** 2)
        out[:, 0] += k * (-dx - 0.5 * dy)
        out[:, 1] += k * (-dy + 0.5 * dx)
    for cx, cy, depth in contacts:  # around the tip where it is: on the moved surface, not the rest one
        out[:, 2] -= depth * np.exp(-((out[:, 0] - cx) ** 2 + (out[:, 1] - cy) ** 2) / (2 * p.push_radius_mm ** 2))
    return out


def shift_bound_mm(p: DeformParams, dent_mm: float = 0.0) -> float:
    """An upper bound of how far deform moves any rest point at any time, where the contacts' depths sum to at
    most dent_mm: the breathing's slide and rise, the beat's bulge and its pull in (a pull of heartbeat_lateral_mm
    g r / sqrt(r^2 + HEART_CORE_MM^2) twisted by half that, under sqrt(1.25) heartbeat_lateral_mm, for g in
    [0, 1]) and the dents (each at most its depth, downwards)."""
    if p.rigid:
        return 0.0
    across = float(np.hypot(*p.breathing_slide_mm)) + abs(p.heartbeat_lateral_mm) * np.sqrt(1.25)
    up = abs(p.breathing_mm) + abs(p.heartbeat_mm) + dent_mm
    return float(np.hypot(across, up))
