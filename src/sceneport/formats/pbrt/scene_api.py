"""The part of the directive-to-scene lowering that pbrt and LuxRender v1
share: LuxRender v1's scene API is pbrt's (LuxRender core/api.cpp and
context.cpp descend from pbrt-v1's api.cpp), so block structure, named
coordinate systems, object instancing and the render-option rule read the
same in both. What differs stays in each reader: how a transform is applied
(pbrt's ActiveTransform, LuxRender's MotionBegin), LookAt's frame, the
parameters a directive sees (pbrt-v4's Attribute), and every type's semantics.

A reader subclasses `DirectiveReader`, sets `format_name`, `scene`, `gs` (a
graphics state with `ctm`, `reverse`, `material`, and `copy()`), and defines
`colour_types`, `tex_key`, `_colour_value`, `_apply`, `camera`, `film`, `pixel_filter`, `sampler`, `texture`, `material`,
`light`, `shape`.
"""

from __future__ import annotations

import contextlib
import gc
import os

import numpy as np

from ...diagnostics import Diagnostics, SceneError, SourceLoc
from ...scene import shapes as S
from ...scene import textures as T
from . import transforms as X
from .parser import Directive, ParamSet, Parser


class DirectiveReader:
    """Handlers of the directives both syntaxes have, and the driver."""

    format_name: str = ""
    # The parameter types a colour-valued ("spectrum") material or texture
    # parameter may have, "texture" included.
    colour_types: tuple[str, ...] = ()

    def __init__(self, path: str, diags: Diagnostics):
        self.path = path
        self.diags = diags
        self.stack: list[tuple[str, object, Directive]] = []  # (block kind, saved state, its Begin)
        self.named_cs: dict[str, list] = {}
        self.tex_keys: dict[tuple[str, str], str] = {}
        self.anon_materials = 0
        self.current_group: S.ObjectGroup | None = None
        self.in_world = False

    # ----------------------------------------------------------------- helpers

    def warn(self, code: str, message: str, loc: SourceLoc | None, severity: str = "warning"):
        self.diags.add(code, message, loc, severity, (self.format_name,))

    def _transforms(self):
        """(start, end) object-to-world; end is None when it equals start."""
        m0, m1 = self.gs.ctm
        # `is` first: readers share one array for both when no motion is
        # given; (==).all() is np.array_equal for two 4x4 arrays, cheaper.
        return m0.copy(), (None if m0 is m1 or (m0 == m1).all() else m1.copy())

    def _resolve(self, filename: str) -> str:
        return filename if os.path.isabs(filename) else os.path.join(self.scene.base_dir, filename)

    def _params(self, d: Directive, target: str) -> ParamSet:
        """The parameters directive `d` lowers with (pbrt-v4 adds the
        Attribute defaults of `target`)."""
        return d.params

    def value(self, ps: ParamSet, name: str, default, kind: str = "spectrum"):
        """A material/texture parameter: a value, or a TextureRef. `kind` is
        "float" or "spectrum" (a colour, read by `_colour_value`)."""
        types = ("float", "texture") if kind == "float" else self.colour_types
        p = ps.find(name, types)
        if p is None:
            return default
        if p.type == "texture":
            if len(p.values) != 1:
                raise SceneError(f"parameter {p.decl}: expected one texture name", p.loc)
            return T.TextureRef(self.tex_key(p.values[0], kind, p))
        if kind == "float":
            if len(p.values) != 1:
                raise SceneError(f"parameter {p.decl}: expected one value, got {len(p.values)}", p.loc)
            return float(p.values[0])
        return self._colour_value(p)

    @staticmethod
    def _look_at(eye, target, up) -> np.ndarray:
        return X.look_at(eye, target, up)

    def _ply_mesh(self, filename: str, loc: SourceLoc | None) -> S.MeshData:
        """A lazily loaded PLY mesh of a "plymesh" shape; a missing file is an
        error at `loc`."""
        full = self._resolve(filename)
        if not os.path.exists(full):
            raise SceneError(f"plymesh: mesh file not found: '{filename}'", loc)
        self.scene.source_files.append(full)
        from ...assets.ply import read_ply
        return S.MeshData(loader=lambda f=full: read_ply(f), source_file=filename, source_format="ply")

    # ------------------------------------------------------------ the driver

    def run(self, directives: list[Directive]):
        handlers: dict = {}  # directive name -> bound handler, looked up once per name
        for d in directives:
            handler = handlers.get(d.name)
            if handler is None:
                handler = handlers[d.name] = getattr(self, "_d_" + d.name)
            handler(d)
        self._check_closed()
        self._finish()
        return self.scene

    def _check_closed(self):
        if self.stack:
            kind, _, d = self.stack[-1]
            raise SceneError(f"{kind}Begin without a matching {kind}End", d.loc)
        if self.current_group is not None:
            raise SceneError("ObjectBegin without ObjectEnd", None)
        if not self.in_world:
            raise SceneError("no WorldBegin: the file has no scene description", SourceLoc(self.path))

    def _finish(self):
        pass

    # ------------------------------------------------------------ directives

    def _d_Include(self, d):
        pass  # the parser has inlined the file

    def _d_WorldBegin(self, d):
        if self.in_world:
            raise SceneError("WorldBegin inside the world block", d.loc)
        self.in_world = True
        self.named_cs["world"] = [np.eye(4), np.eye(4)]
        identity = np.eye(4)
        self.gs.ctm = [identity, identity]  # one array while there is no motion (see the readers' _apply)

    def _d_AttributeBegin(self, d):
        self.stack.append(("Attribute", self.gs.copy(), d))

    def _d_AttributeEnd(self, d):
        if not self.stack or self.stack[-1][0] != "Attribute":
            raise SceneError("AttributeEnd without a matching AttributeBegin", d.loc)
        self.gs = self.stack.pop()[1]

    def _d_TransformBegin(self, d):
        self.stack.append(("Transform", self.gs.copy(), d))

    def _d_TransformEnd(self, d):
        if not self.stack or self.stack[-1][0] != "Transform":
            raise SceneError("TransformEnd without a matching TransformBegin", d.loc)
        self.gs.ctm = self.stack.pop()[1].ctm

    def _d_Translate(self, d):
        self._apply(X.translate(*d.args))

    def _d_Scale(self, d):
        self._apply(X.scale(*d.args))

    def _d_Rotate(self, d):
        self._apply(X.rotate(*d.args))

    def _d_LookAt(self, d):
        try:
            self._apply(self._look_at(d.args[0:3], d.args[3:6], d.args[6:9]))
        except ValueError as e:
            raise SceneError(str(e), d.loc) from None

    def _d_ConcatTransform(self, d):
        self._apply(X.from_pbrt_matrix(d.args[0]))

    def _d_CoordinateSystem(self, d):
        self.named_cs[d.args[0]] = [m.copy() for m in self.gs.ctm]

    def _d_ReverseOrientation(self, d):
        self.gs.reverse = not self.gs.reverse

    def _render_option(self, d):
        if self.in_world:
            raise SceneError(f"{d.name} is not allowed inside the world block", d.loc)

    def _d_Camera(self, d):
        self._render_option(d)
        self.camera(d)

    def _d_Film(self, d):
        self._render_option(d)
        self.film(d)

    def _d_PixelFilter(self, d):
        self._render_option(d)
        self.pixel_filter(d)

    def _d_Sampler(self, d):
        self._render_option(d)
        self.sampler(d)

    def _d_Texture(self, d):
        self.texture(d)

    def _d_Material(self, d):
        ps = self._params(d, "material")
        self.anon_materials += 1
        name = f"material-{self.anon_materials}"
        self.scene.materials[name] = self.material(d.args[0], ps, name, d)
        self.gs.material = name

    def _d_MakeNamedMaterial(self, d):
        name = d.args[0]
        ps = self._params(d, "material")
        mtype = ps.string("type")
        if mtype is None:
            raise SceneError(f"MakeNamedMaterial \"{name}\": needs \"string type\"", d.loc)
        if name in self.scene.materials:
            self.warn("duplicate", f"material \"{name}\" redefined; the later definition is used", d.loc)
        self.scene.materials[name] = self.material(mtype, ps, name, d)

    def _d_NamedMaterial(self, d):
        name = d.args[0]
        if name not in self.scene.materials:
            raise SceneError(f"NamedMaterial: material \"{name}\" is not defined", d.loc)
        self.gs.material = name

    def _d_LightSource(self, d):
        self.light(d)

    def _d_Shape(self, d):
        if not self.in_world:
            raise SceneError("Shape before WorldBegin", d.loc)
        self.shape(d)

    def _d_ObjectBegin(self, d):
        if self.current_group is not None:
            raise SceneError("ObjectBegin inside another ObjectBegin", d.loc)
        self.stack.append(("Attribute", self.gs.copy(), d))
        # The instance's CTM applies on top of each shape's own CTM, so the
        # shape CTMs are already the canonical group-relative transforms.
        self.current_group = S.ObjectGroup(d.args[0])

    def _d_ObjectEnd(self, d):
        if self.current_group is None:
            raise SceneError("ObjectEnd without ObjectBegin", d.loc)
        g = self.current_group
        if g.name in self.scene.groups:
            self.warn("duplicate", f"object \"{g.name}\" redefined", d.loc)
        self.scene.groups[g.name] = g
        self.current_group = None
        if not self.stack or self.stack[-1][0] != "Attribute":
            raise SceneError("ObjectEnd does not close the block its ObjectBegin opened", d.loc)
        self.gs = self.stack.pop()[1]

    def _d_ObjectInstance(self, d):
        name = d.args[0]
        if name not in self.scene.groups:
            raise SceneError(f"ObjectInstance: object \"{name}\" is not defined", d.loc)
        m0, m1 = self._transforms()
        self.scene.instances.append(S.Instance(name, m0, transform_end=m1))


@contextlib.contextmanager
def paused_gc():
    """The cyclic garbage collector off while a reader builds its hundreds of
    thousands of small objects (directives, parameters, shapes), none of them
    garbage yet: each collection would walk them all again, a third of the
    parse time of a file of many statements. Restored afterwards."""
    was_enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if was_enabled:
            gc.enable()


def quadric(stype: str, ps: ParamSet, common: dict) -> S.Shape | None:
    """A "sphere", "disk" or "cylinder" shape with pbrt's defaults (pbrt-v3
    src/shapes/sphere.cpp, disk.cpp, cylinder.cpp; LuxRender v1 keeps pbrt's
    shapes and their parameters); None for another type."""
    if stype == "sphere":
        return S.Sphere(**common, radius=ps.float("radius", 1.0), z_min=ps.float("zmin"), z_max=ps.float("zmax"),
                        phi_max=ps.float("phimax", 360.0))
    if stype == "disk":
        return S.Disk(**common, radius=ps.float("radius", 1.0), inner_radius=ps.float("innerradius", 0.0),
                      height=ps.float("height", 0.0), phi_max=ps.float("phimax", 360.0))
    if stype == "cylinder":
        return S.Cylinder(**common, radius=ps.float("radius", 1.0), z_min=ps.float("zmin", -1.0),
                          z_max=ps.float("zmax", 1.0), phi_max=ps.float("phimax", 360.0))
    return None


def window(ps: ParamSet, name: str, directive: str, loc: SourceLoc | None = None) -> tuple | None:
    """A "float <name>" of 4 values (screenwindow, cropwindow), or None;
    another count is an error at `loc` (None: at the parameter)."""
    values = ps.floats(name)
    if values is None:
        return None
    if len(values) != 4:
        raise SceneError(f"{directive}: \"float {name}\" needs 4 values", loc or ps.find(name).loc)
    return tuple(float(x) for x in values)


def report_unused(parser: Parser, diags: Diagnostics, format_name: str, used_by: str) -> None:
    """An `unused-parameter` warning for every parameter no lowering looked
    up (pbrt-v4's rule)."""
    for p in parser.all_params:
        if not p.looked_up:
            diags.add("unused-parameter", f"parameter {p.decl} is not used by {used_by}", p.loc,
                      "warning", (format_name,))


def tri_indices(idx: np.ndarray, n_points: int, d: Directive) -> np.ndarray:
    """Triangle vertex indices as an (n, 3) array, checked against `n_points`."""
    if idx.size % 3:
        raise SceneError(f"{d.args[0]}: {idx.size} indices is not a multiple of 3", d.loc)
    if idx.size and (idx.min() < 0 or idx.max() >= n_points):
        bad = int(idx.max()) if idx.max() >= n_points else int(idx.min())
        raise SceneError(f"{d.args[0]}: index {bad} out of range for {n_points} points", d.loc)
    return idx.reshape(-1, 3)


def plain(values) -> list:
    """A parameter's values as a plain list (kept in Unknown records)."""
    return values.tolist() if isinstance(values, np.ndarray) else list(values)


def keep_rest(ps: ParamSet, prefix: str = "") -> dict:
    """The parameters nobody has looked up, as ``"<prefix><type> <name>"`` ->
    values, now marked as looked up: what an `Unknown` record or an option's
    `params` keeps verbatim so that the same format's writer can write it back."""
    kept = {}
    for p in ps:
        if not p.looked_up:
            p.looked_up = True
            kept[f"{prefix}{p.type} {p.name}"] = plain(p.values)
    return kept
