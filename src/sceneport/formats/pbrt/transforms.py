"""4x4 transforms as pbrt builds them (column vectors, ``p' = M p``)."""

from __future__ import annotations

import math

import numpy as np


def translate(x: float, y: float, z: float) -> np.ndarray:
    m = np.eye(4)
    m[:3, 3] = (x, y, z)
    return m


def scale(x: float, y: float, z: float) -> np.ndarray:
    return np.diag([x, y, z, 1.0])


def rotate(angle_deg: float, x: float, y: float, z: float) -> np.ndarray:
    a = np.array([x, y, z], dtype=np.float64)
    n = np.linalg.norm(a)
    if n == 0:
        return np.eye(4)
    a /= n
    s, c = math.sin(math.radians(angle_deg)), math.cos(math.radians(angle_deg))
    m = np.eye(4)
    m[0, 0] = a[0] * a[0] + (1 - a[0] * a[0]) * c
    m[0, 1] = a[0] * a[1] * (1 - c) - a[2] * s
    m[0, 2] = a[0] * a[2] * (1 - c) + a[1] * s
    m[1, 0] = a[0] * a[1] * (1 - c) + a[2] * s
    m[1, 1] = a[1] * a[1] + (1 - a[1] * a[1]) * c
    m[1, 2] = a[1] * a[2] * (1 - c) - a[0] * s
    m[2, 0] = a[0] * a[2] * (1 - c) - a[1] * s
    m[2, 1] = a[1] * a[2] * (1 - c) + a[0] * s
    m[2, 2] = a[2] * a[2] + (1 - a[2] * a[2]) * c
    return m


def look_at(eye, target, up) -> np.ndarray:
    """pbrt's LookAt: the world-to-camera matrix. Camera +x is
    ``cross(up, dir)``, which pbrt's raster space shows as image right."""
    eye, target, up = (np.asarray(v, dtype=np.float64) for v in (eye, target, up))
    d = target - eye
    if np.linalg.norm(d) == 0:
        raise ValueError("LookAt: eye and target coincide")
    d /= np.linalg.norm(d)
    right = np.cross(up / (np.linalg.norm(up) or 1.0), d)
    if np.linalg.norm(right) == 0:
        raise ValueError("LookAt: up vector and viewing direction are parallel")
    right /= np.linalg.norm(right)
    new_up = np.cross(d, right)
    cam_to_world = np.eye(4)
    cam_to_world[:3, 0], cam_to_world[:3, 1], cam_to_world[:3, 2], cam_to_world[:3, 3] = right, new_up, d, eye
    return np.linalg.inv(cam_to_world)


def from_pbrt_matrix(values) -> np.ndarray:
    """pbrt lists `Transform` values column by column (translation last)."""
    return np.asarray(values, dtype=np.float64).reshape(4, 4).T


def to_pbrt_matrix(m: np.ndarray) -> list[float]:
    return [float(x) for x in np.asarray(m).T.reshape(-1)]


def frame_z_to(direction) -> np.ndarray:
    """A rotation taking +z to `direction` (normalised), with pbrt's
    CoordinateSystem choice of the other two axes."""
    w = np.asarray(direction, dtype=np.float64)
    w = w / np.linalg.norm(w)
    if abs(w[0]) > abs(w[1]):
        u = np.array([-w[2], 0.0, w[0]]) / math.sqrt(w[0] * w[0] + w[2] * w[2])
    else:
        u = np.array([0.0, w[2], -w[1]]) / math.sqrt(w[1] * w[1] + w[2] * w[2])
    v = np.cross(w, u)
    m = np.eye(4)
    m[:3, 0], m[:3, 1], m[:3, 2] = u, v, w
    return m


def is_identity(m: np.ndarray | None, tol: float = 1e-12) -> bool:
    return m is None or bool(np.allclose(m, np.eye(4), atol=tol, rtol=0))


def rotate_z_to(direction) -> np.ndarray:
    """The smallest rotation taking +z to `direction`: the identity for +z,
    so that a light written with its frame in `Transform` reads back the
    same. (Spot and distant lights only depend on the direction.)"""
    w = np.asarray(direction, dtype=np.float64)
    n = np.linalg.norm(w)
    if n == 0:
        raise ValueError("zero-length light direction")
    w = w / n
    z = np.array([0.0, 0.0, 1.0])
    c = float(np.dot(z, w))
    if c > 1 - 1e-15:
        return np.eye(4)
    if c < -1 + 1e-15:
        return scale(1.0, -1.0, -1.0)  # 180 degrees about x
    axis = np.cross(z, w)
    angle = math.degrees(math.acos(max(-1.0, min(1.0, c))))
    return rotate(angle, *axis)
