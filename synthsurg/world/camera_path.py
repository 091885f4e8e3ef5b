"""Camera paths over time: static, robotic (smooth moves, holds, zoom) and handheld (tremor + drift).

A pose is a 4x4 world-from-camera matrix with OpenCV camera axes (x right, y down, z forward).
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from synthsurg.rng import uniform
from synthsurg.spec import CameraSpec


def look_at(eye: np.ndarray, target: np.ndarray, up: np.ndarray) -> np.ndarray:
    """World-from-camera pose at `eye` looking at `target`, with image-up as close to `up` as possible."""
    z = target - eye
    z = z / np.linalg.norm(z)
    y = -(up - np.dot(up, z) * z)
    y = y / np.linalg.norm(y)
    x = np.cross(y, z)
    m = np.eye(4)
    m[:3, 0], m[:3, 1], m[:3, 2], m[:3, 3] = x, y, z, eye
    return m


def pose_from_view(v: np.ndarray, aim_z_mm: float) -> np.ndarray:
    """The pose of view v (see sample_view), looking at (target x, target y, aim_z_mm) from its distance."""
    tx, ty, dist, tilt, az, roll = v
    target = np.array([tx, ty, aim_z_mm])
    t, a = np.radians(tilt), np.radians(az)
    eye = target + dist * np.array([np.sin(t) * np.cos(a), np.sin(t) * np.sin(a), np.cos(t)])
    r = np.radians(roll)
    return look_at(eye, target, np.array([np.cos(r + np.pi / 2), np.sin(r + np.pi / 2), 0.0]) + 1e-9)


CLEARANCE_MM = 15.0  # a lens stays at least this far above the tissue under it
HAND_FOLLOW_S = 0.5  # a hand rises this far ahead of the tissue under its target (and follows it over ~1.5 s)
HAND_GAIN = 0.5  # of a change in the height under its target, a hand follows this much


def _lens_floor_mm(views: np.ndarray, surface_z: Callable) -> np.ndarray:
    """Per view, the lowest aim height that keeps its lens CLEARANCE_MM over the tissue under the lens (the
    eye's (x, y) does not depend on the aim's height)."""
    tilt, az = np.radians(views[:, 3]), np.radians(views[:, 4])
    eye_xy = views[:, :2] + (views[:, 2] * np.sin(tilt))[:, None] * np.column_stack([np.cos(az), np.sin(az)])
    return surface_z(eye_xy[:, 0], eye_xy[:, 1]) + CLEARANCE_MM - views[:, 2] * np.cos(tilt)


def aim_heights_mm(views: np.ndarray, surface_z: Callable, path: str, frames: int = 1) -> np.ndarray:
    """Per view, the height it aims at over its target.
    - static: the rest height under the target.
    - robotic: a robot moves between the views it is set to, keeping its distance to the tissue as a whole,
      so a target moving over an organ's flank or a gap between organs does not dip the camera in and out
      with them: the rest height of the patch's middle, where the first view looks.
    - handheld: a hand keeps its working distance to what it looks at, but loosely. It follows the height
      under its drifting target smoothly (smooth_rise over `frames`: it rises ahead of an organ's flank
      rather than jumping up it, as that height steps by up to 14 mm from one frame to the next), and only
      HAND_GAIN of the change since the first frame: an arm holds its height and corrects part of a change,
      rather than riding every organ 40-50 mm up and down.
    A moving camera is raised where its lens would otherwise come within CLEARANCE_MM of the tissue under
    the lens (a pile of loops)."""
    if path == "static":
        return surface_z(views[:, 0], views[:, 1])
    if path == "robotic":
        return np.maximum(surface_z(0.0, 0.0), _lens_floor_mm(views, surface_z))
    under = smooth_rise(surface_z(views[:, 0], views[:, 1]), frames)
    return np.maximum(under[0] + HAND_GAIN * (under - under[0]), smooth_rise(_lens_floor_mm(views, surface_z), frames))


def smooth_rise(heights_mm: np.ndarray, frames: int) -> np.ndarray:
    """heights_mm smoothed over `frames` without ever going below them: the largest within `frames` of each
    frame, then averaged over `frames // 2` either side (every value averaged is at least the middle one's)."""
    h = frames // 2
    peak = np.lib.stride_tricks.sliding_window_view(np.pad(heights_mm, frames, mode="edge"), 2 * frames + 1).max(1)
    return np.lib.stride_tricks.sliding_window_view(np.pad(peak, h, mode="edge"), 2 * h + 1).mean(1)


def _smoothstep(s: np.ndarray) -> np.ndarray:
    s = np.clip(s, 0, 1)
    return s * s * (3 - 2 * s)


def sample_view(spec: CameraSpec, rng: np.random.Generator) -> np.ndarray:
    """A view: (target x mm, target y mm, distance mm, tilt deg, azimuth deg, roll deg), looking at the
    middle of the tissue patch."""
    return np.array([0.0, 0.0, uniform(rng, spec.distance_mm), uniform(rng, spec.tilt_deg), rng.uniform(0, 360),
                     rng.uniform(-30, 30)])


def camera_views(spec: CameraSpec, times_s: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """(n, 6) view parameters (see sample_view) over time, before tremor."""
    base = sample_view(spec, rng)
    n = len(times_s)
    if spec.path == "static":
        return np.repeat(base[None], n, 0)
    if spec.path == "handheld":
        views = np.repeat(base[None], n, 0)
        for dim, amp in ((0, spec.drift_mm), (1, spec.drift_mm), (2, spec.drift_mm), (3, 1.5), (5, 2.0)):
            for _ in range(2):  # slow drift: two sinusoids of 0.05-0.3 Hz
                f, ph = rng.uniform(0.05, 0.3), rng.uniform(0, 2 * np.pi)
                views[:, dim] += 0.5 * amp * np.sin(2 * np.pi * f * times_s + ph)
        return views
    # robotic: hold, move, hold, move ... between sampled views
    keys_t, keys_v = [0.0], [base]
    t = uniform(rng, spec.hold_s)
    while t < times_s[-1] + 1:
        v = keys_v[-1].copy()
        ang = rng.uniform(0, 2 * np.pi)
        step = uniform(rng, spec.move_mm)
        if np.hypot(v[0] + step * np.cos(ang), v[1] + step * np.sin(ang)) > spec.wander_mm:
            ang = np.arctan2(-v[1], -v[0]) + rng.uniform(-0.5, 0.5)  # turn back towards the middle
        v[0:2] += step * np.array([np.cos(ang), np.sin(ang)])
        r = np.hypot(v[0], v[1])
        v[0:2] *= min(1.0, spec.wander_mm / max(r, 1e-9))
        lo, hi = spec.distance_mm
        v[2] = np.clip(v[2] + uniform(rng, spec.zoom_mm), 0.7 * lo, 1.3 * hi)
        v[3] = np.clip(v[3] + rng.uniform(-8, 8), *spec.tilt_deg)
        v[4] += rng.uniform(-spec.turn_deg, spec.turn_deg)
        keys_t += [t, t + uniform(rng, spec.move_s)]
        keys_v += [keys_v[-1], v]
        t = keys_t[-1] + uniform(rng, spec.hold_s)
    keys_t, keys_v = np.array(keys_t), np.array(keys_v)
    views = np.empty((n, 6))
    for i, ti in enumerate(times_s):
        k = np.searchsorted(keys_t, ti, side="right") - 1
        if k + 1 >= len(keys_t):
            views[i] = keys_v[-1]
            continue
        s = _smoothstep((ti - keys_t[k]) / max(keys_t[k + 1] - keys_t[k], 1e-9))
        views[i] = (1 - s) * keys_v[k] + s * keys_v[k + 1]
    return views


def tremor_rotations(spec: CameraSpec, times_s: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """(n, 3, 3) small camera-frame rotations: 8-12 Hz physiological tremor (handheld only)."""
    import cv2 as cv

    n = len(times_s)
    if spec.path != "handheld" or spec.tremor_deg == 0:
        return np.repeat(np.eye(3)[None], n, 0)
    angles = np.zeros((n, 3))
    for axis in range(3):
        for _ in range(2):
            f, ph = uniform(rng, spec.tremor_hz), rng.uniform(0, 2 * np.pi)
            angles[:, axis] += 0.5 * spec.tremor_deg * (0.3 if axis == 2 else 1.0) * np.sin(2 * np.pi * f * times_s + ph)
    return np.stack([cv.Rodrigues(np.radians(a))[0] for a in angles])


def camera_poses(spec: CameraSpec, times_s: np.ndarray, rng: np.random.Generator,
                 surface_z: Callable) -> np.ndarray:
    """(n, 4, 4) world-from-left-camera poses, each aiming at its aim_heights_mm (surface_z takes arrays)."""
    views = camera_views(spec, times_s, rng)
    tremor = tremor_rotations(spec, times_s, rng)
    follow = max(1, round(HAND_FOLLOW_S / (times_s[1] - times_s[0]))) if len(times_s) > 1 else 1
    aims = aim_heights_mm(views, surface_z, spec.path, follow)
    poses = np.stack([pose_from_view(v, z) for v, z in zip(views, aims)])
    poses[:, :3, :3] = poses[:, :3, :3] @ tremor
    return poses
