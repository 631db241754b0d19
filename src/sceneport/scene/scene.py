"""The canonical scene: what every reader produces and every writer consumes."""

from __future__ import annotations

from dataclasses import field

from ..diagnostics import Diagnostics
from .camera import RenderOptions
from .lights import Light
from .materials import Material
from .media import Medium
from .modelclass import dataclass  # dataclasses.dataclass, cheaper to create (see modelclass.py)
from .shapes import Instance, ObjectGroup, Shape
from .textures import Texture


@dataclass
class Scene:
    """World space is kept as authored (no axis swap).

    `materials`, `textures`, `media` and `groups` are keyed by name; shapes,
    lights and instances refer to them by name. `base_dir` is the folder that
    relative file names (meshes, images, spectra) are relative to.
    `source_format` names the format it was read from. `diagnostics` holds what
    the reader reported.
    """

    options: RenderOptions = field(default_factory=RenderOptions)
    textures: dict[str, Texture] = field(default_factory=dict)
    materials: dict[str, Material] = field(default_factory=dict)
    media: dict[str, Medium] = field(default_factory=dict)
    lights: list[Light] = field(default_factory=list)
    shapes: list[Shape] = field(default_factory=list)
    groups: dict[str, ObjectGroup] = field(default_factory=dict)
    instances: list[Instance] = field(default_factory=list)
    base_dir: str = "."
    source_format: str = ""
    source_files: list[str] = field(default_factory=list)  # every file read, for overwrite checks
    diagnostics: Diagnostics = field(default_factory=Diagnostics)

    def all_shapes(self):
        """Top-level shapes and the shapes of every group."""
        yield from self.shapes
        for g in self.groups.values():
            yield from g.shapes

    def summary(self) -> dict:
        from collections import Counter
        return {
            "camera": self.options.camera.projection,
            "resolution": [self.options.film.width, self.options.film.height],
            "integrator": self.options.integrator.kind,
            "sampler": f"{self.options.sampler.kind} ({self.options.sampler.spp} spp)",
            "materials": dict(Counter(type(m).__name__ for m in self.materials.values())),
            "textures": dict(Counter(type(t).__name__ for t in self.textures.values())),
            "lights": dict(Counter(type(l).__name__ for l in self.lights)),
            "shapes": dict(Counter(type(s).__name__ for s in self.all_shapes())),
            "area_lights": sum(1 for s in self.all_shapes() if s.emission is not None),
            "media": dict(Counter(type(m).__name__ for m in self.media.values())),
            "groups": len(self.groups),
            "instances": len(self.instances),
        }
