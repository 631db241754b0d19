"""Textures: a small node graph of named nodes.

Material and texture parameters are either a value (a float or a colour of
`spectra`) or a `TextureRef` naming a node of `Scene.textures`.

UV convention: (u, v) = (0, 0) is the BOTTOM-left of an image (pbrt's and
OpenGL's convention; pbrt-v4 flips v on lookup). Readers of formats whose v = 0
is the top row (Mitsuba PLY, LuxCore) flip on read, writers flip on write.
The uv transform of an image or checkerboard is ``uv' = (su*u + du, sv*v + dv)``.
"""

from __future__ import annotations

from dataclasses import field
from typing import Any, Union

from .modelclass import dataclass  # dataclasses.dataclass, cheaper to create (see modelclass.py)
from .spectra import Spectrum


@dataclass(frozen=True)
class TextureRef:
    name: str


Value = Union[Spectrum, TextureRef]


@dataclass
class UVMapping:
    """How texture coordinates are made: ``uv`` (the shape's, transformed as in
    the module doc), ``spherical``, ``cylindrical`` or ``planar`` (with the
    texture-space transform of the shape's frame in `transform`, and planar
    axes `v1`, `v2`). Solid (3D) textures: ``3d`` looks up
    ``transform @ p_world``; ``uv3d`` ``transform @ (u, v, 0)`` and ``local3d``
    ``transform @ p_object`` (LuxCore's uvmapping3d, localmapping3d; see
    passes/procedural.py)."""

    kind: str = "uv"
    su: float = 1.0
    sv: float = 1.0
    du: float = 0.0
    dv: float = 0.0
    transform: Any = None  # 4x4 numpy, world-to-texture, for the 3D mappings
    v1: tuple[float, float, float] = (1.0, 0.0, 0.0)
    v2: tuple[float, float, float] = (0.0, 1.0, 0.0)


@dataclass
class Texture:
    """Base of all texture nodes. `kind` is ``"float"`` or ``"spectrum"``."""

    name: str
    kind: str = "spectrum"


@dataclass
class ImageTexture(Texture):
    """An image file. `encoding`: ``"srgb"``, ``"linear"`` or ``"gamma G"``,
    the transfer function of the stored values (decided by the reader from the
    format's default rules, so that it is explicit here)."""

    filename: str = ""
    encoding: str = "srgb"
    mapping: UVMapping = field(default_factory=UVMapping)
    filter: str = "bilinear"  # point, bilinear, trilinear, ewa
    wrap: str = "repeat"  # repeat, clamp, black
    scale: float = 1.0
    invert: bool = False
    max_anisotropy: float = 8.0
    # Which channel a float texture reads (LuxCore ``channel``: ``alpha``,
    # ``red``, ``mean``, ...); None is the renderer's default (luminance/mean).
    channel: str | None = None


@dataclass
class CheckerboardTexture(Texture):
    tex1: Value = 1.0
    tex2: Value = 0.0
    mapping: UVMapping = field(default_factory=UVMapping)
    dimension: int = 2


@dataclass
class ScaleTexture(Texture):
    """``tex * scale``."""

    tex: Value = 1.0
    scale: Value = 1.0


@dataclass
class MixTexture(Texture):
    """``(1 - amount) * tex1 + amount * tex2``: `amount` weights `tex2`."""

    tex1: Value = 0.0
    tex2: Value = 1.0
    amount: Value = 0.5


@dataclass
class ConstantTexture(Texture):
    value: Value = 1.0


@dataclass
class ProceduralTexture(Texture):
    """A procedural texture kept by its source name (``fbm``, ``wrinkled``,
    ``marble``, ``windy``, ``dots``, ``bilerp``, ``uv``, ``ptex``, ...), its
    parameters in the source's vocabulary, and the format that defines it."""

    type: str = ""
    source_format: str = ""
    params: dict = field(default_factory=dict)
    mapping: UVMapping = field(default_factory=UVMapping)
