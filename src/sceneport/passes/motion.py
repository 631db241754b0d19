"""Motion blur: a shape's transform at a time between its two keys.

pbrt-v3 (core/transform.cpp AnimatedTransform::Decompose and Interpolate)
does not blend the matrices: each key is split into translation T, rotation
R and the rest S (M = T R S, R by polar decomposition), then T and S are
interpolated linearly and R by quaternion slerp. A linear blend of matrices
would shrink a rotating object; this keeps a rigid motion rigid. Used where
a target has no motion blur (Mitsuba 3: the shape at mid-shutter).
"""

from __future__ import annotations

import numpy as np


def _decompose(m: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(translation, rotation quaternion (w, x, y, z), stretch 3x3) of m."""
    m = np.asarray(m, dtype=np.float64)
    t = m[:3, 3].copy()
    a = m[:3, :3]
    # polar decomposition a = R S; the SVD gives it without pbrt's iteration
    u, sig, vt = np.linalg.svd(a)
    r = u @ vt
    if np.linalg.det(r) < 0:  # a mirror: keep R a rotation, the reflection goes into S
        u[:, -1] = -u[:, -1]
        r = u @ vt
    s = r.T @ a
    return t, _quaternion(r), s


def _quaternion(r: np.ndarray) -> np.ndarray:
    w = np.sqrt(max(0.0, 1.0 + r[0, 0] + r[1, 1] + r[2, 2])) / 2
    x = np.sqrt(max(0.0, 1.0 + r[0, 0] - r[1, 1] - r[2, 2])) / 2
    y = np.sqrt(max(0.0, 1.0 - r[0, 0] + r[1, 1] - r[2, 2])) / 2
    z = np.sqrt(max(0.0, 1.0 - r[0, 0] - r[1, 1] + r[2, 2])) / 2
    x = np.copysign(x, r[2, 1] - r[1, 2])
    y = np.copysign(y, r[0, 2] - r[2, 0])
    z = np.copysign(z, r[1, 0] - r[0, 1])
    q = np.array([w, x, y, z])
    return q / np.linalg.norm(q)


def _rotation(q: np.ndarray) -> np.ndarray:
    w, x, y, z = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def _slerp(q0: np.ndarray, q1: np.ndarray, t: float) -> np.ndarray:
    d = float(np.dot(q0, q1))
    if d < 0:  # the shorter way round, as pbrt-v3's AnimatedTransform does
        q1, d = -q1, -d
    if d > 0.9995:
        q = (1 - t) * q0 + t * q1
        return q / np.linalg.norm(q)
    theta = np.arccos(d) * t
    perp = q1 - q0 * d
    perp /= np.linalg.norm(perp)
    return q0 * np.cos(theta) + perp * np.sin(theta)


def interpolate_transform(m0: np.ndarray, m1: np.ndarray, t: float) -> np.ndarray:
    """The 4x4 transform at fraction `t` (0 at m0, 1 at m1) of the motion."""
    t0, q0, s0 = _decompose(m0)
    t1, q1, s1 = _decompose(m1)
    out = np.eye(4)
    out[:3, :3] = _rotation(_slerp(q0, q1, t)) @ ((1 - t) * s0 + t * s1)
    out[:3, 3] = (1 - t) * t0 + t * t1
    return out


def mid_shutter_fraction(shutter: tuple[float, float], times: tuple[float, float]) -> float:
    """Where the middle of the shutter interval falls between the two
    transform times (pbrt: a ray's time is uniform in [shutteropen,
    shutterclose], clamped to the transform times)."""
    mid = 0.5 * (shutter[0] + shutter[1])
    if times[1] == times[0]:
        return 0.0
    return float(np.clip((mid - times[0]) / (times[1] - times[0]), 0.0, 1.0))
