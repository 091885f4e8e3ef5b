"""Tissue deformation as a pure function of rest vertices and time: breathing, heartbeat, tool push.

All displacements are along z (the heightfield's up), except breathing which also slides the
surface slightly; amplitudes in mm, frequencies in Hz.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from synthsurg.rng import uniform
from synthsurg.spec import MotionSpec


@dataclass(frozen=True)
class DeformParams:
    breathing_hz: float
    breathing_mm: float
    breathing_phase: float
    heartbeat_hz: float
    heartbeat_mm: float
    heartbeat_phase: float
    heart_centre_mm: tuple[float, float]
    heart_radius_mm: float
    push_radius_mm: float
    rigid: bool


def sample_deform(spec: MotionSpec, size_mm: float, rng: np.random.Generator) -> DeformParams:
    return DeformParams(
        breathing_hz=uniform(rng, spec.breathing_hz), breathing_mm=uniform(rng, spec.breathing_mm),
        breathing_phase=float(rng.uniform(0, 2 * np.pi)),
        heartbeat_hz=uniform(rng, spec.heartbeat_hz), heartbeat_mm=uniform(rng, spec.heartbeat_mm),
        heartbeat_phase=float(rng.uniform(0, 2 * np.pi)),
        heart_centre_mm=tuple(float(c) for c in rng.uniform(-0.2, 0.2, 2) * size_mm),
        heart_radius_mm=0.3 * size_mm, push_radius_mm=spec.push_radius_mm, rigid=spec.rigid,
    )


def heartbeat_wave(phase: np.ndarray | float) -> np.ndarray | float:
    """A sharp systolic pulse in [0, 1] per cycle (phase in radians)."""
    return np.maximum(0.0, np.sin(phase)) ** 3


def deform(rest_mm: np.ndarray, t_s: float, p: DeformParams,
           contacts: list[tuple[float, float, float]] = ()) -> np.ndarray:
    """Vertices at time t. contacts: (x_mm, y_mm, depth_mm) of tool tips pressing the surface."""
    if p.rigid:
        return rest_mm.copy()
    x, y = rest_mm[:, 0], rest_mm[:, 1]
    out = rest_mm.copy()
    b = np.sin(2 * np.pi * p.breathing_hz * t_s + p.breathing_phase)
    out[:, 2] += p.breathing_mm * b
    out[:, 0] += 0.15 * p.breathing_mm * b * (x / (np.abs(x).max() + 1e-9))
    hx, hy = p.heart_centre_mm
    beat = heartbeat_wave(2 * np.pi * p.heartbeat_hz * t_s + p.heartbeat_phase)
    out[:, 2] += p.heartbeat_mm * beat * np.exp(-((x - hx) ** 2 + (y - hy) ** 2) / (2 * p.heart_radius_mm ** 2))
    for cx, cy, depth in contacts:
        out[:, 2] -= depth * np.exp(-((x - cx) ** 2 + (y - cy) ** 2) / (2 * p.push_radius_mm ** 2))
    return out
