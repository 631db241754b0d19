"""Tungsten's transform objects and its primitives' object spaces.

tunabrain/tungsten src/core/io/JsonPtr.cpp `JsonPtr::get(Mat4f&)`: a transform
is either 16 numbers (row-major, Mat4f.hpp stores a11 a12 ...) or an object
with `position`, `look_at`, `up`, `x_axis`/`y_axis`/`z_axis`, `scale` and
`rotation`. The axes are orthonormalised (Gram-Schmidt, in an order chosen by
which ones were given), made right-handed by flipping one not given, each
scaled by `scale`, then all rotated by `rotation` (Euler degrees, Mat4f.cpp
`rotYXZ`). So M = T(position) * R * [x y z] * S.
"""

from __future__ import annotations

import math

import numpy as np


def rot_yxz(rx: float, ry: float, rz: float) -> np.ndarray:
    """Tungsten Mat4f::rotYXZ (degrees), as a 3x3 matrix."""
    x, y, z = (math.radians(v) for v in (rx, ry, rz))
    c = (math.cos(x), math.cos(y), math.cos(z))
    s = (math.sin(x), math.sin(y), math.sin(z))
    return np.array([
        [c[1] * c[2] - s[1] * s[0] * s[2], -c[1] * s[2] - s[1] * s[0] * c[2], -s[1] * c[0]],
        [c[0] * s[2], c[0] * c[2], -s[0]],
        [s[1] * c[2] + c[1] * s[0] * s[2], -s[1] * s[2] + c[1] * s[0] * c[2], c[1] * c[0]],
    ])


def _random_ortho(a: np.ndarray) -> np.ndarray:
    # JsonPtr.cpp randomOrtho
    res = np.array([0.0, 1.0, 0.0]) if abs(a[0]) > abs(a[1]) else np.array([1.0, 0.0, 0.0])
    v = np.cross(a, res)
    return v / np.linalg.norm(v)


def _gram_schmidt(a, b, c):
    a = a / (np.linalg.norm(a) or 1.0)
    b = b - a * a.dot(b)
    b = _random_ortho(a) if b.dot(b) < 1e-5 else b / np.linalg.norm(b)
    c = c - a * a.dot(c)
    c = c - b * b.dot(c)
    c = np.cross(a, b) if c.dot(c) < 1e-5 else c / np.linalg.norm(c)
    return a, b, c


def frame_matrix(position=None, look_at=None, up=None, x_axis=None, y_axis=None, z_axis=None,
                 scale=None, rotation=None) -> np.ndarray:
    """The 4x4 object-to-world matrix of a Tungsten transform object."""
    pos = np.zeros(3) if position is None else np.asarray(position, float)
    x, y, z = np.array([1.0, 0, 0]), np.array([0, 1.0, 0]), np.array([0, 0, 1.0])
    ex = ey = ez = False
    if look_at is not None:
        z, ez = np.asarray(look_at, float) - pos, True
    if up is not None:
        y, ey = np.asarray(up, float), True
    if x_axis is not None:
        x, ex = np.asarray(x_axis, float), True
    if y_axis is not None:
        y, ey = np.asarray(y_axis, float), True
    if z_axis is not None:
        z, ez = np.asarray(z_axis, float), True
    case = (4 if ez else 0) + (2 if ey else 0) + (1 if ex else 0)
    if case == 1:
        x, z, y = _gram_schmidt(x, z, y)
    elif case == 2:
        y, z, x = _gram_schmidt(y, z, x)
    elif case == 3:
        y, x, z = _gram_schmidt(y, x, z)
    elif case == 5:
        z, x, y = _gram_schmidt(z, x, y)
    else:
        z, y, x = _gram_schmidt(z, y, x)
    if np.cross(x, y).dot(z) < 0:
        if not ex:
            x = -x
        elif not ey:
            y = -y
        else:
            z = -z
    if scale is not None:
        x, y, z = x * scale[0], y * scale[1], z * scale[2]
    if rotation is not None:
        r = rot_yxz(*rotation)
        x, y, z = r @ x, r @ y, r @ z
    m = np.eye(4)
    m[:3, 0], m[:3, 1], m[:3, 2], m[:3, 3] = x, y, z, pos
    return m


# Canonical primitive spaces (scene/shapes.py) expressed in Tungsten's:
# Quad.cpp: a unit square [-0.5, 0.5]^2 in the y = 0 plane, normal
# edge1 x edge0 = +y. Canonical rectangle: [-1, 1]^2 in z = 0, normal +z.
# The map (x, y, z) -> (x, -z, y) is a rotation (det +1) taking +z to +y.
_Z_TO_Y = np.array([[1.0, 0, 0, 0], [0, 0, 1.0, 0], [0, -1.0, 0, 0], [0, 0, 0, 1.0]])
QUAD_FROM_RECTANGLE = _Z_TO_Y @ np.diag([0.5, 0.5, 0.5, 1.0])
# Disk.cpp: radius from the scale of x and z, normal transform * +y, in y = 0.
DISK_FROM_CANONICAL = _Z_TO_Y
# Cube.cpp: half extents `extractScale() * 0.5`: the unit cube [-0.5, 0.5]^3.
CUBE_FROM_CANONICAL = np.diag([0.5, 0.5, 0.5, 1.0])

# InfiniteSphere.cpp uvToDirection: phi = (u - 0.5) 2pi, theta = v pi with v
# up from the bottom row (BitmapTexture.cpp reads 1 - v), direction
# (cos phi sin theta, -cos theta, sin phi sin theta). With t = 1 - v (down
# from the top row, the canonical equirect of scene/lights.py) and the
# canonical direction c = (sin t cos p, sin t sin p, cos t), p = 2 pi u:
# Tungsten's direction is (-c.x, c.z, -c.y). A reflection (det -1).
ENV_FROM_CANONICAL = np.array([[-1.0, 0, 0, 0], [0, 0, 1.0, 0], [0, -1.0, 0, 0], [0, 0, 0, 1.0]])
