"""LuxCore SDL reader: a .cfg (render settings naming a .scn) or a .scn, to
the canonical Scene.

Names and defaults are those of LuxCore's own parsers (src/slg/scene/
parsecamera.cpp, parsematerials.cpp, parsetextures.cpp, parselights.cpp,
parseobjects.cpp, parseshapes.cpp, parsevolumes.cpp; src/slg/film/
filmproperties.cpp). Every property the lowering does not read is reported as
`unused-parameter` with its location.
"""

from __future__ import annotations

import dataclasses
import math
import os

import numpy as np

from ...assets.ply import read_ply
from ...diagnostics import Diagnostics, SceneError, SourceLoc
from ...scene import lights as L
from ...scene import materials as M
from ...scene import media as V
from ...scene import shapes as S
from ...scene import textures as T
from ...scene.scene import Scene
from ...scene.spectra import RGB
from ...passes import procedural as proc
from . import props as P
from . import densitygrid as dg
from . import semantics as sem

FMT = ("luxcore",)


def read_text(path: str) -> str:
    try:
        with open(path, "rb") as f:
            data = f.read()
    except OSError as e:
        raise SceneError(f"cannot read '{path}': {e.strerror}") from None
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as e:
        head = data[:e.start].decode("utf-8")
        line = head.count("\n") + 1
        col = len(head) - (head.rfind("\n") + 1) + 1
        raise SceneError(f"file is not valid UTF-8 (byte 0x{data[e.start]:02x})",
                         SourceLoc(path, line, col)) from None


def _search_dirs(path: str) -> list[str]:
    """Where LuxCore file names may be relative to: LuxCore opens them from
    the folder it was started in, usually the root of a scene tree above
    the .cfg (LuxCore's scenes say ``scenes/cornell/box.ply``). We try the
    .cfg/.scn folder and each of its parents."""
    d = os.path.dirname(os.path.abspath(path))
    out = []
    while True:
        out.append(d)
        parent = os.path.dirname(d)
        if parent == d:
            return out
        d = parent


class _Reader:
    def __init__(self, path: str, diagnostics: Diagnostics):
        self.path = os.path.abspath(path)
        self.diags = diagnostics
        self.props = P.Properties()
        self.scene = Scene(source_format="luxcore")
        self.motion_times: tuple[float, float] | None = None  # of the first moving object (motion)
        self.dirs: list[str] = []
        self.texture_props: dict[str, str] = {}  # fresnel textures by name -> type
        self.volume_textures: set[str] = set()  # textures read into grid media

    # ---------------------------------------------------------------- files
    def asset(self, name: str, loc: SourceLoc, what: str) -> str:
        """A file the scene names, as a path relative to `Scene.base_dir`
        when it lies below it (so that writers keep the layout), else absolute."""
        path = os.path.abspath(self.resolve(name, loc, what))
        rel = os.path.relpath(path, os.path.dirname(self.path))
        return path if rel.startswith("..") else rel.replace(os.sep, "/")

    def resolve(self, name: str, loc: SourceLoc, what: str) -> str:
        if os.path.isabs(name):
            if os.path.exists(name):
                return name
        else:
            for d in self.dirs:
                cand = os.path.join(d, name)
                if os.path.exists(cand):
                    return cand
        raise SceneError(f"{what} not found: '{name}'", loc)

    def load(self) -> Scene:
        text = read_text(self.path)
        self.dirs = _search_dirs(self.path)
        P.parse(text, self.path, self.props)
        self.scene.source_files.append(self.path)
        scn = self.props.get("scene.file")
        if scn is not None:
            scn_path = self.resolve(scn.values[0], scn.value_loc(), "scene file")
            self.scene.source_files.append(os.path.abspath(scn_path))
            P.parse(read_text(scn_path), scn_path, self.props)
            # names in the .scn are relative to the same root; add its folders too
            for d in _search_dirs(scn_path):
                if d not in self.dirs:
                    self.dirs.append(d)
        self.scene.base_dir = os.path.dirname(self.path)
        self.lower()
        self.props.report(self.diags)
        self.scene.diagnostics = self.diags
        return self.scene

    # ---------------------------------------------------------------- values
    def _num(self, p: P.Prop, i: int) -> float:
        try:
            return float(p.values[i])
        except ValueError:
            raise SceneError(f"property '{p.name}': expected a number, found '{p.values[i]}'",
                             p.value_loc(i)) from None

    def floats(self, name: str, n: int | None = None, default=None):
        p = self.props.get(name)
        if p is None:
            return default
        if n is not None and len(p.values) != n:
            raise SceneError(f"property '{p.name}': expected {n} number(s), found {len(p.values)}", p.loc)
        return [self._num(p, i) for i in range(len(p.values))]

    def float(self, name: str, default: float) -> float:
        v = self.floats(name, 1)
        return default if v is None else v[0]

    def int(self, name: str, default: int) -> int:
        p = self.props.get(name)
        if p is None:
            return default
        v = self._num(p, 0)
        if v != int(v):
            raise SceneError(f"property '{p.name}': expected an integer, found '{p.values[0]}'", p.value_loc())
        return int(v)

    def string(self, name: str, default: str | None) -> str | None:
        p = self.props.get(name)
        return default if p is None else " ".join(p.values)

    def bool(self, name: str, default: bool) -> bool:
        p = self.props.get(name)
        if p is None:
            return default
        v = p.values[0].lower()
        if v in ("1", "true"):
            return True
        if v in ("0", "false"):
            return False
        raise SceneError(f"property '{p.name}': expected a boolean (0/1/true/false), found '{p.values[0]}'",
                         p.value_loc())

    def colour(self, name: str, default):
        """A colour property (1 or 3 numbers, or a constant texture's name)."""
        p = self.props.get(name)
        if p is None:
            return default
        vals = self._implicit_constant(p)
        if vals is None:
            const = self._constant_texture(" ".join(p.values))
            if const is None:
                vals = [self._num(p, i) for i in range(len(p.values))]  # raises on the first non-number
            return const
        return self._as_value(p, vals)

    @staticmethod
    def _implicit_constant(p: P.Prop) -> list[float] | None:
        """slg/scene/parsetextures.cpp Scene::GetTexture: a value that names no
        texture is split at blanks into numbers, so "0.5 0.2 0.1" quoted as one
        string is a colour too. None when they are not all numbers."""
        try:
            return [float(x) for v in p.values for x in v.split()]
        except ValueError:
            return None

    def _constant_texture(self, name: str):
        """The value of a constfloat1/constfloat3 texture `name`, else None
        (Blender exports write volume IORs as such textures)."""
        if self.string(f"scene.textures.{name}.type", None) in ("constfloat1", "constfloat3"):
            return self.colour(f"scene.textures.{name}.value", 1.0)
        return None

    def _as_value(self, p: P.Prop, vals: list[float]):
        if len(vals) == 1:
            return vals[0]
        if len(vals) == 3:
            return RGB(*vals)
        raise SceneError(f"property '{p.name}': expected 1 or 3 numbers, found {len(vals)}", p.loc)

    def value(self, name: str, default):
        """A texture-valued property: numbers (a constant) or a texture name."""
        p = self.props.get(name)
        if p is None:
            return default
        # slg/scene/parsetextures.cpp Scene::GetTexture: a texture name first,
        # then an implicit constant
        if len(p.values) == 1 and p.values[0] in self.tex_names:
            return T.TextureRef(p.values[0])
        vals = self._implicit_constant(p)
        if vals is None:
            if len(p.values) != 1:
                raise SceneError(f"property '{p.name}': expected numbers or one texture name", p.loc)
            raise SceneError(f"property '{p.name}': undefined texture '{p.values[0]}'", p.value_loc())
        return self._as_value(p, vals)

    def matrix(self, name: str):
        v = self.floats(name, 16)
        if v is None:
            return None
        # luxrays Property::Get<Matrix4x4>: 16 numbers, column by column
        return np.array(v, dtype=np.float64).reshape(4, 4).T.copy()

    def motion(self, pre: str, name: str):
        """slg/scene/parseobjects.cpp: `motion.N.time` (increasing) with
        `motion.N.transformation` (object-to-world at that time). The model
        holds two times: the first and last steps; the scene's transform
        times become theirs. None without motion."""
        steps = sorted(int(x) for x in self.props.names(pre + "motion.") if x.isdigit())
        if not steps:
            return None
        times = [self.float(f"{pre}motion.{i}.time", 0.0) for i in steps]
        mats = [self.matrix(f"{pre}motion.{i}.transformation") for i in steps]
        if any(x is None for x in mats):
            raise SceneError(f"object '{name}': a motion step without a transformation", self.loc(pre + "motion."))
        if len(steps) > 2:
            self.approx(f"{pre}motion.{steps[1]}.time", f"object '{name}': {len(steps)} motion steps kept as the "
                        "first and the last (linear between them)")
        # the model has one pair of transform times for the whole scene
        first = self.motion_times is None
        if first:
            self.motion_times = (times[0], times[-1])
            self.scene.options.transform_times = self.motion_times
        elif self.motion_times != (times[0], times[-1]):
            t0, t1 = self.motion_times
            self.approx(f"{pre}motion.{steps[0]}.time", f"object '{name}': motion from {times[0]:g} to "
                        f"{times[-1]:g} read as over the times of the first moving object ({t0:g} to {t1:g})")
        return mats[0], mats[-1]

    def vec3(self, name: str, default):
        v = self.floats(name, 3)
        return tuple(default) if v is None else tuple(v)

    def loc(self, name: str) -> SourceLoc | None:
        p = self.props.by_name.get(name)
        return p.loc if p else None

    def first_loc(self, prefix: str) -> SourceLoc | None:
        props = self.props.with_prefix(prefix)
        return props[0].loc if props else None

    def approx(self, name: str, message: str) -> None:
        self.diags.add("approximated", message, self.loc(name), "warning", FMT)

    # ---------------------------------------------------------------- lowering
    def lower(self) -> None:
        self.tex_names = self.props.names("scene.textures.")
        self.vol_names = self.props.names("scene.volumes.")
        self.mat_names = self.props.names("scene.materials.")
        self.lower_options()
        self.lower_camera()
        for n in self.vol_names:
            self.lower_volume(n)
        for n in self.tex_names:
            self.lower_texture(n)
        for n in self.mat_names:
            self.lower_material(n)
        self.shape_defs: dict[str, _ShapeDef] = {}
        for n in self.props.names("scene.shapes."):
            self.shape_defs[n] = self.lower_shape_def(n)
        for n in self.props.names("scene.objects."):
            self.lower_object(n)
        if self.autofocus:
            self.resolve_autofocus()
        for n in self.props.names("scene.lights."):
            self.lower_light(n)
        self.lower_legacy_lights()

    def lower_options(self) -> None:
        o = self.scene.options
        o.film.width = self.int("film.width", 640)
        o.film.height = self.int("film.height", 480)
        o.film.filename = self.string("image.filename", None)
        # the first RGB output of the pipeline is the image the scene asks for;
        # other outputs (AOVs) are not part of the model and stay unused
        for n in self.props.names("film.outputs."):
            t = self.props.by_name.get(f"film.outputs.{n}.type")
            if t is not None and t.values[0].upper() in ("RGB_IMAGEPIPELINE", "RGB_TONEMAPPED"):
                t.used = True
                self.int(f"film.outputs.{n}.index", 0)
                fname = self.string(f"film.outputs.{n}.filename", None)
                o.film.filename = o.film.filename or fname
                break
        # pixel filter (film.filter.*; the older names are filter.*)
        ftype = (self.string("film.filter.type", None) or self.string("filter.type", "BLACKMANHARRIS")).upper()
        width = self.float("film.filter.width", self.float("filter.width", 1.5))
        xw = self.float("film.filter.xwidth", width)
        yw = self.float("film.filter.ywidth", width)
        kinds = {"BOX": "box", "GAUSSIAN": "gaussian", "MITCHELL": "mitchell", "MITCHELL_SS": "mitchell",
                 "BLACKMANHARRIS": "gaussian", "NONE": "box"}
        o.filter.kind = kinds.get(ftype, "gaussian")
        o.filter.radius = (xw, yw)
        if ftype == "BLACKMANHARRIS":
            self.approx("film.filter.type", "LuxCore's default Blackman-Harris filter is approximated by a gaussian")
        elif ftype not in kinds:
            self.approx("film.filter.type", f"pixel filter '{ftype}' is approximated by a gaussian")
        if ftype == "GAUSSIAN":
            alpha = self.float("film.filter.gaussian.alpha", 2.0)
            o.filter.sigma = 1.0 / math.sqrt(2.0 * alpha)
        # sampler and halt condition
        stype = (self.string("sampler.type", "SOBOL") or "SOBOL").upper()
        o.sampler.kind = {"SOBOL": "sobol", "RANDOM": "independent", "METROPOLIS": "independent",
                          "TILEPATHSAMPLER": "sobol"}.get(stype, "sobol")
        if stype == "METROPOLIS":
            self.approx("sampler.type", "the METROPOLIS sampler becomes an independent sampler")
        spp = self.int("batch.haltspp", 0)
        o.sampler.spp = spp if spp > 0 else 16
        o.params["luxcore:batch.halttime"] = self.float("batch.halttime", 0.0)
        seed = self.int("renderengine.seed", 0)
        o.sampler.seed = seed or None
        # engine and depth
        engine = (self.string("renderengine.type", "PATHCPU") or "PATHCPU").upper()
        o.integrator.kind = {"PATHCPU": "volpath", "PATHOCL": "volpath", "TILEPATHCPU": "volpath",
                             "TILEPATHOCL": "volpath", "RTPATHCPU": "volpath", "RTPATHOCL": "volpath",
                             "BIDIRCPU": "bdpt", "BIDIRVMCPU": "bdpt", "LIGHTCPU": "lightpath"}.get(engine, "volpath")
        if engine not in ("PATHCPU", "PATHOCL", "TILEPATHCPU", "TILEPATHOCL", "RTPATHCPU", "RTPATHOCL",
                          "BIDIRCPU", "LIGHTCPU"):
            self.approx("renderengine.type", f"render engine {engine} becomes a path tracer")
        # path.pathdepth.* (path.maxdepth is the older name of all four) count
        # path vertices after the camera, as Mitsuba's max_depth does: pbrt's
        # bounces plus one. Measured with pyluxcore 2.11 on LuxCore's cornell:
        # depth 5 renders as Mitsuba 3 max_depth 5 (mean 0.248 vs 0.253; depth
        # 4: 0.222), and depths 1 and 2 both give direct lighting only.
        legacy = self.int("path.maxdepth", -1)  # the old name sets all four limits (pathtracer.cpp)
        total = self.int("path.pathdepth.total", legacy if legacy >= 0 else 6)
        subs = {key: self.int(key, legacy if legacy >= 0 else default)
                for key, default in (("path.pathdepth.diffuse", 4), ("path.pathdepth.glossy", 4),
                                     ("path.pathdepth.specular", 6))}
        # one canonical depth: the total, capped by the diffuse limit (LuxCore's
        # defaults stop diffuse paths at 4 bounces, which matters most)
        depth = min(total, subs["path.pathdepth.diffuse"])
        o.integrator.max_depth = max(1, depth - 1)
        if any(v != depth for v in subs.values()) or total != depth:
            self.diags.add("approximated", f"LuxCore's path depths (total {total}, " + ", ".join(
                f"{k.split('.')[-1]} {v}" for k, v in subs.items()) + f") become one maximum depth of {max(1, depth - 1)} bounces",
                self.loc("path.pathdepth.total") or self.loc("path.maxdepth"), "warning", FMT)
        for key in ("path.russianroulette.depth", "path.russianroulette.cap",
                    "path.clamping.variance.maxvalue"):
            p = self.props.get(key)
            if p is not None:
                o.params["luxcore:" + key] = " ".join(p.values)
        self.lower_pipeline()

    def lower_pipeline(self) -> None:
        """The first image pipeline's linear scale is the film exposure; a
        gamma or a display tone map is not part of the scene's radiometry."""
        film = self.scene.options.film
        for prefix in ("film.imagepipelines.0.", "film.imagepipeline."):
            steps = self.props.names(prefix)
            if not steps:
                continue
            for step in steps:
                kind = (self.string(f"{prefix}{step}.type", "") or "").upper()
                if kind == "TONEMAP_LINEAR":
                    film.exposure *= self.float(f"{prefix}{step}.scale", 1.0)
                elif kind == "GAMMA_CORRECTION":
                    self.float(f"{prefix}{step}.value", 2.2)
                    self.diags.add("dropped", "the image pipeline's gamma correction is display encoding, "
                                   "not part of the scene", self.loc(f"{prefix}{step}.type"), "note", FMT)
                else:
                    self.diags.add("dropped", f"image pipeline step {kind} is not kept",
                                   self.loc(f"{prefix}{step}.type"), "warning", FMT)
            break

    def lower_camera(self) -> None:
        cam = self.scene.options.camera
        ctype = (self.string("scene.camera.type", "perspective") or "perspective").lower()
        if ctype not in ("perspective", "orthographic", "environment"):
            raise SceneError(f"unknown camera type '{ctype}'", self.loc("scene.camera.type"))
        cam.projection = {"environment": "spherical"}.get(ctype, ctype)
        legacy = self.floats("scene.camera.lookat", 6)
        if legacy is not None:
            orig, target = tuple(legacy[:3]), tuple(legacy[3:])
        else:
            orig = self.vec3("scene.camera.lookat.orig", (0.0, 10.0, 0.0))
            target = self.vec3("scene.camera.lookat.target", (0.0, 0.0, 0.0))
        up = self.vec3("scene.camera.up", (0.0, 0.0, 1.0))
        d = np.subtract(target, orig).astype(np.float64)
        if np.linalg.norm(d) == 0:
            raise SceneError("camera lookat: the target is the origin", self.loc("scene.camera.lookat.orig")
                             or self.loc("scene.camera.lookat"))
        d /= np.linalg.norm(d)
        # LuxCore's right is cross(dir, up) and it is image right with the
        # default screen window (luxrays transform.cpp LookAt,
        # slg/cameras/perspective.cpp); pbrt's right is cross(up, dir).
        lux_right = np.cross(d, up)
        if np.linalg.norm(lux_right) == 0:
            raise SceneError("camera up is parallel to the view direction", self.loc("scene.camera.up"))
        lux_right /= np.linalg.norm(lux_right)
        true_up = np.cross(lux_right, d)
        window = self.floats("scene.camera.screenwindow", 4)
        right = lux_right
        w, h = self.scene.options.film.width, self.scene.options.film.height
        if window is not None:
            x0, x1, y0, y1 = window
            if x0 > x1:  # a mirrored window: image right is LuxCore's left
                right = -lux_right
                x0, x1 = -x0, -x1
            if y0 > y1:
                true_up = -true_up
                y0, y1 = -y0, -y1
            ratio = w / h
            default = (-ratio, ratio, -1.0, 1.0) if ratio >= 1 else (-1.0, 1.0, -1 / ratio, 1 / ratio)
            cam.screen_window = None if np.allclose((x0, x1, y0, y1), default) else (x0, x1, y0, y1)
            # with an explicit window the fov spans screen coordinates -1..1,
            # which the pbrt-style window puts on the shorter axis
            cam.fov_axis = "smaller"
        else:
            # LuxCore's default window is +-1 along the LONGER axis and its
            # fieldofview applies there (rendered, FORMAT-FACTS "Camera")
            cam.fov_axis = "larger"
        m = np.eye(4)
        m[:3, 0], m[:3, 1], m[:3, 2], m[:3, 3] = right, true_up, d, orig
        cam.transform = m
        cam.fov = self.float("scene.camera.fieldofview", 45.0)
        cam.lens_radius = self.float("scene.camera.lensradius", 0.0)
        cam.focus_distance = self.float("scene.camera.focaldistance", 10.0)
        # resolved once the shapes are read (`autofocus`)
        self.autofocus = self.bool("scene.camera.autofocus.enable", False)
        near = self.floats("scene.camera.cliphither", 1)
        far = self.floats("scene.camera.clipyon", 1)
        cam.near_clip = None if near is None else near[0]
        cam.far_clip = None if far is None else far[0]
        cam.shutter_open = self.float("scene.camera.shutteropen", 0.0)
        cam.shutter_close = self.float("scene.camera.shutterclose", 1.0)
        vol = self.string("scene.camera.volume", None)
        default_vol = self.string("scene.world.volume.default", None)
        self.world_volume = default_vol
        for name, key in ((vol, "scene.camera.volume"), (default_vol, "scene.world.volume.default")):
            if name is not None and name not in self.vol_names:
                raise SceneError(f"undefined volume '{name}'", self.loc(key))
        # slg/scene/parsecamera.cpp: scene.camera.volume is read only with
        # autovolume off; on (the default), the camera takes the volume on the
        # near side of what the screen's middle ray hits, or the world default
        if self.bool("scene.camera.autovolume.enable", True) and vol is not None:
            self.approx("scene.camera.volume", "camera volume with autovolume on (LuxCore's default): LuxCore "
                        "uses the volume the view's middle ray finds; read as the camera's medium")
        cam.medium = vol or default_vol

    # ---------------------------------------------------------------- volumes
    def lower_volume(self, name: str) -> None:
        pre = f"scene.volumes.{name}."
        vtype = self.string(pre + "type", "homogeneous")
        self.volume_ior = getattr(self, "volume_ior", {})
        ior = self.props.get(pre + "ior")
        if ior is not None:
            self.volume_ior[name] = self.colour(pre + "ior", 1.0)
            if not isinstance(self.volume_ior[name], float):
                raise SceneError(f"property '{ior.name}': expected one number", ior.value_loc())
        # heterogeneous volumes take textures here (heterogeneous_volume)
        absorption = self.colour(pre + "absorption", 0.0) if vtype != "heterogeneous" else None
        if vtype == "clear":
            med = V.HomogeneousMedium(name=name, sigma_a=absorption, sigma_s=0.0)
        elif vtype == "homogeneous":
            scattering = self.colour(pre + "scattering", 0.0)
            g = self.colour(pre + "asymmetry", 0.0)
            if isinstance(g, RGB):
                if not (g.r == g.g == g.b):
                    self.approx(pre + "asymmetry", f"volume '{name}': a per-channel asymmetry becomes its mean")
                g = (g.r + g.g + g.b) / 3
            med = V.HomogeneousMedium(name=name, sigma_a=absorption, sigma_s=scattering, g=float(g))
            if g:
                # slg/volumes/volume.cpp SchlickScatter (k = 1.55 g - 0.55 g^3, the
                # same sign as g; measured in tests/test_luxcore_media.py)
                self.diags.add("approximated", f"volume '{name}': LuxCore's Schlick phase function becomes "
                               f"Henyey-Greenstein g {float(g):g}", self.loc(pre + "asymmetry"), "note", FMT)
            # slg/volumes/homogenous.cpp: without multiscattering (the default) a
            # ray that starts at a scattering event in the volume does not scatter
            # again, it is only attenuated: single scattering
            med.single_scattering = not self.bool(pre + "multiscattering", False)
            if med.single_scattering and not _is_black(scattering):
                self.diags.add("approximated", f"volume '{name}': LuxCore scatters only once in it "
                               "(multiscattering 0); pbrt and Mitsuba scatter multiply, so they render "
                               "it brighter", self.loc(pre + "type"), "warning", FMT)
        elif vtype == "heterogeneous":
            med = self.heterogeneous_volume(name, pre)
        else:
            med = V.UnknownMedium(name=name, type=vtype, source_format="luxcore",
                                  params={p.name[len(pre):]: p.values for p in self.props.with_prefix(pre)})
            self.diags.add("unknown-type", f"volume type '{vtype}' is kept as unknown", self.loc(pre + "type"),
                           "warning", FMT)
            for p in self.props.with_prefix(pre):
                p.used = True
        emission = self.colour(pre + "emission", 0.0)
        med.emission = emission
        med.emission_scale = 1.0
        self.scene.media[name] = med

    def heterogeneous_volume(self, name: str, pre: str) -> V.Medium:
        """slg/scene/parsevolumes.cpp `heterogeneous`: absorption, scattering
        and asymmetry textures (default 0), ray marched with `steps.size`
        (default 1) and at most `steps.maxcount` (32) steps. The canonical
        grid medium is coefficients times one density grid: a densitygrid
        texture, alone or in a `scale` texture with a constant."""
        what = f"volume '{name}'"
        parts = {}
        for key in ("absorption", "scattering"):
            v = self.value(pre + key, 0.0)
            parts[key] = self._grid_factor(v) if isinstance(v, T.TextureRef) else (None, v)
        g = self.colour(pre + "asymmetry", 0.0)
        if isinstance(g, RGB):
            if not (g.r == g.g == g.b):
                self.approx(pre + "asymmetry", f"{what}: a per-channel asymmetry becomes its mean")
            g = (g.r + g.g + g.b) / 3
        # ray-marching choices: the medium is the same (writers choose their own)
        self.float(pre + "steps.size", 1.0)
        self.int(pre + "steps.maxcount", 32)
        grids = {grid for grid, _ in parts.values() if grid is not None}
        (ga, fa), (gs, fs) = parts["absorption"], parts["scattering"]
        if any(f is None for _, f in parts.values()):  # a texture that is no (scaled) grid
            med = V.UnknownMedium(name=name, type="heterogeneous", source_format="luxcore",
                                  params={p.name[len(pre):]: p.values for p in self.props.with_prefix(pre)})
            self.diags.add("unsupported", f"{what}: only densitygrid textures (alone or scaled by a constant) are "
                           "read as grid media; kept as unknown", self.loc(pre + "type"), "warning", FMT)
            for p in self.props.with_prefix(pre):
                p.used = True  # kept in the unknown medium's params
        elif not grids:
            med = V.HomogeneousMedium(name=name, sigma_a=fa, sigma_s=fs, g=float(g))
        else:
            grid = gs if gs is not None else ga
            if len(grids) > 1:
                self.approx(pre + "absorption", f"{what}: absorption and scattering use different grids; the "
                            f"scattering grid '{gs}' is read for both")
            for key, (gk, fk) in parts.items():
                if gk is None and not _is_black(fk):
                    self.approx(pre + key, f"{what}: the constant {key} is read as scaled by the density grid")
            density, tint, p0, p1, transform = self.densitygrid(grid)
            # the grid's colour (data3) tints the coefficients that use it
            fa, fs = (_mul(f, tint) if gk == grid and tint != 1.0 else f for gk, f in ((ga, fa), (gs, fs)))
            med = V.GridMedium(name=name, sigma_a=fa, sigma_s=fs, g=float(g), density=density,
                               p0=p0, p1=p1, transform=transform)
        if not isinstance(med, V.UnknownMedium):
            med.single_scattering = not self.bool(pre + "multiscattering", False)  # as homogeneous
            if med.single_scattering and not _is_black(fs):
                self.diags.add("approximated", f"{what}: LuxCore scatters only once in it (multiscattering 0); "
                               "pbrt and Mitsuba scatter multiply", self.loc(pre + "type"), "warning", FMT)
        return med

    def _grid_factor(self, ref: T.TextureRef):
        """(densitygrid texture name, constant factor) for a texture that is a
        densitygrid or a `scale` of one and a constant; (None, None) if not."""
        tpre = f"scene.textures.{ref.name}."
        ttype = self.string(tpre + "type", "imagemap")
        if ttype == "densitygrid":
            return ref.name, 1.0
        if ttype == "scale":
            a, b = self.value(tpre + "texture1", 1.0), self.value(tpre + "texture2", 1.0)
            if isinstance(b, T.TextureRef):
                a, b = b, a
            if isinstance(a, T.TextureRef) and not isinstance(b, T.TextureRef) and \
                    self.string(f"scene.textures.{a.name}.type", "imagemap") == "densitygrid":
                self.volume_textures.add(ref.name)
                return a.name, b
        return None, None

    def densitygrid(self, name: str):
        """A densitygrid texture (slg/scene/parsetextures.cpp): nx ny nz and
        `data` (x fastest, then y, then z) or `data3` (RGB per sample);
        `openvdb.file` grids are not read. Returns (density, tint, p0, p1,
        transform): an RGB grid is its channels' mean times the colour `tint`."""
        pre = f"scene.textures.{name}."
        self.volume_textures.add(name)
        nx, ny, nz = (self.int(pre + k, 1) for k in ("nx", "ny", "nz"))
        loc = self.loc(pre + "type")
        if pre + "data" in self.props:
            data, channels = self._grid_values(pre + "data"), 1
        elif pre + "data3" in self.props:
            data, channels = self._grid_values(pre + "data3"), 3
        else:
            self.diags.add("unsupported", f"densitygrid '{name}': OpenVDB grids are not read; the volume's density "
                           "is 1", self.loc(pre + "openvdb.file") or loc, "warning", FMT)
            self.string(pre + "openvdb.file", None)
            self.string(pre + "openvdb.grid", None)
            data, channels, nx, ny, nz = np.ones(1, dtype=np.float32), 1, 1, 1, 1
        if data.size != nx * ny * nz * channels:
            raise SceneError(f"densitygrid '{name}': {data.size} values for {nx}x{ny}x{nz}"
                             f"{'x3' if channels == 3 else ''}", loc)
        grid = data.reshape(nz, ny, nx, channels)
        density = grid.mean(axis=3, dtype=np.float32)
        tint = 1.0
        if channels == 3:
            # an RGB grid of one colour is that colour times a scalar grid
            total = float(density.sum())
            rgb = [float(grid[..., c].sum()) / total if total > 0 else 1.0 for c in range(3)]
            tint = RGB(*rgb)
            if not np.allclose(grid, density[..., None] * np.asarray(rgb, dtype=np.float32), rtol=1e-5, atol=1e-6):
                self.approx(pre + "data3", f"densitygrid '{name}': an RGB grid of varying colour is read as one "
                            f"colour {tuple(round(c, 4) for c in rgb)} times the mean of its channels")
        wrap = self.string(pre + "wrap", "repeat")
        if wrap != "clamp":
            # canonical grids hold no value outside their box (dg.canonical_grid)
            self.diags.add("approximated", f"densitygrid '{name}': wrap '{wrap}' outside the grid's box "
                           "(texture space 0..1) is not kept", self.loc(pre + "wrap") or loc, "note", FMT)
        self.string(pre + "storage", "auto")  # half or float storage: the values are the same
        mtype = self.string(pre + "mapping.type", "uvmapping3d")  # CreateTextureMapping3D's default
        if mtype != "globalmapping3d":
            self.approx(pre + "mapping.type", f"densitygrid '{name}': mapping '{mtype}' is read as globalmapping3d")
        w2t = self.matrix(pre + "mapping.transformation")
        w2t = np.eye(4) if w2t is None else w2t
        if mtype == "uvmapping3d":
            self.int(pre + "mapping.uvindex", 0)
        density, p0, p1 = dg.canonical_grid(density, wrap)
        return density, tint, p0, p1, np.linalg.inv(w2t)

    def _grid_values(self, name: str) -> np.ndarray:
        """A long list of numbers, converted by numpy (a bad one is then
        found and reported with its location by `floats`)."""
        p = self.props.get(name)
        try:
            return np.asarray(p.values, dtype=np.float32)
        except ValueError:
            return np.asarray(self.floats(name), dtype=np.float32)

    # ---------------------------------------------------------------- textures
    def mapping(self, pre: str) -> T.UVMapping:
        mtype = self.string(pre + "mapping.type", "uvmapping2d")
        m = T.UVMapping()
        if mtype == "uvmapping2d":
            su, sv = self.floats(pre + "mapping.uvscale", 2, [1.0, 1.0])
            du, dv = self.floats(pre + "mapping.uvdelta", 2, [0.0, 0.0])
            rot = self.float(pre + "mapping.rotation", 0.0)
            if rot:
                self.approx(pre + "mapping.rotation", "a uv mapping rotation is not kept")
            m.su, m.sv, m.du = su, sv, du
            m.dv = sem.flip_v_offset(sv, dv)
            uvindex = self.int(pre + "mapping.uvindex", 0)
            if uvindex:
                self.approx(pre + "mapping.uvindex", f"uv set {uvindex} becomes the first uv set")
        elif mtype in ("globalmapping3d", "localmapping3d"):
            m.kind = "planar"
            m.transform = self.matrix(pre + "mapping.transformation")
            self.approx(pre + "mapping.type", f"3D mapping '{mtype}' is kept as a planar mapping")
        else:
            self.approx(pre + "mapping.type", f"texture mapping '{mtype}' is kept as uv mapping")
        return m

    def lower_texture(self, name: str) -> None:
        if name in self.volume_textures:
            return  # a density grid (or its scale) read into a grid medium
        pre = f"scene.textures.{name}."
        ttype = self.string(pre + "type", "imagemap")  # parsetextures.cpp: imagemap is the default
        tex: T.Texture
        if ttype == "imagemap":
            fp = self.props.get(pre + "file")
            if fp is None:
                raise SceneError(f"texture '{name}': imagemap without 'file'", self.loc(pre + "type"))
            path = self.asset(fp.values[0], fp.value_loc(), "image file")
            gamma = self.float(pre + "gamma", sem.LUXCORE_IMAGE_GAMMA)
            channel = self.string(pre + "channel", "default")
            wrap = self.string(pre + "wrap", "repeat")
            tex = T.ImageTexture(name=name, filename=path, encoding=sem.encoding_of_gamma(gamma),
                                 mapping=self.mapping(pre), scale=self.float(pre + "gain", 1.0),
                                 wrap={"repeat": "repeat", "black": "black", "white": "black",
                                       "clamp": "clamp"}.get(wrap, "repeat"),
                                 channel=None if channel == "default" else channel)
            if wrap == "white":
                self.approx(pre + "wrap", "wrap 'white' becomes 'black'")
            filt = self.string(pre + "filter", "linear")
            tex.filter = {"nearest": "point", "linear": "bilinear"}.get(filt, "bilinear")
            tex.kind = "float" if channel not in ("default", "rgb") else "spectrum"
            self.string(pre + "storage", "auto")
        elif ttype in ("constfloat1", "constfloat3"):
            tex = T.ConstantTexture(name=name, value=self.colour(pre + "value", 1.0),
                                    kind="float" if ttype == "constfloat1" else "spectrum")
        elif ttype == "scale":
            tex = T.ScaleTexture(name=name, tex=self.value(pre + "texture1", 1.0),
                                 scale=self.value(pre + "texture2", 1.0))
        elif ttype == "mix":
            tex = T.MixTexture(name=name, tex1=self.value(pre + "texture1", 0.0),
                               tex2=self.value(pre + "texture2", 1.0), amount=self.value(pre + "amount", 0.5))
        elif ttype in ("checkerboard2d", "checkerboard3d"):
            tex = T.CheckerboardTexture(name=name, tex1=self.value(pre + "texture1", 1.0),
                                        tex2=self.value(pre + "texture2", 0.0), mapping=self.mapping(pre),
                                        dimension=2 if ttype == "checkerboard2d" else 3)
        elif proc.spec_of("luxcore", ttype) is not None:
            tex = self.procedural_texture(name, ttype, pre)
        else:
            # procedural and fresnel textures are kept by name, in LuxCore's vocabulary
            params = {}
            for p in self.props.with_prefix(pre):
                key = p.name[len(pre):]
                if key == "type":
                    continue
                p.used = True
                params[key] = p.values
            tex = T.ProceduralTexture(name=name, type=ttype, source_format="luxcore", params=params)
            if not ttype.startswith("fresnel"):
                self.diags.add("unknown-type", f"texture '{name}': procedural '{ttype}' is kept by name",
                               self.loc(pre + "type"), "note", FMT)
        self.scene.textures[name] = tex

    def procedural_texture(self, name: str, ttype: str, pre: str) -> T.ProceduralTexture:
        """fbm, marble, dots, ... with parsed values (passes/procedural.py)."""
        spec = proc.spec_of("luxcore", ttype)
        params = {}
        for sp in spec.params:
            key = proc.param_name(sp, "luxcore")
            if sp.kind == "int":
                params[key] = self.int(pre + key, proc.param_default(sp, "luxcore"))
            elif sp.kind == "float":
                params[key] = self.float(pre + key, proc.param_default(sp, "luxcore"))
            else:
                params[key] = self.value(pre + key, proc.param_default(sp, "luxcore"))
        mapping = T.UVMapping()
        if spec.solid:
            # parsetextures.cpp CreateTextureMapping3D: uvmapping3d is the default
            mtype = self.string(pre + "mapping.type", "uvmapping3d")
            w2t = self.matrix(pre + "mapping.transformation")
            mapping = proc.solid_mapping(np.eye(4) if w2t is None else w2t)
            if mtype == "uvmapping3d":
                mapping.kind = "uv3d"  # p_tex = W @ (u, v, 0): no other format has it
                self.int(pre + "mapping.uvindex", 0)
            elif mtype == "localmapping3d":
                mapping.kind = "local3d"  # W @ world-to-object: the writers approximate it
            elif mtype != "globalmapping3d":
                self.approx(pre + "mapping.type", f"texture '{name}': mapping '{mtype}' is read as globalmapping3d")
        elif ttype != "bilerp":  # bilerp.cpp reads uv set 0 directly, without a mapping
            mtype = self.string(pre + "mapping.type", "uvmapping2d")
            if mtype != "uvmapping2d":
                self.approx(pre + "mapping.type", f"texture '{name}': mapping '{mtype}' is read as uvmapping2d")
            mapping = proc.model_uv_mapping(self.floats(pre + "mapping.uvscale", 2, [1.0, 1.0]),
                                            self.floats(pre + "mapping.uvdelta", 2, [0.0, 0.0]))
            if self.float(pre + "mapping.rotation", 0.0):
                self.approx(pre + "mapping.rotation", f"texture '{name}': a uv mapping rotation is not kept")
        # LuxCore textures serve float and colour slots alike: read as colour, as imagemap
        return T.ProceduralTexture(name=name, kind="spectrum", type=ttype, source_format="luxcore", params=params,
                                   mapping=mapping)

    # ---------------------------------------------------------------- materials
    def roughness(self, pre: str, default: float = 0.1) -> M.Roughness:
        u = self.value(pre + "uroughness", default)
        v = self.value(pre + "vroughness", u)
        if isinstance(u, float):
            u = sem.alpha_from_lux_roughness(u)
        if isinstance(v, float):
            v = sem.alpha_from_lux_roughness(v)
        return M.Roughness(u, v, "ggx")

    def ior(self, pre: str, name: str, inside_default: float):
        """interior/exterior IOR (iorinside/ioroutside are the deprecated names);
        a glass without one takes the ior of its interior volume (LuxCore
        glass.cpp: the volume IOR is used when the texture is not given)."""
        inner = self.value(pre + "interiorior", None)
        if inner is None:
            inner = self.value(pre + "iorinside", None)
        if inner is None:
            vol = self.string(pre + "volume.interior", None)
            inner = getattr(self, "volume_ior", {}).get(vol, inside_default)
        outer = self.value(pre + "exteriorior", None)
        if outer is None:
            outer = self.value(pre + "ioroutside", 1.0)
        if isinstance(inner, float) and isinstance(outer, float):
            return inner / outer if outer else inner
        if outer != 1.0:
            self.approx(pre + "exteriorior", f"material '{name}': a textured exterior IOR is dropped")
        return inner

    def lower_material(self, name: str) -> None:
        pre = f"scene.materials.{name}."
        mtype = self.string(pre + "type", "matte")
        mat: M.Material
        for ref in ("material1", "material2", "frontmaterial", "backmaterial", "base"):
            ref_name = self.props.by_name.get(pre + ref)
            if ref_name is not None and ref_name.values[0] not in self.mat_names:
                raise SceneError(f"material '{name}': undefined material '{ref_name.values[0]}'",
                                 ref_name.value_loc())
        if mtype == "matte":
            mat = M.Diffuse(reflectance=self.value(pre + "kd", RGB(0.75, 0.75, 0.75)))
        elif mtype == "roughmatte":
            mat = M.Diffuse(reflectance=self.value(pre + "kd", RGB(0.75, 0.75, 0.75)),
                            sigma=self.value(pre + "sigma", 0.0))
        elif mtype == "mirror":
            mat = M.Conductor(reflectance=self.value(pre + "kr", 1.0))
        elif mtype in ("glass", "archglass", "roughglass"):
            inside = 1.0 if mtype == "archglass" else 1.5  # archglass interiorior default 1 (parsematerials.cpp)
            mat = M.Dielectric(eta=self.ior(pre, name, inside), reflectance=self.value(pre + "kr", 1.0),
                               transmittance=self.value(pre + "kt", 1.0), thin=(mtype == "archglass"))
            if mtype == "roughglass":
                mat.roughness = self.roughness(pre)
            for key in ("cauchyb", "filmthickness", "filmior"):
                if self.props.get(pre + key) is not None:
                    self.approx(pre + key, f"material '{name}': {key} (dispersion / thin film) is not kept")
        elif mtype == "glossy2":
            mat = self.glossy(pre, name)
        elif mtype == "metal2":
            mat = self.metal2(pre, name)
        elif mtype == "mix":
            mat = M.Mix(materials=(self.string(pre + "material1", "mat1"), self.string(pre + "material2", "mat2")),
                        amount=self.value(pre + "amount", 0.5))  # amount weights material2, as canonical
            if any(self.string(f"scene.materials.{m}.type", "") == "null" for m in mat.materials) \
                    and mat.amount not in (0.0, 1.0):
                # LuxCore passes through the null part with its weight, then its
                # light sampling weights the other part again (slg/scene/scene.cpp
                # Intersect, slg/materials/mixmat.cpp Evaluate): measured in
                # tests/test_luxcore_mitsuba.py
                self.diags.add("approximated", f"material '{name}': LuxCore lights this mix with null darker "
                               "than it defines it (the direct light of its other material weighted twice); "
                               "other renderers render it brighter", self.loc(pre + "type"), "note", FMT)
        elif mtype == "null":
            mat = M.Interface()
        elif mtype in ("mattetranslucent", "roughmattetranslucent"):
            kr, kt = self.value(pre + "kr", 0.5), self.value(pre + "kt", 0.5)
            # LuxCore renders t = kt (1 - kr) (semantics.py): the canonical transmittance is that product
            t = sem.energy_conserving_transmittance(sem.constant_of(kr, self.scene.textures),
                                                    sem.constant_of(kt, self.scene.textures))
            if t is None:
                t = kt
                self.approx(pre + "kt", f"material '{name}': a textured translucent keeps kt as its transmittance; "
                                        "LuxCore renders kt (1 - kr)")
            mat = M.DiffuseTransmission(reflectance=kr, transmittance=t)
            if mtype == "roughmattetranslucent" and self.value(pre + "sigma", 0.0) != 0.0:
                self.approx(pre + "sigma", f"material '{name}': Oren-Nayar sigma of a translucent is dropped")
        elif mtype == "twosided":
            mat = M.TwoSided(front=self.string(pre + "frontmaterial", "front"),
                             back=self.string(pre + "backmaterial", "back"))
        elif mtype == "disney":
            mat = M.Principled(base_color=self.value(pre + "basecolor", 0.5),
                               metallic=self.value(pre + "metallic", 0.0),
                               roughness=self.value(pre + "roughness", 0.0),
                               specular=self.value(pre + "specular", 0.0),
                               specular_tint=self.value(pre + "speculartint", 0.0),
                               clearcoat=self.value(pre + "clearcoat", 0.0),
                               clearcoat_gloss=self.value(pre + "clearcoatgloss", 0.0),
                               anisotropic=self.value(pre + "anisotropic", 0.0),
                               sheen=self.value(pre + "sheen", 0.0),
                               sheen_tint=self.value(pre + "sheentint", 0.0))
            if self.value(pre + "subsurface", 0.0) != 0.0:
                self.approx(pre + "subsurface", f"material '{name}': disney subsurface is dropped")
        else:
            # glossytranslucent, glossycoating, carpaint, velvet, cloth, ...: kept in LuxCore's vocabulary
            params = {}
            for p in self.props.with_prefix(pre):
                key = p.name[len(pre):]
                if key == "type" or key.startswith(("emission", "volume.", "bumptex", "normaltex", "id")):
                    continue
                p.used = True
                params[key] = p.values
            mat = M.Unknown(type=mtype, source_format="luxcore", params=params)
            from ...passes.foreign_materials import MATERIALS as APPROXIMATED
            if mtype in APPROXIMATED:  # kept for LuxCore; one place approximates them for the others
                self.diags.add("unknown-type", f"material '{name}': '{mtype}' is kept in LuxCore's vocabulary; "
                               "other targets get an approximation (passes/foreign_materials.py)",
                               self.loc(pre + "type"), "note", FMT)
            else:
                self.diags.add("unknown-type", f"material '{name}': type '{mtype}' is kept in LuxCore's vocabulary",
                               self.loc(pre + "type"), "warning", FMT)
        mat.name = name
        bump = self.value(pre + "bumptex", None)
        if bump is not None:
            mat.bump = bump
        normal = self.props.get(pre + "normaltex")
        if normal is not None:
            tex = self.scene.textures.get(normal.values[0])
            if isinstance(tex, T.ImageTexture):
                mat.normal_map = tex.filename
            else:
                raise SceneError(f"material '{name}': normaltex must name an imagemap texture", normal.value_loc())
            scale = self.float(pre + "normaltex.scale", 1.0)
            if scale != 1.0:
                self.approx(pre + "normaltex.scale", f"material '{name}': the normal map scale is dropped")
        if self.float(pre + "bumpsamplingdistance", 0.001) != 0.001:
            self.approx(pre + "bumpsamplingdistance", f"material '{name}': the bump sampling distance is not kept")
        self.scene.materials[name] = mat
        self.lower_material_extras(pre, name)

    def glossy(self, pre: str, name: str) -> M.CoatedDiffuse:
        kd = self.value(pre + "kd", 0.5)
        ks = self.value(pre + "ks", 0.5)
        index = self.value(pre + "index", 0.0)
        mat = M.CoatedDiffuse(diffuse=kd, roughness=self.roughness(pre), model="ashikhmin-shirley",
                              thickness=0.0)
        if isinstance(index, RGB):
            index = (index.r + index.g + index.b) / 3
        if isinstance(index, float) and index > 0:
            mat.eta, mat.specular = index, 1.0  # glossy2.cpp: index > 0 replaces ks by a Fresnel term
        elif isinstance(ks, (float, RGB)):
            mat.eta, mat.specular = sem.coat_from_ks(ks)
        else:
            mat.eta, mat.specular = 1.5, ks
            self.approx(pre + "ks", f"material '{name}': a textured ks becomes a specular scale over eta 1.5")
        ka = self.value(pre + "ka", 0.0)
        d = self.value(pre + "d", 0.0)
        if d != 0.0 and ka != 0.0:
            mat.albedo, mat.thickness = ka, d
            self.approx(pre + "ka", f"material '{name}': the coat absorption ka/d is kept as a layer albedo")
        if self.bool(pre + "multibounce", False):
            self.approx(pre + "multibounce", f"material '{name}': multibounce is not kept")
        if self.bool(pre + "doublesided", False):
            self.approx(pre + "doublesided", f"material '{name}': doublesided is not kept")
        return mat

    def metal2(self, pre: str, name: str) -> M.Material:
        rough = self.roughness(pre)
        preset = self.string(pre + "preset", None) or self.string(pre + "name", None)
        if preset is not None:
            return self._preset_metal(preset, rough, pre + "preset", name)
        fres = self.props.get(pre + "fresnel")
        if fres is not None:
            tex = self.scene.textures.get(fres.values[0])
            if not isinstance(tex, T.ProceduralTexture) or not tex.type.startswith("fresnel"):
                raise SceneError(f"material '{name}': fresnel must name a fresnel texture", fres.value_loc())
            return self._fresnel_metal(tex, rough, fres, name)
        n = self.value(pre + "n", RGB(0.5, 0.5, 0.5))
        k = self.value(pre + "k", RGB(0.5, 0.5, 0.5))
        k_tex = self.scene.textures.get(k.name) if isinstance(k, T.TextureRef) else None
        if n in (1.0, RGB(1.0, 1.0, 1.0)) and isinstance(k_tex, T.ProceduralTexture) \
                and k_tex.type == "fresnelapproxk":
            # n = 1, k = 2 sqrt(r / (1 - r)): exactly r at normal incidence
            # (slg/textures/fresnel/fresneltexture.cpp ApproxK), a conductor
            # given by its reflectance (as the writers write it)
            r = k_tex.params.get("texture", ["0.5"])
            return M.Conductor(reflectance=self._texture_param(r, RGB(0.5, 0.5, 0.5)), roughness=rough)
        return M.Conductor(eta=n, k=k, roughness=rough)

    def _texture_param(self, v: list, default):
        """A procedural texture's parameter: numbers, or the texture it names."""
        try:
            nums = [float(x) for x in v]
        except ValueError:
            return T.TextureRef(v[0]) if v[0] in self.tex_names else default
        return RGB(*nums) if len(nums) == 3 else nums[0]

    def _preset_metal(self, preset: str, rough, key: str, name: str) -> M.Material:
        spectra = sem.metal_preset_spectra(preset)
        if spectra is None:
            self.diags.add("unknown-type", f"material '{name}': metal preset '{preset}' has no pbrt-v4 "
                           "spectrum; kept as unknown", self.loc(key), "warning", FMT)
            return M.Unknown(type="metal2", source_format="luxcore", params={"preset": [preset]})
        return M.Conductor(eta=spectra[0], k=spectra[1], roughness=rough)

    def _fresnel_metal(self, tex: T.ProceduralTexture, rough, prop: P.Prop, name: str) -> M.Material:
        def col(key, default):
            v = tex.params.get(key)
            return default if v is None else self._texture_param(v, default)
        if tex.type == "fresnelcolor":
            kr = sem.constant_of(col("kr", RGB(0.5, 0.5, 0.5)), self.scene.textures)
            if isinstance(kr, (int, float, RGB)):
                # LuxCore evaluates the conductor of n = ApproxN(kr), k = ApproxK(kr)
                # (slg/textures/fresnel/fresnelcolor.cpp): its normal-incidence
                # reflectance is not kr (0.357 for 0.3), so that is what is kept
                eta, k = sem.fresnelcolor_eta_k(kr)
                return M.Conductor(eta=eta, k=k, roughness=rough)
            self.diags.add("approximated", f"material '{name}': a textured fresnelcolor is read as a conductor "
                           "that reflects kr at normal incidence (LuxCore's own reflects somewhat more)",
                           prop.loc, "note", FMT)
            return M.Conductor(reflectance=kr, roughness=rough)
        if tex.type == "fresnelconst":
            return M.Conductor(eta=col("n", RGB(0.5, 0.5, 0.5)), k=col("k", RGB(0.5, 0.5, 0.5)), roughness=rough)
        if tex.type == "fresnelpreset":
            return self._preset_metal(" ".join(tex.params.get("name", ["aluminium"])), rough, prop.name, name)
        self.diags.add("unknown-type", f"material '{name}': fresnel texture '{tex.type}' is kept as unknown",
                       prop.loc, "warning", FMT)
        return M.Unknown(type="metal2", source_format="luxcore", params={"fresnel": [tex.name]})

    def lower_material_extras(self, pre: str, name: str) -> None:
        """Emission, volumes, transparency: what belongs to the shapes that use the material."""
        self.mat_extras = getattr(self, "mat_extras", {})
        extras = {}
        emission = self.value(pre + "emission", None)
        if isinstance(emission, T.TextureRef):  # Blender exports name a constfloat3 texture here
            const = self._constant_texture(emission.name)
            emission = emission if const is None else const
        if emission is not None:
            gain = self.colour(pre + "emission.gain", 1.0)
            power = self.float(pre + "emission.power", 0.0)
            eff = self.float(pre + "emission.efficiency", self.float(pre + "emission.efficency", 0.0))
            norm = self.bool(pre + "emission.normalizebycolor", True)
            gain_norm = self.bool(pre + "emission.gain.normalizebycolor", False)
            radiance = emission
            if gain != 1.0:
                radiance = _mul(emission, gain)
                if radiance is None:
                    radiance = emission
                    self.approx(pre + "emission.gain", f"material '{name}': the gain of a textured emission is dropped")
            # divided by the colour's luminance: with power (normalizebycolor,
            # the default) or without it (gain.normalizebycolor); semantics.py
            powered = sem.emission_power(power, eff) is not None
            if (norm if powered else gain_norm):
                y = sem.lux_luminance(emission)
                if y:
                    radiance = _mul(radiance, 1.0 / y)
                else:
                    key = "emission.normalizebycolor" if powered else "emission.gain.normalizebycolor"
                    self.approx(pre + key, f"material '{name}': the normalisation by the luminance of a "
                                           "textured emission is not kept")
            theta = self.float(pre + "emission.theta", 90.0)
            if theta < 90.0:
                self.approx(pre + "emission.theta", f"material '{name}': emission spread {theta} deg is not kept")
            self.int(pre + "emission.id", 0)
            # a sampling choice (slg/lights/trianglelight.cpp): noise, not the image's expectation
            self.string(pre + "emission.directlightsampling.type", "AUTO")
            self.float(pre + "emission.importance", 1.0)
            if self.props.get(pre + "emission.mapfile") or self.props.get(pre + "emission.iesfile"):
                self.approx(pre + "emission.mapfile", f"material '{name}': emission maps / IES files are dropped")
            extras["emission"] = L.AreaEmission(radiance=radiance, power=sem.emission_power(power, eff))
        inside = self.string(pre + "volume.interior", None)
        outside = self.string(pre + "volume.exterior", None)
        for vol, key in ((inside, "volume.interior"), (outside, "volume.exterior")):
            if vol is not None and vol not in self.vol_names:
                raise SceneError(f"material '{name}': undefined volume '{vol}'", self.props.by_name[pre + key].value_loc())
        if inside or outside or self.world_volume:
            extras["media"] = S.MediumInterface(inside=inside or self.world_volume,
                                                outside=outside or self.world_volume)
        alpha = self.value(pre + "transparency", None)
        if alpha is not None:
            extras["alpha"] = alpha
        for key in ("transparency.front", "transparency.back", "transparency.shadow"):
            if self.props.get(pre + key) is not None:
                self.approx(pre + key, f"material '{name}': {key} is not kept")
        self.mat_extras[name] = extras

    # ---------------------------------------------------------------- shapes
    def mesh_from_ply(self, prop: P.Prop) -> S.MeshData:
        path = self.resolve(prop.values[0], prop.value_loc(), "mesh file")

        def load():
            info: dict = {}
            arrays = read_ply(path, info)
            if arrays.get("uvs") is not None:
                uv = np.array(arrays["uvs"], dtype=np.float64)
                uv[:, 1] = 1.0 - uv[:, 1]  # LuxCore v = 0 is the top row (semantics.flip_v_offset)
                arrays["uvs"] = uv
            return arrays
        # not "ply": the file's uvs are in LuxCore's v convention, so a writer
        # must not copy the file as it is
        return S.MeshData(loader=load, source_file=path, source_format="luxcore-ply")

    def inline_mesh(self, pre: str, what: str) -> S.MeshData:
        vp = self.props.get(pre + "vertices")
        fp = self.props.get(pre + "faces")
        if vp is None or fp is None:
            where = self.loc(pre + "type") or (vp or fp).loc if (vp or fp) else self.first_loc(pre)
            raise SceneError(f"{what}: a mesh needs 'ply' or 'vertices' and 'faces'", where)
        pos = np.array([self._num(vp, i) for i in range(len(vp.values))])
        if pos.size % 3:
            raise SceneError(f"property '{vp.name}': {pos.size} values is not a multiple of 3", vp.loc)
        idx = np.array([self._num(fp, i) for i in range(len(fp.values))])
        if idx.size % 3:
            raise SceneError(f"property '{fp.name}': {idx.size} values is not a multiple of 3", fp.loc)
        idx = idx.astype(np.int64)
        n = pos.size // 3
        if idx.size and (idx.min() < 0 or idx.max() >= n):
            raise SceneError(f"{what}: index {int(idx.max() if idx.max() >= n else idx.min())} out of range for "
                             f"{n} vertices", fp.loc)
        uvs = self.floats(pre + "uvs")
        normals = self.floats(pre + "normals")
        uv = None
        if uvs is not None:
            uv = np.array(uvs, dtype=np.float64).reshape(-1, 2)
            uv[:, 1] = 1.0 - uv[:, 1]
        return S.MeshData(pos.reshape(-1, 3), idx.reshape(-1, 3),
                          None if normals is None else np.array(normals).reshape(-1, 3), uv)

    def lower_shape_def(self, name: str) -> "_ShapeDef":
        """One scene.shapes entry (slg/scene/parseshapes.cpp CreateShape).
        A modifier shape names an earlier shape as its `source` and LuxCore
        builds a new mesh from it (src/slg/shapes/*.cpp); the source's own
        `transformation` is already applied to that mesh, so a modifier keeps
        its source's matrix."""
        pre = f"scene.shapes.{name}."
        stype = self.string(pre + "type", "mesh")
        ply = self.props.get(pre + "ply")
        if stype in ("mesh", "inlinedmesh"):
            mesh = self.mesh_from_ply(ply) if ply is not None else self.inline_mesh(pre, f"shape '{name}'")
            return _ShapeDef(mesh, self.matrix(pre + "transformation"))
        if stype == "strands":
            return _ShapeDef(self.strands(pre, name))
        if stype == "group":
            return self.group_shape(pre, name)
        if stype not in _MODIFIERS:
            raise SceneError(f"shape '{name}': unknown shape type '{stype}'", self.loc(pre + "type"))
        src_p = self.props.get(pre + "source")
        if src_p is None:
            raise SceneError(f"shape '{name}': a '{stype}' shape needs a 'source' shape", self.loc(pre + "type"))
        src = self.shape_defs.get(src_p.values[0])
        if src is None:  # parseshapes.cpp: "Unknown shape name in a ... shape"
            raise SceneError(f"shape '{name}': undefined source shape '{src_p.values[0]}' (a source must be "
                             "defined before the shapes that use it)", src_p.value_loc())
        if src.parts is not None or isinstance(src.geometry, S.Curves):
            raise SceneError(f"shape '{name}': a '{stype}' shape needs a mesh as its source", src_p.value_loc())
        kind, keys = _MODIFIERS[stype]
        for key in keys:
            self.props.get(pre + key)
        what = f"shape '{name}'"
        if stype == "subdiv":
            levels = self.int(pre + "maxlevel", 2)
            if self.float(pre + "maxedgescreensize", 0.0) > 0:
                # subdiv.cpp stops early once the longest edge is this small on the film
                self.approx(pre + "maxedgescreensize", f"{what}: subdivided to maxlevel {levels}; the camera-based "
                            "early stop (maxedgescreensize) is not kept")
            return dataclasses.replace(src, subdiv_levels=src.subdiv_levels + max(levels, 0))
        if stype == "displacement" and (self.string(pre + "map.type", "height") == "height"):
            done = self.height_displacement(pre, name, src)
            if done is not None:
                return done
        if kind == "attribute":
            self.diags.add("dropped", f"{what}: '{stype}' only computes per-vertex data for AOVs and hit-point "
                           f"textures; the surface is its source mesh, the data are not kept",
                           self.loc(pre + "type"), "note", FMT)
        else:
            lost = {"displacement": f"the displacement by texture '{self.string(pre + 'map', '0')}' (scale "
                                    f"{self.float(pre + 'scale', 1.0):g}, offset {self.float(pre + 'offset', 0.0):g})",
                    "simplify": f"the simplification to {self.float(pre + 'target', 0.25):g} of the triangles",
                    "bevel": f"the bevel of radius {self.float(pre + 'bevel.radius', 0.0):g}",
                    "cameraprojuv": "the uvs projected from the camera"}[stype]
            self.approx(pre + "type", f"{what}: '{stype}' is read as its source mesh; {lost} is not applied")
        return src

    def height_displacement(self, pre: str, name: str, src: "_ShapeDef") -> "_ShapeDef | None":
        """slg/shapes/displacement.cpp, height maps: each vertex moves along
        its shading normal (luxrays ComputeNormals when the mesh has none) by
        ``map(uv) * scale + offset``, in the space of the source mesh after
        its own transformation; with `normalsmooth` (default) the normals are
        then recomputed. Done here for a constant map or an imagemap with a
        uv mapping (imagemaptex.cpp GetFloatValue: the luminance Y of the
        decoded texel, bilinear about texel centres, times its gain); None
        for other maps (the caller reports the approximation)."""
        value = self.value(pre + "map", 0.0)
        tex = None
        while isinstance(value, T.TextureRef):
            tex = self.scene.textures.get(value.name)
            if isinstance(tex, T.ConstantTexture):
                value, tex = tex.value, None
            else:
                break
        if tex is not None and not (isinstance(tex, T.ImageTexture) and tex.mapping.kind == "uv"
                                    and tex.channel is None and tex.wrap in ("repeat", "clamp", "black")):
            return None
        constant = None if tex is not None else _luminance(value)
        scale, offset = self.float(pre + "scale", 1.0), self.float(pre + "offset", 0.0)
        smooth = self.bool(pre + "normalsmooth", True)
        if self.int(pre + "uvindex", 0) != 0:
            self.approx(pre + "uvindex", f"shape '{name}': uv set {self.int(pre + 'uvindex', 0)} becomes the first")
        source_mesh, matrix, levels = src.geometry, src.matrix, src.subdiv_levels
        image_path = None if tex is None else (tex.filename if os.path.isabs(tex.filename)
                                               else os.path.join(self.scene.base_dir, tex.filename))

        def load() -> dict:
            from ...passes.luxcore_subdiv import opensubdiv_loop
            mesh = opensubdiv_loop(source_mesh, levels) if levels else source_mesh
            p = np.asarray(mesh.positions, np.float64)
            normals = None if mesh.normals is None else np.asarray(mesh.normals, np.float64)
            if matrix is not None:  # LuxCore displaces the transformed mesh
                p = p @ matrix[:3, :3].T + matrix[:3, 3]
                if normals is not None:
                    normals = normals @ np.linalg.inv(matrix[:3, :3])
            faces = np.asarray(mesh.indices).reshape(-1, 3)
            n = _unit_rows(normals) if normals is not None else _luxcore_vertex_normals(p, faces)
            if constant is not None:
                height = np.full(len(p), constant)
            else:
                uv = np.zeros((len(p), 2)) if mesh.uvs is None else np.asarray(mesh.uvs, np.float64)
                height = _image_luminance_at(image_path, tex, uv)
            p = p + (height * scale + offset)[:, None] * n
            return {"positions": p, "indices": faces, "uvs": mesh.uvs,
                    "normals": _luxcore_vertex_normals(p, faces) if smooth else None}

        self.diags.add("asset", f"shape '{name}': displaced along its normals as LuxCore does", self.loc(pre + "type"),
                       "note", FMT)
        return _ShapeDef(S.MeshData(loader=load))

    def group_shape(self, pre: str, name: str) -> "_ShapeDef":
        """parseshapes.cpp "group": scene.shapes.NAME.<i>.shape with an
        optional .transformation each, merged into one mesh (groupshape.cpp)."""
        keys = sorted({p.name[len(pre):].split(".")[0] for p in self.props.with_prefix(pre)} - {"type"},
                      key=lambda k: (not k.isdigit(), int(k) if k.isdigit() else 0, k))
        parts = []
        for k in keys:
            sp = self.props.get(f"{pre}{k}.shape")
            if sp is None:
                raise SceneError(f"shape '{name}': group entry '{k}' has no 'shape'", self.first_loc(f"{pre}{k}."))
            part = self.shape_defs.get(sp.values[0])
            if part is None:
                raise SceneError(f"shape '{name}': undefined shape '{sp.values[0]}' in the group", sp.value_loc())
            parts.append((part, self.matrix(f"{pre}{k}.transformation")))
        if not parts:
            raise SceneError(f"shape '{name}': a group shape can not be empty", self.loc(pre + "type"))
        return _ShapeDef(None, parts=parts)

    def strands(self, pre: str, name: str) -> S.Curves:
        """slg/scene/parseshapes.cpp "strands" and slg/shapes/strands.cpp: a
        Cem Yuksel .hair file; each strand a tube (solid) or a strip (ribbon)
        of radius thickness / 2, through its points joined straight, or along
        a Catmull-Rom spline through them (the adaptive tessellations)."""
        from ...assets import curves as curves_io
        fp = self.props.get(pre + "file")
        if fp is None:
            raise SceneError(f"shape '{name}': strands need a .file", self.loc(pre + "type"))
        path = self.resolve(fp.values[0], fp.value_loc(), "strands file")
        try:
            data = curves_io.read_cyhair(path, f"strands file '{fp.values[0]}'")
        except SceneError as e:
            raise SceneError(e.message, e.loc if e.loc and e.loc.line else fp.value_loc()) from None
        tess = self.string(pre + "tessellation.type", "ribbon")
        if tess not in ("ribbon", "ribbonadaptive", "solid", "solidadaptive"):
            raise SceneError(f"shape '{name}': unknown strands tessellation '{tess}'",
                             self.loc(pre + "tessellation.type"))
        for key in ("tessellation.adaptive.maxdepth", "tessellation.adaptive.error", "tessellation.solid.sidecount",
                    "tessellation.solid.capbottom", "tessellation.solid.captop", "tessellation.usecameraposition"):
            for p in self.props.with_prefix(pre + key):
                p.used = True  # how finely the renderer meshes the same curves
        pts, offsets = data["points"], data["offsets"]
        keep = np.diff(offsets) >= 2  # strands.cpp skips strands of 0 segments
        if not keep.all():
            idx = np.repeat(keep, np.diff(offsets))
            pts, offsets = pts[idx], np.concatenate([[0], np.cumsum(np.diff(offsets)[keep])])
        widths = np.broadcast_to(np.asarray(data["thickness"], np.float64), (len(data["points"]),))
        widths = np.asarray(widths)[np.repeat(keep, np.diff(data["offsets"]))]
        if data["colors"] is not None or data["transparency"]:
            self.diags.add("dropped", f"shape '{name}': per-point colours and transparency of the strands are not "
                           "kept", fp.value_loc(), "warning", FMT)
        convert = curves_io.catmull_rom_to_bezier if tess.endswith("adaptive") else curves_io.polyline_to_bezier
        bp, bw, boff = convert(pts, widths, offsets)
        ctype = "cylinder" if tess.startswith("solid") else "flat"
        if ctype == "flat":
            self.approx(pre + "tessellation.type", f"shape '{name}': ribbon strands (flat strips) read as ray-facing "
                        "flat curves")
        return S.Curves(points=bp, basis="bezier", degree=3, curve_type=ctype, curve_offsets=boff, widths=bw,
                        width0=float(bw[0]), width1=float(bw[0]))

    def lower_object(self, name: str) -> None:
        pre = f"scene.objects.{name}."
        shape_p = self.props.get(pre + "shape")
        ply = self.props.get(pre + "ply")
        if shape_p is not None:
            ref = shape_p.values[0]
            if ref not in self.shape_defs:
                raise SceneError(f"object '{name}': undefined shape '{ref}'", shape_p.value_loc())
            d = self.shape_defs[ref]
        elif ply is not None and " ".join(ply.values) in self.shape_defs:
            # slg/scene/parseobjects.cpp: ".ply" names an already defined mesh
            # (a scene.shapes entry) before it names a file
            d = self.shape_defs[" ".join(ply.values)]
        elif ply is not None:
            d = _ShapeDef(self.mesh_from_ply(ply))
        else:
            d = _ShapeDef(self.inline_mesh(pre, f"object '{name}'"))
        mat_p = self.props.get(pre + "material")
        if mat_p is None:
            raise SceneError(f"object '{name}' has no material", self.loc(pre + "ply") or self.loc(pre + "shape"))
        mat = mat_p.values[0]
        if mat not in self.scene.materials:
            raise SceneError(f"object '{name}': undefined material '{mat}'", mat_p.value_loc())
        m = self.matrix(pre + "transformation")
        m_end = self.motion(pre, name)
        if m_end is not None:
            m, m_end = m_end
        parts = _flatten(d, np.eye(4))
        extras = self.mat_extras.get(mat, {})
        for k, (geometry, local, levels) in enumerate(parts):
            xf = local if m is None else m @ local
            # a group becomes one shape per member, named after the object
            shape_name = name if len(parts) == 1 else f"{name}.{k}"
            if isinstance(geometry, S.Curves):
                shape = dataclasses.replace(geometry, transform=xf, material=mat, name=shape_name)
            elif levels:
                shape = S.SubdivisionSurface(transform=xf, material=mat, name=shape_name, mesh=geometry,
                                             levels=levels, rule="luxcore")
            else:
                shape = S.TriangleMesh(transform=xf, material=mat, name=shape_name, mesh=geometry)
            shape.emission = extras.get("emission")
            shape.media = extras.get("media")
            shape.alpha = extras.get("alpha")
            if m_end is not None:
                shape.transform_end = m_end @ local
            self.scene.shapes.append(shape)
        if self.bool(pre + "camerainvisible", False):
            self.approx(pre + "camerainvisible", f"object '{name}': camera invisibility is not kept")
        self.int(pre + "id", 0)

    def resolve_autofocus(self) -> None:
        """slg/cameras/projective.cpp UpdateAuto: with autofocus the focal
        distance becomes the distance to the first surface the ray through
        the film centre hits (unchanged when it hits nothing). Computed here
        against the scene's triangles (subdiv shapes by their control mesh,
        curves not at all)."""
        cam = self.scene.options.camera
        key = "scene.camera.autofocus.enable"
        origin, direction = cam.transform[:3, 3], cam.transform[:3, 2]
        if cam.screen_window is not None:
            self.approx(key, "autofocus with a screen window: the focus is found along the view direction")
        t = _first_hit(origin, direction, self.scene.shapes)
        if t is None:
            self.diags.add("approximated", f"autofocus: the centre ray hits nothing; the focal distance stays "
                           f"{cam.focus_distance:g}", self.loc(key), "note", FMT)
            return
        cam.focus_distance = t
        self.diags.add("approximated", f"autofocus resolved: the centre ray hits a surface at {t:.6g}, now the "
                       "focal distance", self.loc(key), "note", FMT)

    # ---------------------------------------------------------------- lights
    def light_common(self, pre: str, light: L.Light) -> None:
        m = self.matrix(pre + "transformation")
        if m is not None:
            light.transform = m @ light.transform
        self.int(pre + "id", 0)
        self.float(pre + "importance", 1.0)
        self.int(pre + "samples", -1)
        for key in ("visibility.indirect.diffuse.enable", "visibility.indirect.glossy.enable",
                    "visibility.indirect.specular.enable"):
            if not self.bool(pre + key, True):
                self.approx(pre + key, f"light '{light.name}': {key} = false is not kept")
        for key in ("visibilitymap.enable", "visibilitymapcache.enable"):
            self.bool(pre + key, False)  # a sampling aid: no effect on the image's expectation

    def emitted(self, pre: str):
        """(colour, power) of a point/spot/distant light: with power, the
        colour divided by its luminance unless `normalizebycolor` is false
        (semantics.py; slg/lights/pointlight.cpp Preprocess)."""
        colour = self.colour(pre + "color", 1.0)
        gain = self.colour(pre + "gain", 1.0)
        value = _mul(colour, gain)
        power = sem.emission_power(self.float(pre + "power", 0.0),
                                   self.float(pre + "efficiency", self.float(pre + "efficency", 0.0)))
        if self.bool(pre + "normalizebycolor", True) and power is not None and sem.lux_luminance(colour):
            value = _mul(value, 1.0 / sem.lux_luminance(colour))
        return value, power

    def lower_light(self, name: str) -> None:
        pre = f"scene.lights.{name}."
        ltype = self.string(pre + "type", "sky2")  # parselights.cpp default
        light: L.Light
        if ltype in ("sky2", "sky"):
            light = L.SkyLight(direction=self.vec3(pre + "dir", (0.0, 0.0, 1.0)),
                               turbidity=self.float(pre + "turbidity", 2.2),
                               albedo=self.colour(pre + "groundalbedo", 0.0),
                               model="hosek-wilkie" if ltype == "sky2" else "preetham")
            light.params = {}
            # canonical sky units are Mitsuba 3's sunsky: sky2 radiance is that
            # times LUXCORE_SKY2_SCALE (measured, assets/sky.py); a grey gain
            # folds into the scale, a coloured one is kept for LuxCore only
            from ...assets.sky import LUXCORE_SKY2_SCALE
            grey, tint = _grey_and_tint(self.colour(pre + "gain", 1.0))
            light.scale = grey * (LUXCORE_SKY2_SCALE if ltype == "sky2" else 1.0)
            if tint is not None:
                light.params["luxcore:gain"] = tint
                self.approx(pre + "gain", f"light '{name}': a coloured gain is kept for LuxCore only")
            if self.bool(pre + "ground.enable", False):
                light.params["luxcore:ground.color"] = self.colour(pre + "ground.color", RGB(0.75, 0.75, 0.75))
                light.params["luxcore:ground.autoscale"] = self.bool(pre + "ground.autoscale", True)
            else:
                # without its ground, sky2 below the horizon is the model at the
                # horizon, not black (measured with pyluxcore 2.11, assets/sky.py)
                light.below_horizon = "horizon"
            for key in ("distribution.width", "distribution.height"):
                self.int(pre + key, 0)
        elif ltype == "sun":
            light = L.SunLight(direction=self.vec3(pre + "dir", (0.0, 0.0, 1.0)),
                               turbidity=self.float(pre + "turbidity", 2.2),
                               size=max(1.0, self.float(pre + "relsize", 1.0)),
                               # slg/lights/sunlight.cpp: LuxRender v1's Preetham sun
                               # (the same spectrum, its colour the spectrum's XYZ x 683)
                               model="preetham")
            # rendered with pyluxcore 2.11: preetham_sun_irradiance x PREETHAM_NITS_PER_UNIT x gain
            # (assets/sky.py, tests/test_sky.py)
            from ...assets.sky import PREETHAM_NITS_PER_UNIT
            grey, tint = _grey_and_tint(self.colour(pre + "gain", 1.0))
            light.scale, light.params = grey * PREETHAM_NITS_PER_UNIT, {}
            if tint is not None:
                light.params["luxcore:gain"] = tint
                self.approx(pre + "gain", f"light '{name}': a coloured gain is kept for LuxCore only")
        elif ltype == "infinite":
            fp = self.props.get(pre + "file")
            if fp is None:
                raise SceneError(f"light '{name}': infinite light without 'file'", self.loc(pre + "type"))
            path = self.asset(fp.values[0], fp.value_loc(), "image file")
            gamma = self.float(pre + "gamma", sem.LUXCORE_IMAGE_GAMMA)
            # LuxCore's equirect orientation is pbrt-v3's: u = atan2(y, x)/2pi,
            # v = acos(z)/pi (FORMAT-FACTS), the canonical one.
            light = L.EnvironmentLight(filename=path, mapping="equirect", encoding=sem.encoding_of_gamma(gamma),
                                       radiance=self.colour(pre + "gain", 1.0))
            # a sampling aid: infinitelight.cpp zeroes the rows below the horizon
            # in the sampling distribution only; GetRadiance still returns them
            # (found by BSDF sampling), so the image's expectation is the same
            self.bool(pre + "sampleupperhemisphereonly", False)
            self.string(pre + "storage", "auto")
        elif ltype == "constantinfinite":
            light = L.EnvironmentLight(radiance=_mul(self.colour(pre + "color", 1.0), self.colour(pre + "gain", 1.0)))
        elif ltype in ("point", "sphere", "spot", "distant", "sharpdistant"):
            value, power = self.emitted(pre)
            if ltype in ("point", "sphere"):
                # slg/lights/spherelight.cpp: a point light with a radius; its
                # emittedFactor is the point light's, spread over the sphere
                pos = self.vec3(pre + "position", (0.0, 0.0, 0.0))
                # slg/lights/pointlight.cpp: Illuminate returns gain*color/(4 pi)
                # per steradian (measured too: tests/test_luxcore_render.py)
                # given by power: the canonical intensity is colour*P/(4 pi) already
                light = L.PointLight(intensity=value if power else _mul(value, 1.0 / (4.0 * math.pi)),
                                     transform=_translate(pos))
                if ltype == "sphere":
                    light.radius = self.float(pre + "radius", 1.0)
            elif ltype == "spot":
                pos = self.vec3(pre + "position", (0.0, 0.0, 0.0))
                target = self.vec3(pre + "target", (0.0, 0.0, 1.0))
                # slg/lights/spotlight.cpp uses pbrt-v3's spot falloff (not verified by rendering)
                light = L.SpotLight(intensity=value, transform=_look_along(pos, target),
                                    cone_angle=self.float(pre + "coneangle", 30.0),
                                    cone_delta=self.float(pre + "conedeltaangle", 5.0), falloff="quartic")
                # measured (tests/test_spotfog.py): LuxCore's spot emits I falloff / cos(theta)
                # (slg/lights/spotlight.cpp), the canonical one pbrt's I falloff
                cone = math.radians(light.cone_angle)
                self.diags.add("approximated", f"light '{name}': LuxCore's spot emits intensity x falloff / "
                               "cos(angle); it is kept as pbrt's spot, so other renderers show its cone up to "
                               f"{100 * (1 - math.cos(cone)):.0f}% darker toward the edge", self.loc(pre + "type"),
                               "note", FMT)
            else:
                # `direction` is where the light travels (slg/lights/distantlight.cpp)
                d = self.vec3(pre + "direction", (0.0, 0.0, 1.0))
                light = L.DistantLight(irradiance=value, transform=_look_along((0, 0, 0), d))
                if ltype == "distant":
                    theta = self.float(pre + "theta", 10.0)
                    self.approx(pre + "type", f"light '{name}': a distant light of spread {theta} deg becomes "
                                "a sharp (delta) distant light")
            light.power = power
        elif ltype == "mappoint":
            light = self.mappoint(pre, name)
        elif ltype == "projection":
            light = self.projection(pre, name)
        else:
            params = {}
            for p in self.props.with_prefix(pre):
                if p.name != pre + "type":
                    p.used = True
                    params[p.name[len(pre):]] = p.values
            for key in ("file", "mapfile", "iesfile"):  # found like every other file, so writers can copy them
                if key in params:
                    params[key] = [self.asset(" ".join(params[key]), self.props.get(pre + key).value_loc(), "file")]
            light = L.UnknownLight(type=ltype, source_format="luxcore", params=params)
            if ltype == "laser":
                self.diags.add("unknown-type", f"light '{name}': laser is kept in LuxCore's vocabulary; other targets "
                               "get a narrow spot light (passes/foreign_materials.py)", self.loc(pre + "type"),
                               "note", FMT)
            else:
                self.diags.add("unknown-type", f"light '{name}': type '{ltype}' is kept as unknown",
                               self.loc(pre + "type"), "warning", FMT)
        light.name = name
        if not isinstance(light, L.UnknownLight):
            self.light_common(pre, light)
            # parselights.cpp `volume`: where its light paths start
            light.medium = self.string(pre + "volume", None)
        self.scene.lights.append(light)

    def emission_map(self, pre: str, name: str, what: str) -> tuple[str, float]:
        """The image of a mappoint/projection light and its gamma
        (parselights.cpp CreateEmissionMap / ImageMapConfig: 2.2 unless given)."""
        fp = self.props.get(pre + "mapfile")
        if fp is None:
            raise SceneError(f"light '{name}': a {what} light needs a 'mapfile'", self.loc(pre + "type"))
        for key in ("iesfile", "iesblob", "flipz", "map.width", "map.height"):
            if self.props.get(pre + key) is not None:
                self.approx(pre + key, f"light '{name}': {key} is not kept (IES data and map resampling)")
        gamma = self.float(pre + "gamma", sem.LUXCORE_IMAGE_GAMMA)
        if gamma != sem.LUXCORE_IMAGE_GAMMA and gamma != 1.0:
            self.approx(pre + "gamma", f"light '{name}': image gamma {gamma:g} is not kept")
        self.string(pre + "storage", "auto")
        return self.asset(fp.values[0], fp.value_loc(), "image file"), gamma

    def mappoint(self, pre: str, name: str) -> L.GoniometricLight:
        """slg/lights/mappointlight.cpp: a point light whose intensity over
        light-space directions w is ``emitted * f(w) / (4 pi * A)``, f the
        image at (u, v) = (phi/2pi, theta/pi) about light-space +z (LuxCore's
        equirect frame, sphericalfunction.cpp) and A = 4 pi times f's
        sin-weighted mean of (r + g + b)/3 (SampleableSphericalFunction::
        Average); `emitted` is the point light's gain * color (power:
        pointlight.cpp). pbrt's goniometric light (pbrt-v3 lights/
        goniometric.cpp, the canonical one) looks the image up about +y with
        phi from +x toward +z: the light-space swap of y and z maps one onto
        the other."""
        if self.props.get(pre + "mapfile") is None and (self.props.get(pre + "iesfile") or self.props.get(pre + "iesblob")):
            # an IES profile only: mappointlight.cpp divides the profile by its
            # sphere average, so a uniform point light keeps its power
            value, power = self.emitted(pre)
            pos = self.vec3(pre + "position", (0.0, 0.0, 0.0))
            light = L.PointLight(intensity=value if power else _mul(value, 1.0 / (4.0 * math.pi)),
                                 transform=_translate(pos))
            light.power = power
            for key in ("iesfile", "iesblob", "flipz", "map.width", "map.height"):
                if self.props.get(pre + key) is not None:
                    self.approx(pre + key, f"light '{name}': the IES profile is not kept ({key}); a uniform point "
                                "light of the same power stands in")
            return light
        path, gamma = self.emission_map(pre, name, "mappoint")
        value, power = self.emitted(pre)
        full = path if os.path.isabs(path) else os.path.join(self.scene.base_dir, path)
        mean = _sphere_mean(full, gamma)
        if mean <= 0:
            raise SceneError(f"light '{name}': the mapfile is black", self.loc(pre + "mapfile"))
        pos = self.vec3(pre + "position", (0.0, 0.0, 0.0))
        swap_yz = np.array([[1.0, 0, 0, 0], [0, 0, 1, 0], [0, 1, 0, 0], [0, 0, 0, 1]])
        light = L.GoniometricLight(intensity=_mul(value, 1.0 / (4.0 * math.pi * 4.0 * math.pi * mean)),
                                   filename=path, transform=_translate(pos) @ swap_yz)
        light.power = power
        if gamma != 1.0:
            self.approx(pre + "mapfile", f"light '{name}': the map is decoded with gamma {gamma:g} by LuxCore; "
                        "other renderers decode it their own way (sRGB for 8-bit files in pbrt)")
        return light

    def projection(self, pre: str, name: str) -> L.ProjectionLight:
        """slg/lights/projectionlight.cpp (a port of pbrt-v3's projection
        light): light-space +z from `position` toward `target`, its x and y
        luxrays CoordinateSystem(dir) (du = dir x dv, dv = (-dir.y, dir.x,
        0)/|.|, or (1, 0, 0) along z), the image over the screen window
        (+-aspect by +-1, fov on the shorter axis), intensity gain (x the
        power normalisation). LuxCore has no `color` here."""
        path, gamma = self.emission_map(pre, name, "projection")
        gain = self.colour(pre + "gain", 1.0)
        power = sem.emission_power(self.float(pre + "power", 0.0),
                                   self.float(pre + "efficiency", self.float(pre + "efficency", 0.0)))
        self.bool(pre + "normalizebycolor", True)
        pos = np.array(self.vec3(pre + "position", (0.0, 0.0, 0.0)))
        target = np.array(self.vec3(pre + "target", (0.0, 0.0, 1.0)))
        d = target - pos
        if np.linalg.norm(d) == 0:
            raise SceneError(f"light '{name}': position and target are the same point", self.loc(pre + "target"))
        d = d / np.linalg.norm(d)
        xy = math.hypot(d[0], d[1])
        dv = np.array([1.0, 0.0, 0.0]) if xy < 1e-5 else np.array([-d[1] / xy, d[0] / xy, 0.0])
        du = np.cross(d, dv)
        m = np.eye(4)
        m[:3, 0], m[:3, 1], m[:3, 2], m[:3, 3] = du, dv, d, pos
        light = L.ProjectionLight(intensity=gain, filename=path, fov=self.float(pre + "fov", 45.0), transform=m)
        light.power = power
        if gamma != 1.0:
            self.approx(pre + "mapfile", f"light '{name}': the map is decoded with gamma {gamma:g} by LuxCore; "
                        "other renderers decode it their own way")
        return light

    def lower_legacy_lights(self) -> None:
        """The LuxCore 1.x names scene.infinitelight.* / scene.skylight.* / scene.sunlight.*."""
        for legacy in ("infinitelight", "skylight", "sunlight"):
            if self.props.with_prefix(f"scene.{legacy}."):
                self.diags.add("unsupported", f"the legacy 'scene.{legacy}' syntax is not supported",
                               self.props.with_prefix(f"scene.{legacy}.")[0].loc, "warning", FMT)


@dataclasses.dataclass
class _ShapeDef:
    """A scene.shapes entry as read: `geometry` (MeshData or Curves) with
    the shape's own `matrix` (None: identity), `subdiv_levels` of LuxCore's
    subdiv stacked on it, or, for a group, `parts` of (definition, matrix)."""

    geometry: object
    matrix: np.ndarray | None = None
    subdiv_levels: int = 0
    parts: list | None = None


def _flatten(d: _ShapeDef, xf: np.ndarray) -> list[tuple]:
    """(geometry, object-space matrix, subdiv levels) of each mesh in `d`."""
    if d.parts is None:
        return [(d.geometry, xf if d.matrix is None else xf @ d.matrix, d.subdiv_levels)]
    out = []
    for part, m in d.parts:
        out += _flatten(part, xf if m is None else xf @ m)
    return out


# Modifier shapes (parseshapes.cpp) that take a `source` mesh: whether they
# change the surface ("surface") or only compute per-vertex data for AOVs and
# hit-point textures ("attribute"), and the properties each reads.
_MODIFIERS = {
    "subdiv": ("surface", ("maxlevel", "maxedgescreensize")),
    "displacement": ("surface", ("map", "map.type", "map.channels", "scale", "offset", "uvindex", "normalsmooth")),
    "simplify": ("surface", ("target", "edgescreensize", "preserveborder")),
    "bevel": ("surface", ("bevel.radius",)),
    "cameraprojuv": ("surface", ("uvindex",)),
    "pointiness": ("attribute", ("aovindex",)),
    "harlequin": ("attribute", ()),
    "islandaov": ("attribute", ("dataindex",)),
    "randomtriangleaov": ("attribute", ("srcdataindex", "dstdataindex")),
    "edgedetectoraov": ("attribute", ("aovindex0", "aovindex1", "aovindex2")),
}


def _first_hit(origin, direction, shapes) -> float | None:
    """The nearest ray parameter t > 0 at which origin + t*direction (unit)
    hits a triangle of the mesh shapes (Moller-Trumbore, vectorised per mesh)."""
    o, d = np.asarray(origin, np.float64), np.asarray(direction, np.float64)
    best = None
    for shape in shapes:
        if not isinstance(shape, (S.TriangleMesh, S.SubdivisionSurface)):
            continue
        m = np.asarray(shape.transform, np.float64)
        p = np.asarray(shape.mesh.positions, np.float64) @ m[:3, :3].T + m[:3, 3]
        tri = p[np.asarray(shape.mesh.indices).reshape(-1, 3)]
        e1, e2 = tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
        pv = np.cross(d, e2)
        det = np.einsum("ij,ij->i", e1, pv)
        ok = np.abs(det) > 1e-12
        inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
        tv = o - tri[:, 0]
        u = np.einsum("ij,ij->i", tv, pv) * inv
        qv = np.cross(tv, e1)
        v = (qv @ d) * inv
        t = np.einsum("ij,ij->i", e2, qv) * inv
        hit = ok & (u >= 0) & (v >= 0) & (u + v <= 1) & (t > 1e-6)
        if hit.any():
            nearest = float(t[hit].min())
            best = nearest if best is None else min(best, nearest)
    return best


def _luminance(value) -> float:
    """luxrays Spectrum::Y() of a colour, or the float itself."""
    if isinstance(value, RGB):
        return 0.212671 * value.r + 0.715160 * value.g + 0.072169 * value.b
    return float(value)


def _unit_rows(v: np.ndarray) -> np.ndarray:
    length = np.linalg.norm(v, axis=1, keepdims=True)
    return v / np.where(length > 0, length, 1.0)


def _luxcore_vertex_normals(p: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """luxrays ExtTriangleMesh::ComputeNormals: the sum of the unit face
    normals at each vertex, normalised; (0, 0, 1) where that is undefined."""
    face_n = _unit_rows(np.cross(p[faces[:, 1]] - p[faces[:, 0]], p[faces[:, 2]] - p[faces[:, 0]]))
    acc = np.zeros_like(p)
    for k in range(3):
        np.add.at(acc, faces[:, k], face_n)
    length = np.linalg.norm(acc, axis=1)
    out = acc / np.where(length > 0, length, 1.0)[:, None]
    out[length == 0] = (0.0, 0.0, 1.0)
    return out


def _image_luminance_at(path: str, tex: T.ImageTexture, uv: np.ndarray) -> np.ndarray:
    """LuxCore's float value of an imagemap at canonical mesh uvs: mapped
    with the texture's uv mapping, looked up with LuxCore's v = 0 at the top
    row (semantics.flip_v_offset), bilinear about texel centres
    (slg/imagemap/imagemap.cpp), decoded, as luminance Y, times the gain."""
    from ...assets.images import read_image
    from ...passes.textures import decode
    img = decode(read_image(path), tex.encoding)
    y = img @ np.array([0.212671, 0.715160, 0.072169])
    h, w = y.shape
    m = tex.mapping
    s = (m.su * uv[:, 0] + m.du) * w - 0.5
    t = (1.0 - (m.sv * uv[:, 1] + m.dv)) * h - 0.5
    s0, t0 = np.floor(s).astype(np.int64), np.floor(t).astype(np.int64)
    fs, ft = s - s0, t - t0

    def texel(i, j):
        if tex.wrap == "repeat":
            return y[j % h, i % w]
        inside = (i >= 0) & (i < w) & (j >= 0) & (j < h)
        val = y[np.clip(j, 0, h - 1), np.clip(i, 0, w - 1)]
        return val if tex.wrap == "clamp" else np.where(inside, val, 0.0)
    value = ((1 - fs) * (1 - ft) * texel(s0, t0) + fs * (1 - ft) * texel(s0 + 1, t0)
             + (1 - fs) * ft * texel(s0, t0 + 1) + fs * ft * texel(s0 + 1, t0 + 1))
    return value * tex.scale


def _sphere_mean(path: str, gamma: float) -> float:
    """The sin(theta)-weighted mean over an equirect image of (r + g + b)/3
    after LuxCore's gamma decoding (sphericalfunction.cpp
    SampleableSphericalFunction: rows at theta = pi (y + 0.5)/h)."""
    from ...assets.images import read_image
    img = np.asarray(read_image(path), dtype=np.float64)
    if gamma != 1.0:
        img = np.power(np.clip(img, 0.0, None), gamma)
    h = img.shape[0]
    w = np.sin(np.pi * (np.arange(h) + 0.5) / h)
    return float((img.mean(axis=(1, 2)) * w).sum() / w.sum())


def _is_black(v) -> bool:
    if isinstance(v, (int, float)):
        return v == 0
    return isinstance(v, RGB) and v.r == v.g == v.b == 0


def _grey_and_tint(gain):
    """A gain as (grey factor, None) when it is grey, else (1, the RGB)."""
    if isinstance(gain, (int, float)):
        return float(gain), None
    if isinstance(gain, RGB) and gain.r == gain.g == gain.b:
        return float(gain.r), None
    return 1.0, gain


def _mul(a, b):
    if isinstance(b, (int, float)) and b == 1.0:
        return a
    if isinstance(a, T.TextureRef) or isinstance(b, T.TextureRef):
        return None
    if isinstance(a, (int, float)) and isinstance(b, (int, float)):
        return a * b
    ra = a if isinstance(a, RGB) else RGB(a, a, a)
    rb = b if isinstance(b, RGB) else RGB(b, b, b)
    return RGB(ra.r * rb.r, ra.g * rb.g, ra.b * rb.b)


def _translate(p) -> np.ndarray:
    m = np.eye(4)
    m[:3, 3] = p
    return m


def _look_along(pos, target) -> np.ndarray:
    """Light-to-world with light-space +z from `pos` toward `target`."""
    z = np.subtract(target, pos).astype(np.float64)
    z /= np.linalg.norm(z)
    a = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(a, z)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    m = np.eye(4)
    m[:3, 0], m[:3, 1], m[:3, 2], m[:3, 3] = x, y, z, pos
    return m


def read(path: str, diagnostics: Diagnostics | None = None) -> Scene:
    diagnostics = diagnostics if diagnostics is not None else Diagnostics()
    return _Reader(path, diagnostics).load()
