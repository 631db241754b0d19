"""Shapes, meshes and instancing.

Conventions:
- `Shape.transform` is object-to-world, 4x4 float64, column vectors.
- Triangles wind counter-clockwise about their geometric normal
  ``cross(p1 - p0, p2 - p0)``; `reverse_orientation` flips it (and the side an
  area light emits from). A transform with negative determinant flips it too,
  as in pbrt.
- Mesh uvs use the bottom-left origin of `textures` (v up).
- A mesh without `normals` is flat-shaded (pbrt's meaning); a reader of a
  format that smooths such meshes (Mitsuba) stores the normals that renderer
  computes (assets/normals.py). Given normals decide the side the surface
  faces (pbrt turns the face normal toward them).
- Primitives are defined in their object space as pbrt defines them: sphere
  at the origin with `radius`; disk in z = `height`, normal +z; cylinder about
  +z from `z_min` to `z_max`; rectangle [-1,1]^2 in z = 0, normal +z
  (Mitsuba); cube [-1,1]^3 (Mitsuba).
- Rectangle uv (canonical, v up): ``((x + 1)/2, (1 - y)/2)`` at object point
  (x, y, 0): what Mitsuba's rectangle shows (its own uv is ((x+1)/2, (y+1)/2)
  with v = 0 at the image top; measured with si.uv), so an image appears
  upside down seen from +z with +y up. Writers of meshes use it for the
  rectangle's vertices.
"""

from __future__ import annotations

from dataclasses import field
from typing import Any, Callable

import numpy as np

from .lights import AreaEmission
from .modelclass import dataclass  # dataclasses.dataclass, cheaper to create (see modelclass.py)
from .textures import Value


def _identity() -> np.ndarray:
    return np.eye(4)


@dataclass
class MediumInterface:
    """Names of `Scene.media`; None is vacuum (or the enclosing medium)."""

    inside: str | None = None
    outside: str | None = None


@dataclass
class Shape:
    transform: np.ndarray = field(default_factory=_identity)
    material: str | None = None  # a key of Scene.materials
    emission: AreaEmission | None = None
    media: MediumInterface | None = None
    reverse_orientation: bool = False
    alpha: Value | None = None  # cut-out: 0 removes the surface
    name: str = ""
    # Motion blur: object-to-world at RenderOptions.transform_times[1]
    # (`transform` is the one at [0]); None when the shape does not move.
    transform_end: np.ndarray | None = None


class MeshData:
    """Triangle arrays, loaded lazily.

    `positions` (n, 3) float, `indices` (m, 3) int, optional `normals` (n, 3),
    `uvs` (n, 2), `tangents` (n, 3), `face_ids` (m,) int. A mesh read from a
    file keeps `source_file` (and `source_format`), so that a writer that can
    read the same file may copy it instead of re-encoding; `loader` is called
    once, on first access of an array.
    """

    _FIELDS = ("positions", "indices", "normals", "uvs", "tangents", "face_ids")

    def __init__(self, positions=None, indices=None, normals=None, uvs=None,
                 tangents=None, face_ids=None, *, loader: Callable[[], dict] | None = None,
                 source_file: str | None = None, source_format: str | None = None):
        self._loader = loader
        self._arrays: dict[str, Any] = {}
        if loader is None:
            self._set(dict(positions=positions, indices=indices, normals=normals,
                           uvs=uvs, tangents=tangents, face_ids=face_ids))
        self.source_file = source_file
        self.source_format = source_format

    def _set(self, arrays: dict) -> None:
        for k in self._FIELDS:
            v = arrays.get(k)
            if v is not None:
                v = np.asarray(v)
                if k == "positions" or k == "normals" or k == "tangents":
                    v = v.reshape(-1, 3)
                elif k == "uvs":
                    v = v.reshape(-1, 2)
                elif k == "indices":
                    v = v.reshape(-1, 3)
            self._arrays[k] = v

    def load(self) -> "MeshData":
        if self._loader is not None:
            # the loader is dropped only once it succeeded: a missing or broken
            # file raises its SceneError on every access, not once and then
            # leaves an empty mesh behind (second target of a conversion)
            arrays = self._loader()
            self._loader = None
            self._set(arrays)
        return self

    @property
    def loaded(self) -> bool:
        return self._loader is None

    def __getattr__(self, name: str):
        if name in MeshData._FIELDS:
            self.load()
            return self._arrays.get(name)
        raise AttributeError(name)

    def replace(self, **arrays) -> "MeshData":
        """A new, in-memory mesh with some arrays replaced."""
        self.load()
        merged = dict(self._arrays)
        merged.update(arrays)
        return MeshData(**merged)


@dataclass
class TriangleMesh(Shape):
    mesh: MeshData = field(default_factory=MeshData)


@dataclass
class Sphere(Shape):
    radius: float = 1.0
    z_min: float | None = None  # None: -radius
    z_max: float | None = None  # None: +radius
    phi_max: float = 360.0


@dataclass
class Disk(Shape):
    radius: float = 1.0
    inner_radius: float = 0.0
    height: float = 0.0
    phi_max: float = 360.0


@dataclass
class Cylinder(Shape):
    radius: float = 1.0
    z_min: float = -1.0
    z_max: float = 1.0
    phi_max: float = 360.0


@dataclass
class Rectangle(Shape):
    pass


@dataclass
class Cube(Shape):
    pass


@dataclass
class Curves(Shape):
    """Cubic Bezier or b-spline curves (pbrt curve, Mitsuba bsplinecurve)."""

    points: Any = None  # (n, 3)
    basis: str = "bezier"
    degree: int = 3
    curve_type: str = "flat"  # flat, cylinder, ribbon
    width0: float = 1.0
    width1: float = 1.0
    normals: Any = None
    split_depth: int = 3
    # Many curves in one shape (a hair file): curve i uses control points
    # points[curve_offsets[i]:curve_offsets[i+1]]; None: all points are one
    # curve. `normals` (ribbon) then holds each curve's segments + 1 normals
    # in curve order.
    curve_offsets: Any = None  # (k + 1,) int64, starts at 0, ends at len(points)
    # Per control point full width (pbrt's width: a diameter, in object space),
    # interpolated with the same basis as the points (as Mitsuba's and
    # Tungsten's radii are); None: width0 -> width1 linearly along each curve.
    widths: Any = None  # (n,) float64


@dataclass
class SubdivisionSurface(Shape):
    """Loop subdivision of a control mesh, `levels` times.

    `rule` names whose Loop subdivision it is: ``"pbrt"`` (pbrt loopsubdiv:
    Warren's vertex weights, smoothed boundaries, vertices pushed to the
    limit surface with limit normals; passes/subdivide.py) or
    ``"luxcore"`` (LuxCore's `subdiv` shape, src/slg/shapes/subdiv.cpp:
    OpenSubdiv Sdc::SCHEME_LOOP refined uniformly `levels` times, the
    refined points themselves (no limit projection), every boundary vertex
    made a sharp corner (weight 10) so that boundaries stay where they are,
    normals and uvs refined with the points). The two give different
    surfaces from the same control mesh."""

    mesh: MeshData = field(default_factory=MeshData)
    levels: int = 3
    rule: str = "pbrt"


@dataclass
class UnknownShape(Shape):
    type: str = ""
    source_format: str = ""
    params: dict = field(default_factory=dict)


@dataclass
class ObjectGroup:
    """A named group of shapes for instancing (pbrt ObjectBegin, Mitsuba
    shapegroup). Shape transforms are relative to the group."""

    name: str
    shapes: list[Shape] = field(default_factory=list)


@dataclass
class Instance:
    """One use of an `ObjectGroup`: group-to-world `transform`."""

    group: str
    transform: np.ndarray = field(default_factory=_identity)
    name: str = ""
    transform_end: np.ndarray | None = None
