"""Power-specified lights resolved to scales, with pbrt-v4's definitions
(src/pbrt/lights.cpp): a light given by `power` emits ``spectrum * scale *
factor``, the factor computed here from the light's shape. Used by writers
of targets that cannot take a power."""

from __future__ import annotations

import math

import numpy as np

from ..scene import lights as L
from ..scene import shapes as S


def light_power_scale(light: L.Light) -> float:
    """The factor a point/spot/goniometric/projection light's power becomes."""
    p = light.power
    if p is None:
        return 1.0
    if isinstance(light, L.SpotLight):
        cos_end = math.cos(math.radians(light.cone_angle))
        cos_start = math.cos(math.radians(light.cone_angle - light.cone_delta))
        k_e = 2 * math.pi * ((1 - cos_start) + (cos_start - cos_end) / 2)
        return p / k_e
    return p / (4 * math.pi)  # point; goniometric and projection approximately


def distant_illuminance_scale(light: L.DistantLight) -> float:
    return light.power if light.power is not None else 1.0


def area_power_scale(shape: S.Shape, emission: L.AreaEmission) -> float:
    if emission.power is None:
        return 1.0
    area = shape_area(shape)
    if area <= 0:
        return 1.0
    return emission.power / ((2 if emission.two_sided else 1) * area * math.pi)


def shape_area(shape: S.Shape) -> float:
    """World-space surface area (uniform scale assumed for analytic shapes)."""
    m = np.asarray(shape.transform, dtype=np.float64)
    if isinstance(shape, S.TriangleMesh):
        p = shape.mesh.positions.astype(np.float64)
        p = p @ m[:3, :3].T + m[:3, 3]
        i = shape.mesh.indices
        a, b, c = p[i[:, 0]], p[i[:, 1]], p[i[:, 2]]
        return float(0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1).sum())
    s2 = abs(np.linalg.det(m[:3, :3])) ** (2.0 / 3.0)
    if isinstance(shape, S.Sphere):
        r = shape.radius
        zmin = -r if shape.z_min is None else max(-r, shape.z_min)
        zmax = r if shape.z_max is None else min(r, shape.z_max)
        return math.radians(shape.phi_max) * r * (zmax - zmin) * s2
    if isinstance(shape, S.Disk):
        return math.radians(shape.phi_max) * 0.5 * (shape.radius ** 2 - shape.inner_radius ** 2) * s2
    if isinstance(shape, S.Cylinder):
        return (shape.z_max - shape.z_min) * shape.radius * math.radians(shape.phi_max) * s2
    if isinstance(shape, S.Rectangle):
        return 4.0 * float(np.linalg.norm(np.cross(m[:3, 0], m[:3, 1])))
    if isinstance(shape, S.Cube):
        return 8.0 * sum(float(np.linalg.norm(np.cross(m[:3, a], m[:3, b]))) for a, b in ((0, 1), (1, 2), (0, 2)))
    return 0.0
