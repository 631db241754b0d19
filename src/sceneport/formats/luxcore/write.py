"""LuxCore SDL writer: `<name>.cfg` (render settings, a linear image
pipeline) + `<name>.scn` (the scene) + meshes as PLY (uv properties named
``s``/``t``, the only names LuxCore reads, FORMAT-FACTS) + copied images.

Before writing: Mitsuba 3 environment maps get pbrt's row placement
(passes/envmap.py), and a Preetham sky, which pyluxcore 2.11 lacks, is baked
into an `infinite` light (passes/sky.py); in-memory maps are written as EXR.
LuxCore's `sun` is the Preetham sun (`sun_gain`). Every name is made safe
for LuxCore's property syntax, unique per kind (`_Writer.id`).

LuxCore opens every file name relative to the folder it is started in: the
files written here are relative to the output folder, so run LuxCore there
(`sceneport.verify.luxcore.render` does).
"""

from __future__ import annotations

import math
import os

import numpy as np

from ...assets import curves as curves_io
from ...assets.ply import write_ply
from ...assets.spectra import spectrum_to_rgb
from ...diagnostics import Diagnostics, SceneError
from ...output import Output
from ...scene import lights as L
from ...scene import materials as M
from ...scene import media as V
from ...scene import shapes as S
from ...scene import textures as T
from ...scene.scene import Scene
from ...scene.camera import FOCUS_AT_INFINITY
from ...scene.spectra import RGB, Blackbody, NamedSpectrum, SampledSpectrum, blackbody_rgb
from ..pbrt.spectra_data import GLASS_ETA
from ..pbrt.write import fmt_array, primitive_mesh
from ...passes import procedural as proc
from . import densitygrid as dg
from . import semantics as sem

FMT = ("luxcore",)


def num(x: float) -> str:
    x = float(x)
    if x == int(x) and abs(x) < 1e15:
        return str(int(x))
    return f"{x:.9g}"


def nums(values) -> str:
    return " ".join(num(v) for v in values)


def _three(colour: str) -> str:
    """A colour of one number as three: LuxCore reads a light's gain and
    colour as a Spectrum, and one value is an error ("Wrong number of values
    in property"; slg/scene/parselights.cpp, Get<Spectrum>)."""
    return " ".join([colour] * 3) if len(colour.split()) == 1 else colour


def quote(s: str) -> str:
    return '"' + s.replace('"', "'") + '"'


class _Writer:
    def __init__(self, scene: Scene, out: Output, diagnostics: Diagnostics, main_name: str):
        self.scene = scene
        self.out = out
        self.diags = diagnostics
        self.stem = os.path.splitext(main_name)[0]
        self.main_name = main_name
        self.lines: list[str] = []
        self.copied: dict[str, str] = {}  # source path -> name in the output
        self.written_textures: set[str] = set()
        self.squares: set[str] = set()  # roughness^2 textures written (principled)
        self.material_variants: dict[tuple, str] = {}
        self.mesh_files: dict[int, str] = {}
        self.meshes_seen: dict[int, object] = {}
        self.strand_shapes: dict[int, str] = {}  # id(Curves) -> its strands shape: instances share it
        # (kind, source name) -> the name written (`_safe`, unique per kind); the
        # scene's own names are registered first, in sorted order, so that they
        # keep the plain form and the result does not depend on the writing order
        self.names: dict[tuple[str, str], str] = {}
        self.taken: set[tuple[str, str]] = set()
        for kind, table in (("texture", scene.textures), ("material", scene.materials), ("volume", scene.media)):
            for n in sorted(table):
                self.id(kind, n)

    def id(self, kind: str, name: str) -> str:
        """The name written for `name` of `kind`: only what LuxCore's property
        names accept (a '.' splits the key: "Syntax error in texture name"),
        unique among the names of that kind, the same for every use."""
        key = (kind, name)
        if key not in self.names:
            # Volumes are materials in LuxCore: one namespace for both
            # (slg/scene/parsevolumes.cpp, parsematerials.cpp: "You can not
            # replace a material with the volume"), unlike LuxRender v1 or pbrt.
            space = "material" if kind == "volume" else kind
            base = _safe(name) or kind
            safe, n = base, 2
            while (space, safe) in self.taken:
                safe, n = f"{base}_{n}", n + 1
            self.taken.add((space, safe))
            self.names[key] = safe
            if safe != name:
                why = ("LuxCore names take only letters, digits, '_' and '-'" if base != name else
                       "LuxCore's volumes and materials share one namespace" if space != kind else
                       f"another {kind} has that name")
                self.diags.add("approximated", f"{kind} '{name}' written as '{safe}' ({why})", None, "note", FMT)
        return self.names[key]

    def warn(self, code: str, message: str) -> None:
        self.diags.add(code, message, None, "warning", FMT)

    def put(self, name: str, value: str) -> None:
        self.lines.append(f"{name} = {value}")

    # ---------------------------------------------------------------- values
    def colour(self, v, what: str, scale: float = 1.0, kind: str = "reflectance") -> str:
        """A constant colour as LuxCore numbers, times `scale`; `kind` says
        how a sampled spectrum becomes RGB (assets/spectra.py
        `spectrum_to_rgb`: ``reflectance``, ``emission`` or ``ior``)."""
        if scale != 1.0:
            text = self.colour(v, what, kind=kind)
            return nums(float(x) * scale for x in text.split())
        if isinstance(v, bool):
            v = float(v)
        if isinstance(v, (int, float)):
            return num(v)
        if isinstance(v, RGB):
            return nums(v.as_tuple())
        if isinstance(v, NamedSpectrum):
            rgb = sem.spectrum_rgb(v)
            if rgb is None and v.name in GLASS_ETA:
                rgb = RGB(GLASS_ETA[v.name], GLASS_ETA[v.name], GLASS_ETA[v.name])
            if rgb is not None:
                self.warn("approximated", f"{what}: spectrum '{v.name}' written as RGB {nums(rgb.as_tuple())}")
                return nums(rgb.as_tuple())
            self.warn("approximated", f"{what}: spectrum '{v.name}' has no RGB here; written as 1")
            return "1"
        if isinstance(v, Blackbody):
            rgb = blackbody_rgb(v.kelvin)
            self.warn("approximated", f"{what}: blackbody {v.kelvin:g} K written as RGB")
            return nums(rgb.as_tuple())
        if isinstance(v, SampledSpectrum):
            rgb = RGB(*(max(c, 0.0) for c in spectrum_to_rgb(v.wavelengths, v.values, kind)))
            y = sem.lux_luminance(rgb)  # sRGB's Y weights, as luxrays' Spectrum::Y()
            if kind == "emission" and y > 0:
                # a light's spectrum is taken at luminance 1, as pbrt-v4 does
                # (scene/lights.py; pbrt-v4 lights.cpp, media.cpp)
                rgb = RGB(rgb.r / y, rgb.g / y, rgb.b / y)
            self.warn("approximated", f"{what}: a sampled spectrum written as RGB {nums(rgb.as_tuple())}")
            return nums(rgb.as_tuple())
        raise TypeError(v)

    def spectrum(self, v, what: str, scale: float = 1.0) -> str:
        """A property LuxCore reads as a Spectrum (every light's colour, gain,
        ground albedo and colour): always three numbers (see `_three`)."""
        return _three(self.colour(v, what, scale, kind="emission"))

    def value(self, v, what: str, default="0.5", kind: str = "reflectance") -> str:
        """A texture-valued parameter: a constant or the name of a texture."""
        if isinstance(v, T.TextureRef):
            if v.name in self.written_textures:
                return self.id("texture", v.name)
            self.warn("dropped", f"{what}: texture '{v.name}' could not be written; the default {default} is used")
            return default
        return self.colour(v, what, kind=kind)

    def copy_file(self, path: str, folder: str) -> str:
        if path in self.copied:
            return self.copied[path]
        src = path if os.path.isabs(path) else os.path.join(self.scene.base_dir, path)
        norm = os.path.normpath(path)
        # keep a relative layout (so names survive a round trip), else a folder of their own
        keep = not os.path.isabs(path) and not norm.startswith("..")
        rel = self.out.unique(norm.replace(os.sep, "/") if keep else f"{folder}/{os.path.basename(path)}")
        if not keep:
            self.diags.add("asset", f"'{path}' copied as '{rel}' (outside the scene's folder)", None, "note", FMT)
        if os.path.exists(src):
            self.out.copy(src, rel)
        else:
            self.diags.add("missing-file", f"'{path}' does not exist; it is referenced but not copied", None,
                           "warning", FMT)
        self.copied[path] = rel
        return rel

    # ---------------------------------------------------------------- render settings
    def cfg(self) -> str:
        o = self.scene.options
        c = ["# written by sceneport; LuxCore resolves names from the folder it runs in: run it here",
             f"scene.file = {quote(self.stem + '.scn')}",
             f"film.width = {o.film.width}", f"film.height = {o.film.height}"]
        if o.film.kind not in ("rgb", "hdr", "ldr"):
            self.warn("approximated", f"a '{o.film.kind}' film is written as an RGB film")
        kind = {"volpath": "PATHCPU", "path": "PATHCPU", "bdpt": "BIDIRCPU", "lightpath": "LIGHTCPU"}.get(
            o.integrator.kind)
        if kind is None:
            kind = "PATHCPU"
            self.warn("approximated", f"integrator '{o.integrator.kind}' written as LuxCore's path tracer")
        if o.integrator.kind == "path":
            self.diags.add("approximated", "integrator 'path' written as LuxCore's path tracer, which also "
                           "traces media (read back as volpath)", None, "note", FMT)
        c.append(f"renderengine.type = {quote(kind)}")
        if o.sampler.kind not in ("sobol", "independent", "random"):
            self.diags.add("approximated", f"sampler '{o.sampler.kind}' written as LuxCore's SOBOL", None, "note", FMT)
        c.append(f'sampler.type = "{"RANDOM" if o.sampler.kind in ("independent", "random") else "SOBOL"}"')
        c.append(f"batch.haltspp = {o.sampler.spp}")
        if o.sampler.seed:
            c.append(f"renderengine.seed = {o.sampler.seed}")
        # LuxCore's depths count vertices: pbrt's bounces plus one (see read.py)
        # (0, only what the camera sees, is a depth of 1; -1 is unlimited)
        depth = o.integrator.max_depth + 1 if o.integrator.max_depth >= 0 else 64
        if o.integrator.max_depth < 0:
            self.diags.add("approximated", "an unlimited path depth written as 64", None, "note", FMT)
        elif o.integrator.max_depth == 0:
            # measured with pyluxcore 2.11 on the spectral cbox: depths 1 and 2
            # render alike, direct lighting; LuxCore has no emitters-only depth
            self.diags.add("approximated", "path depth 0 (emitters only) written as 1, which LuxCore renders "
                           "with direct lighting", None, "warning", FMT)
        foreign = sorted(k for part in (o.params, o.film.params, o.integrator.params, o.sampler.params,
                                        o.camera.params) for k in part if not k.startswith("luxcore:"))
        if foreign:
            self.diags.add("dropped", "settings of other renderers are not written: " + ", ".join(foreign),
                           None, "note", FMT)
        # all four limits: LuxCore's defaults cap diffuse and glossy bounces at 4
        # (src/slg/engines/pathtracer.cpp), pbrt has only the total
        c += [f"path.pathdepth.{k} = {depth}" for k in ("total", "diffuse", "glossy", "specular")]
        for key, val in sorted(o.params.items()):
            if key.startswith(("luxcore:path.russianroulette", "luxcore:path.clamping")):
                c.append(f"{key[len('luxcore:'):]} = {val}")
        f = o.filter
        if f.kind == "box":
            c += ['film.filter.type = "BOX"', f"film.filter.xwidth = {num(f.radius[0])}",
                  f"film.filter.ywidth = {num(f.radius[1])}"]
        elif f.kind == "gaussian":
            c += ['film.filter.type = "GAUSSIAN"', f"film.filter.xwidth = {num(f.radius[0])}",
                  f"film.filter.ywidth = {num(f.radius[1])}",
                  f"film.filter.gaussian.alpha = {num(1.0 / (2 * f.sigma * f.sigma))}"]
        elif f.kind == "mitchell":
            c += ['film.filter.type = "MITCHELL"', f"film.filter.xwidth = {num(f.radius[0])}",
                  f"film.filter.ywidth = {num(f.radius[1])}", f"film.filter.mitchell.b = {num(f.b)}",
                  f"film.filter.mitchell.c = {num(f.c)}"]
        else:
            c += ['film.filter.type = "GAUSSIAN"', f"film.filter.xwidth = {num(f.radius[0])}",
                  f"film.filter.ywidth = {num(f.radius[1])}"]
            self.warn("approximated", f"pixel filter '{f.kind}' written as a gaussian")
        # a fixed linear pipeline: the film's values are the scene's radiance times exposure
        c += ['film.imagepipelines.0.0.type = "TONEMAP_LINEAR"',
              f"film.imagepipelines.0.0.scale = {num(o.film.exposure)}",
              ]
        if o.film.filename:
            c += ['film.outputs.0.type = "RGB_IMAGEPIPELINE"', "film.outputs.0.index = 0",
                  f"film.outputs.0.filename = {quote(o.film.filename)}"]
        return "\n".join(c) + "\n"

    # ---------------------------------------------------------------- camera
    def camera(self) -> None:
        o = self.scene.options
        cam = o.camera
        w, h = o.film.width, o.film.height
        if cam.projection not in ("perspective", "orthographic", "spherical"):
            self.warn("approximated", f"camera '{cam.projection}' written as perspective")
        self.put("scene.camera.type", quote({"spherical": "environment"}.get(cam.projection, "perspective")
                                            if cam.projection != "orthographic" else "orthographic"))
        m = np.asarray(cam.transform, dtype=np.float64)
        x, y, z, orig = m[:3, 0], m[:3, 1], m[:3, 2], m[:3, 3]
        zn = z / np.linalg.norm(z)
        yn = y / np.linalg.norm(y)
        r3 = m[:3, :3]
        if not np.allclose(np.abs(r3.T @ r3), np.eye(3), atol=1e-6):
            self.warn("approximated", "camera transform with scale or shear written as a look-at")
            yn = yn - zn * float(np.dot(yn, zn))
            yn /= np.linalg.norm(yn)
        self.put("scene.camera.lookat.orig", nums(orig))
        self.put("scene.camera.lookat.target", nums(orig + zn))
        self.put("scene.camera.up", nums(yn))
        lux_right = np.cross(zn, yn)  # LuxCore's image right with its default window
        mirrored = float(np.dot(lux_right, x)) < 0  # canonical image right is LuxCore's left
        if not mirrored and cam.screen_window is None and cam.fov_axis == "larger":
            self.put("scene.camera.fieldofview", num(cam.fov))  # LuxCore's own form
        else:
            # explicit window: the fov spans screen -1..1, pbrt's window puts that on the shorter axis
            fov = cam.fov_along("smaller", w, h)
            if cam.fov_axis != "smaller":
                self.diags.add("approximated", f"field of view {cam.fov:g} along '{cam.fov_axis}' written as "
                               f"{fov:g} along the shorter axis", None, "note", FMT)
            ratio = w / h
            win = cam.screen_window or ((-ratio, ratio, -1.0, 1.0) if ratio >= 1 else
                                        (-1.0, 1.0, -1 / ratio, 1 / ratio))
            x0, x1, y0, y1 = win
            if mirrored:
                x0, x1 = -x0, -x1
            self.put("scene.camera.fieldofview", num(fov))
            self.put("scene.camera.screenwindow", nums((x0, x1, y0, y1)))
        focus = cam.focus_distance
        if cam.lens_radius > 0:
            self.put("scene.camera.lensradius", num(cam.lens_radius))
            if focus > FOCUS_AT_INFINITY:
                # slg/cameras/projective.cpp normalises (focus point - origin) in
                # float: beyond ~1e19 every ray is NaN and the image black
                # (measured: LuxRender's default 1e30 renders black).
                self.diags.add("approximated", f"focus distance {focus:.3g} written as {FOCUS_AT_INFINITY:.0e} "
                               "(LuxCore's thin lens overflows beyond about 1e19)", None, "note", FMT)
                focus = FOCUS_AT_INFINITY
        self.put("scene.camera.focaldistance", num(focus))
        if cam.near_clip is not None:
            self.put("scene.camera.cliphither", num(cam.near_clip))
        if cam.far_clip is not None:
            self.put("scene.camera.clipyon", num(cam.far_clip))
        if (cam.shutter_open, cam.shutter_close) != (0.0, 1.0):
            self.put("scene.camera.shutteropen", num(cam.shutter_open))
            self.put("scene.camera.shutterclose", num(cam.shutter_close))
        if _moving(cam.transform, cam.transform_end) is not None:
            # not yet: LuxCore cameras take a motion system too (slg/scene/parseobjects.cpp
            # notes theirs is local-to-global), which needs this writer's mirrored
            # camera frame at both keys
            self.warn("dropped", "camera motion blur is not written (the start transform is used)")
        if cam.medium and cam.medium in self.scene.media:
            # slg/scene/parsecamera.cpp: scene.camera.volume is read only with
            # autovolume off (its default, on, takes the volume of whatever
            # the screen's middle ray hits, or the world default: a camera in
            # fog saw none, tests/test_spotfog.py)
            self.put("scene.camera.autovolume.enable", "0")
            self.put("scene.camera.volume", quote(self.id("volume", cam.medium)))

    # ---------------------------------------------------------------- media
    def media(self) -> None:
        for name in sorted(self.scene.media):
            med = self.scene.media[name]
            pre = f"scene.volumes.{self.id('volume', name)}."
            if isinstance(med, V.GridMedium) and self.grid_volume(name, med, pre):
                continue
            if not isinstance(med, V.HomogeneousMedium) or med.preset:
                if isinstance(med, V.UnknownMedium) and med.source_format == "luxcore":
                    self.put(pre + "type", quote(med.type))
                    for k in sorted(med.params):
                        self.put(pre + k, " ".join(med.params[k]))
                    continue
                self.warn("dropped", f"medium '{name}' ({type(med).__name__}) written as a clear volume")
                self.put(pre + "type", '"clear"')
                self.put(pre + "absorption", "0 0 0")
                continue
            what = f"medium '{name}'"
            if med.scale != 1.0:
                self.diags.add("approximated", f"{what}: scale {med.scale:g} folded into its coefficients", None,
                               "note", FMT)
            if _is_zero(med.sigma_s) or med.scale == 0:
                self.put(pre + "type", '"clear"')
                self.put(pre + "absorption", self.colour(med.sigma_a, what, med.scale))
            else:
                self.put(pre + "type", '"homogeneous"')
                self.put(pre + "absorption", self.colour(med.sigma_a, what, med.scale))
                self.put(pre + "scattering", self.colour(med.sigma_s, what, med.scale))
                self.put(pre + "asymmetry", nums((med.g,) * 3))
                if med.g != 0:
                    # slg/volumes/volume.cpp SchlickScatter: k = 1.55 g - 0.55 g^3,
                    # same sign as g (measured: tests/test_luxcore_media.py)
                    self.diags.add("approximated", f"{what}: LuxCore's phase function is Schlick's approximation "
                                   f"of Henyey-Greenstein g {med.g:g}", None, "note", FMT)
                # LuxCore's default is single scattering (slg/volumes/homogenous.cpp);
                # other renderers' media scatter multiply
                self.put(pre + "multiscattering", "0" if getattr(med, "single_scattering", False) else "1")
            if not _is_zero(med.emission):
                self.put(pre + "emission", self.colour(med.emission, what, med.emission_scale, kind="emission"))

    def grid_volume(self, name: str, med: V.GridMedium, pre: str) -> bool:
        """A grid medium as a `heterogeneous` volume (slg/scene/parsevolumes.cpp)
        whose absorption and scattering are `scale` textures of one
        `densitygrid` (parsetextures.cpp) and the coefficients; False when the
        grid cannot be had (then the caller writes its fallback)."""
        from ...assets.volgrid import writable_density
        what = f"medium '{name}'"
        density = writable_density(med, self.scene, what, lambda code, message, severity:
                                   self.diags.add(code, message, None, severity, FMT), to_pbrt=False)
        if density is None:
            return False
        if med.preset:
            self.warn("approximated", f"{what}: the measured preset '{med.preset}' is not written; its coefficients are")
        tex = self.id("texture", f"{name}_density")
        tpre = f"scene.textures.{tex}."
        nz, ny, nx = density.shape
        self.put(tpre + "type", '"densitygrid"')
        self.put(tpre + "nx", str(nx))
        self.put(tpre + "ny", str(ny))
        self.put(tpre + "nz", str(nz))
        # clamp: inside the box every lookup is the canonical one (see
        # densitygrid.py); outside it LuxCore repeats the border values where
        # pbrt's grid is empty, which only shows if the medium's shape is larger
        self.put(tpre + "wrap", '"clamp"')
        self.put(tpre + "storage", '"float"')  # the default "auto" stores halves
        self.put(tpre + "data", fmt_array(np.asarray(density, dtype=np.float64)))
        self.put(tpre + "mapping.type", '"globalmapping3d"')
        w2t = dg.world_to_texture(med.transform, med.p0, med.p1, density.shape)
        self.put(tpre + "mapping.transformation", nums(w2t.T.ravel()))  # column by column
        for key, coeff in (("absorption", med.sigma_a), ("scattering", med.sigma_s)):
            stex = self.id("texture", f"{name}_{key}")
            self.put(f"scene.textures.{stex}.type", '"scale"')
            self.put(f"scene.textures.{stex}.texture1", tex)
            self.put(f"scene.textures.{stex}.texture2", self.colour(coeff, what, med.scale))
            self.put(pre + key, stex)
        self.put(pre + "type", '"heterogeneous"')
        self.put(pre + "asymmetry", nums((med.g,) * 3))
        size, count = dg.step_size(med.transform, med.p0, med.p1, density.shape)
        self.put(pre + "steps.size", num(size))
        self.put(pre + "steps.maxcount", str(count))
        self.put(pre + "multiscattering", "0" if getattr(med, "single_scattering", False) else "1")
        if not _is_zero(med.emission):
            self.put(pre + "emission", self.colour(med.emission, what, med.emission_scale))
        return True

    # ---------------------------------------------------------------- textures
    def textures(self) -> None:
        pending = sorted(self.scene.textures)
        # textures may refer to textures: write in dependency order
        for _ in range(len(pending) + 1):
            rest = []
            for name in pending:
                if self._deps_ready(self.scene.textures[name]):
                    self.texture(name, self.scene.textures[name])
                else:
                    rest.append(name)
            pending = rest
            if not pending:
                break
        for name in pending:
            self.warn("dropped", f"texture '{name}' refers to textures that cannot be written")

    def _deps_ready(self, tex) -> bool:
        refs = [getattr(tex, attr, None) for attr in ("tex", "scale", "tex1", "tex2", "amount", "value")]
        refs += list(getattr(tex, "params", {}).values())  # a procedural's texture parameters
        for v in refs:
            if isinstance(v, T.TextureRef) and v.name not in self.written_textures and v.name in self.scene.textures:
                return False
            # a procedural kept by name holds its values as read: a texture by
            # its name (LuxCore bombing "bullet = bullettex"); LuxCore needs it
            # defined first ("Syntax error in texture name", slg parsetextures.cpp)
            if isinstance(v, list) and len(v) == 1 and isinstance(v[0], str) and v[0] in self.scene.textures \
                    and v[0] not in self.written_textures:
                return False
        return True

    def mapping(self, pre: str, m: T.UVMapping, what: str) -> None:
        if m.kind != "uv":
            self.warn("approximated", f"{what}: a {m.kind} mapping written as uv mapping")
        self.put(pre + "mapping.type", '"uvmapping2d"')
        self.put(pre + "mapping.uvscale", nums((m.su, m.sv)))
        self.put(pre + "mapping.uvdelta", nums((m.du, sem.flip_v_offset(m.sv, m.dv))))

    def texture(self, name: str, tex) -> None:
        pre = f"scene.textures.{self.id('texture', name)}."
        what = f"texture '{name}'"
        if isinstance(tex, T.ImageTexture):
            self.put(pre + "type", '"imagemap"')
            # file type and encoding made exact for LuxCore (passes/textures.py)
            from ...passes.textures import image_texture_for_target
            tex = image_texture_for_target(tex, "luxcore", self.out, self.diags, self.scene.base_dir, self.copied)
            self.put(pre + "file", quote(tex.filename))
            gamma, exact = sem.gamma_of_encoding(tex.encoding)
            if not exact:
                self.warn("approximated", f"{what}: sRGB encoding written as LuxCore gamma 2.2")
            self.put(pre + "gamma", num(gamma))
            if tex.scale != 1.0:
                self.put(pre + "gain", num(tex.scale))
            if tex.channel:
                self.put(pre + "channel", quote(tex.channel))
            if tex.wrap != "repeat":
                self.put(pre + "wrap", quote(tex.wrap))
            if tex.filter == "point":
                self.put(pre + "filter", '"nearest"')
            if tex.invert:
                self.warn("dropped", f"{what}: invert is not written")
            self.mapping(pre, tex.mapping, what)
        elif isinstance(tex, T.ConstantTexture):
            v = tex.value
            self.put(pre + "type", '"constfloat1"' if isinstance(v, (int, float)) else '"constfloat3"')
            self.put(pre + "value", self.value(v, what))
        elif isinstance(tex, T.ScaleTexture):
            self.put(pre + "type", '"scale"')
            self.put(pre + "texture1", self.value(tex.tex, what, "1"))
            self.put(pre + "texture2", self.value(tex.scale, what, "1"))
        elif isinstance(tex, T.MixTexture):
            self.put(pre + "type", '"mix"')
            self.put(pre + "texture1", self.value(tex.tex1, what, "0"))
            self.put(pre + "texture2", self.value(tex.tex2, what, "1"))
            self.put(pre + "amount", self.value(tex.amount, what))
        elif isinstance(tex, T.CheckerboardTexture):
            self.put(pre + "type", '"checkerboard2d"' if tex.dimension == 2 else '"checkerboard3d"')
            self.put(pre + "texture1", self.value(tex.tex1, what, "1"))
            self.put(pre + "texture2", self.value(tex.tex2, what, "0"))
            if tex.dimension == 2:
                self.mapping(pre, tex.mapping, what)
            else:
                self.mapping3d(pre, tex.mapping, what)
        elif isinstance(tex, T.ProceduralTexture):
            if not self.procedural(name, pre, tex, what):
                return
        else:
            self.warn("dropped", f"{what}: {getattr(tex, 'type', type(tex).__name__)} has no LuxCore equivalent")
            return
        self.written_textures.add(name)

    def procedural(self, name: str, pre: str, tex: T.ProceduralTexture, what: str) -> bool:
        """A procedural texture through passes/procedural.py; False when it
        was written as something else (or dropped)."""
        tr = proc.translate(tex, "luxcore")
        if tr is None:
            fb = proc.fallback(tex, "luxcore")
            if fb is not None:
                self.warn(fb[1], f"{what}: {fb[2]}")
                self.texture(name, fb[0])
            else:
                self.warn("dropped", f"{what}: {tex.source_format} procedural '{tex.type}' has no LuxCore "
                          "equivalent")
            return False
        cls, params, mapping = tr
        self.put(pre + "type", quote(cls))
        spec = proc.spec_of("luxcore", cls)
        kinds = {proc.param_name(p, "luxcore"): p.kind for p in spec.params} if spec is not None else {}
        for k in sorted(params):
            val = params[k]
            if spec is None or " " in k:  # kept verbatim (LuxCore's own raw values)
                if " " in k:
                    self.warn("unused-parameter", f"{what}: parameter '{k}' of {tex.source_format} is not written")
                    continue
                self.put(pre + k, " ".join(val))
            elif kinds.get(k) == "int":
                self.put(pre + k, str(int(val)))
            elif kinds.get(k) == "float":
                self.put(pre + k, num(float(val)))
            else:
                self.put(pre + k, self.value(val, what))
        if spec is None:
            return True
        if spec.solid:
            self.mapping3d(pre, mapping, what)
        elif spec.canon == "bilerp":
            m = mapping
            if (m.kind, m.su, m.sv, m.du, m.dv) != ("uv", 1.0, 1.0, 0.0, 0.0):
                self.warn("approximated", f"{what}: LuxCore's bilerp has no uv mapping; the mapping is dropped")
        else:
            if mapping.kind != "uv":
                self.warn("approximated", f"{what}: a {mapping.kind} mapping written as uv mapping")
            scale, delta = proc.luxcore_uv_mapping(mapping)
            self.put(pre + "mapping.type", '"uvmapping2d"')
            self.put(pre + "mapping.uvscale", nums(scale))
            self.put(pre + "mapping.uvdelta", nums(delta))
        return True

    def mapping3d(self, pre: str, m: T.UVMapping, what: str) -> None:
        """A solid texture's mapping: W (p_tex = W @ p) as `transformation`
        (slg/textures/mapping/mapping.cpp)."""
        kinds = {"3d": "globalmapping3d", "planar": "globalmapping3d", "uv3d": "uvmapping3d",
                 "local3d": "localmapping3d"}
        mtype = kinds.get(m.kind)
        if mtype is None:
            self.warn("approximated", f"{what}: a {m.kind} mapping of a solid texture written as global")
            mtype = "globalmapping3d"
        self.put(pre + "mapping.type", quote(mtype))
        self.put(pre + "mapping.transformation", nums(proc.solid_w2t(m).T.ravel()))  # column by column

    # ---------------------------------------------------------------- materials
    def roughness(self, pre: str, r: M.Roughness, what: str) -> None:
        def one(a):
            if isinstance(a, (int, float)):
                if r.remap == "pbrt-v4":
                    a = math.sqrt(a)
                elif r.remap == "pbrt-v3":
                    from ..pbrt.read import v3_roughness_to_alpha
                    a = v3_roughness_to_alpha(a)
                return num(sem.lux_roughness_from_alpha(float(a)))
            if r.remap:
                self.warn("approximated", f"{what}: a remapped roughness texture is written unmapped")
            return self.value(a, what, "0.1")
        if r.distribution == "beckmann":
            self.warn("approximated", f"{what}: a Beckmann roughness written as LuxCore's GGX-like alpha")
        self.put(pre + "uroughness", one(r.alpha_u))
        self.put(pre + "vroughness", one(r.alpha_v))

    @staticmethod
    def ior_rgb(value) -> RGB | None:
        """An eta or k as RGB: numbers, RGB, named metals, sampled spectra; None for a texture."""
        rgb = sem.spectrum_rgb(value)
        if rgb is None and isinstance(value, SampledSpectrum):
            rgb = RGB(*spectrum_to_rgb(value.wavelengths, value.values, "ior"))
        return rgb

    def coated_conductor(self, pre: str, mat: M.CoatedConductor, what: str) -> None:
        """LuxCore has no dielectric layer over a metal (glossycoating is a
        Schlick coat over any base): as in the Mitsuba 3 writer, the coated
        conductor becomes metal2 whose normal-incidence reflectance is the
        whole smooth stack's (assets/spectra.py coated_conductor_k); the bare
        metal2 was 4-11% too bright against the stack (tests/test_mitsuba_gaps.py
        measures the same construction in Mitsuba)."""
        from ...assets.spectra import coated_conductor_k, conductor_k_for_reflectance
        base = M.Conductor(eta=mat.conductor_eta, k=mat.conductor_k, reflectance=mat.reflectance,
                           roughness=mat.conductor_roughness)
        if mat.reflectance is not None:
            r = sem.constant_of(mat.reflectance, self.scene.textures)
            k = sem.spectrum_rgb(conductor_k_for_reflectance(r)) if isinstance(r, (int, float, RGB)) else None
            eta = RGB(1, 1, 1) if k is not None else None
        else:
            eta, k = (self.ior_rgb(x if x is not None else NamedSpectrum(f"metal-Cu-{part}"))
                      for x, part in ((mat.conductor_eta, "eta"), (mat.conductor_k, "k")))
        coat, thickness = mat.interface_eta, mat.thickness
        if not (isinstance(eta, RGB) and isinstance(k, RGB) and isinstance(coat, (int, float))
                and isinstance(thickness, (int, float))):
            self.warn("approximated", f"{what}: coated conductor with textured or spectral parameters written as "
                      "metal2 without its coat")
            self.conductor(pre, base, what)
            return
        # pbrt-v4 attenuates each crossing of the layer by exp(-thickness) even
        # without a medium (bxdfs.h LayeredBxDF Tr); other sources' thickness does not.
        crossing = math.exp(-float(thickness)) if self.scene.source_format == "pbrt-v4" else 1.0
        base.eta, base.k, base.reflectance = eta, coated_conductor_k(eta, k, float(coat), crossing), None
        self.warn("approximated", f"{what}: LuxCore has no coated conductor; written as metal2 with the coated "
                  "stack's normal-incidence reflectance (the coat's own highlight is lost)")
        self.conductor(pre, base, what)

    def metal_of_reflectance(self, pre: str, reflectance: str) -> None:
        """metal2 with n = 1 and k = fresnelapproxk(r) = 2 sqrt(r / (1 - r)):
        exactly r at normal incidence (pbrt-v4's conductor reflectance,
        materials.h; glTF's metals). A fresnelcolor texture would take n =
        (1 + sqrt r) / (1 - sqrt r) and that k both (slg/textures/fresnel/
        fresnelcolor.cpp, fresneltexture.cpp): F0 0.357 for 0.3 (measured:
        tests/test_principled_agreement.py, tests/test_luxcore_fresnel.py).
        `reflectance` is the written value; the roughness is the caller's."""
        tex = f"{pre[len('scene.materials.'):-1]}__k"
        # here, not before the textures: its input may be one (LuxCore
        # defines textures in the order their names first appear)
        self.put(f"scene.textures.{tex}.type", '"fresnelapproxk"')
        self.put(f"scene.textures.{tex}.texture", reflectance)
        self.put(pre + "type", '"metal2"')
        self.put(pre + "n", "1")
        self.put(pre + "k", tex)

    def conductor(self, pre: str, mat: M.Conductor, what: str) -> None:
        if mat.reflectance is not None:
            if mat.roughness.is_smooth:
                self.put(pre + "type", '"mirror"')
                self.put(pre + "kr", self.value(mat.reflectance, what, "1"))
                return
            self.metal_of_reflectance(pre, self.value(mat.reflectance, what, '1'))
            self.roughness(pre, mat.roughness, what)
            return
        self.put(pre + "type", '"metal2"')
        eta = mat.eta if mat.eta is not None else NamedSpectrum("metal-Cu-eta")
        k = mat.k if mat.k is not None else NamedSpectrum("metal-Cu-k")
        preset = sem.preset_of(eta, k)
        if preset is not None and self.scene.source_format in ("luxcore", "luxrender"):
            # the source's own preset: LuxCore's table (fresnelpreset.cpp)
            self.put(pre + "preset", quote(preset))
        else:
            # RGB n/k (pbrt/spectra_data.py), not LuxCore's preset of the same
            # metal: rendered against Mitsuba 3 (tests/test_luxcore_metal.py)
            # the preset's blue is 5-9% high for gold and copper, n/k within 1.5%
            rgb_eta, rgb_k = self.ior_rgb(eta), self.ior_rgb(k)
            if rgb_eta is not None and rgb_k is not None and not isinstance(eta, (RGB, float, int)):
                self.warn("approximated", f"{what}: conductor spectra written as RGB n/k")
            self.put(pre + "n", self.value(rgb_eta if rgb_eta is not None else eta, what))
            self.put(pre + "k", self.value(rgb_k if rgb_k is not None else k, what))
        self.roughness(pre, mat.roughness, what)

    def squared(self, v, what: str) -> str:
        """alpha = roughness^2 (Burley), for a number or a texture."""
        if isinstance(v, (int, float)):
            return num(float(v) ** 2)
        tex = self.value(v, what, "0.5")
        sq = f"{tex}__squared"
        if sq not in self.squares:
            # put here, after the textures: LuxCore defines textures in the
            # order their names first appear, and this one uses `tex`
            self.squares.add(sq)
            self.put(f"scene.textures.{sq}.type", '"scale"')
            self.put(f"scene.textures.{sq}.texture1", tex)
            self.put(f"scene.textures.{sq}.texture2", tex)
        return sq

    def principled(self, pre: str, mat: M.Principled, what: str) -> None:
        """The principled BSDF as glossy2 (its dielectric part) mixed by
        `metallic` with a metal2 of the base colour. Not LuxCore's disney:
        pyluxcore 2.11's DisneyMaterial::Evaluate multiplies DisneyEvaluate's
        f*cos by cos(light) again (slg/materials/disney.cpp, "follows LuxRender
        habit"), so every light sample is cos(theta) too dark (measured
        against Mitsuba 3's principled: 0.87x, 0.50x, 0.26x at 30, 60 and 75
        degrees; glossy2: 1.00x, 0.97x, 0.86x)."""
        self.warn("approximated", f"{what}: principled written as glossy2 and metal2 mixed by metallic (LuxCore's "
                  "disney is too dark under light sampling)")
        for attr in ("clearcoat", "sheen", "anisotropic"):
            if not _is_zero(getattr(mat, attr)):
                self.warn("dropped", f"{what}: principled {attr} is not written")
        if not (_is_zero(mat.spec_trans) and _is_zero(mat.diff_trans)):
            self.warn("dropped", f"{what}: principled transmission is not written")
        base = pre[len("scene.materials."):-1]
        metallic = mat.metallic
        parts = {}
        if not (isinstance(metallic, (int, float)) and metallic >= 1):
            dielectric = pre if _is_zero(metallic) else f"scene.materials.{base}__dielectric."
            self.put(dielectric + "type", '"glossy2"')
            self.put(dielectric + "kd", self.value(mat.base_color, what))
            spec, tint = mat.specular, mat.specular_tint
            if isinstance(spec, (int, float)) and _is_zero(tint):
                self.put(dielectric + "ks", num(0.08 * float(spec)))  # Burley: F0 = 0.08 specular
            else:
                self.warn("approximated", f"{what}: a textured or tinted principled specular written as ks 0.04")
                self.put(dielectric + "ks", "0.04")
            alpha = self.squared(mat.roughness, what)
            self.put(dielectric + "uroughness", alpha)
            self.put(dielectric + "vroughness", alpha)
            parts["dielectric"] = dielectric
        if not _is_zero(metallic):
            metal = pre if "dielectric" not in parts else f"scene.materials.{base}__metal."
            alpha = self.squared(mat.roughness, what)
            self.metal_of_reflectance(metal, self.value(mat.base_color, what, '0.5'))
            self.put(metal + "uroughness", alpha)
            self.put(metal + "vroughness", alpha)
            parts["metal"] = metal
        if len(parts) == 2:
            # LuxCore's mix amount weights material2 (FORMAT-FACTS "Mix weights")
            self.put(pre + "type", '"mix"')
            self.put(pre + "material1", quote(parts["dielectric"][len("scene.materials."):-1]))
            self.put(pre + "material2", quote(parts["metal"][len("scene.materials."):-1]))
            self.put(pre + "amount", self.value(metallic, what))

    def material_body(self, name: str, mat: M.Material) -> None:
        pre = f"scene.materials.{self.id('material', name)}."
        what = f"material '{name}'"
        if isinstance(mat, M.Hair):
            # no hair bsdf: a diffuse of the fibre's colour (formats/hair.py)
            from ..hair import as_diffuse
            mat = as_diffuse(mat)
            self.warn("approximated", f"{what}: no hair material; written as a diffuse of the fibre's colour "
                      f"{tuple(round(c, 4) for c in mat.reflectance.as_tuple())}")
        if isinstance(mat, M.Diffuse):
            rough = not (isinstance(mat.sigma, (int, float)) and mat.sigma == 0)
            self.put(pre + "type", '"roughmatte"' if rough else '"matte"')
            self.put(pre + "kd", self.value(mat.reflectance, what))
            if rough:
                self.put(pre + "sigma", self.value(mat.sigma, what, "0"))
        elif isinstance(mat, M.Dielectric):
            kind = "archglass" if mat.thin else ("glass" if mat.roughness.is_smooth else "roughglass")
            if mat.thin and not mat.roughness.is_smooth:
                self.warn("approximated", f"{what}: a rough thin dielectric written as smooth archglass")
            self.put(pre + "type", quote(kind))
            self.put(pre + "kr", self.value(mat.reflectance, what, "1"))
            self.put(pre + "kt", self.value(mat.transmittance, what, "1"))
            eta = mat.eta
            if isinstance(eta, NamedSpectrum) and eta.name in GLASS_ETA:
                self.warn("approximated", f"{what}: dispersive '{eta.name}' written as IOR {GLASS_ETA[eta.name]}")
                eta = GLASS_ETA[eta.name]
            self.put(pre + "interiorior", self.value(eta, what, "1.5"))
            self.put(pre + "exteriorior", "1")
            if kind == "roughglass":
                self.roughness(pre, mat.roughness, what)
        elif isinstance(mat, M.Conductor):
            self.conductor(pre, mat, what)
        elif isinstance(mat, M.CoatedDiffuse):
            if mat.model != "ashikhmin-shirley":
                self.warn("approximated", f"{what}: coated diffuse ({mat.model}) written as LuxCore glossy2 "
                          "(an Ashikhmin-Shirley coat)")
            self.put(pre + "type", '"glossy2"')
            # glossy2's base shows kd (1 - Schlick): the kd that gives the
            # source model's diffuse albedo (passes/coated.py)
            from ...passes import coated
            kd, why = coated.written_diffuse(mat, "ashikhmin-shirley")
            if why:
                self.warn("approximated", f"{what}: {why}")
            self.put(pre + "kd", self.value(kd, what))
            if isinstance(mat.eta, (int, float)) and isinstance(mat.specular, (int, float, RGB)):
                self.put(pre + "ks", self.colour(sem.ks_from_coat(float(mat.eta), mat.specular), what))
            else:
                self.warn("approximated", f"{what}: a textured coat written with ks 0.04 (eta 1.5)")
                self.put(pre + "ks", "0.04")
            self.roughness(pre, mat.roughness, what)
            if not _is_zero(mat.albedo) and isinstance(mat.thickness, (int, float)) and mat.thickness:
                self.put(pre + "ka", self.value(mat.albedo, what, "0"))
                self.put(pre + "d", self.value(mat.thickness, what, "0"))
        elif isinstance(mat, M.Mix):
            # LuxCore's amount weights material2, as the canonical Mix (FORMAT-FACTS "Mix weights")
            self.put(pre + "type", '"mix"')
            self.put(pre + "material1", quote(self.id("material", mat.materials[0])))
            self.put(pre + "material2", quote(self.id("material", mat.materials[1])))
            self.put(pre + "amount", self.value(mat.amount, what))
        elif isinstance(mat, M.Interface):
            self.put(pre + "type", '"null"')
        elif isinstance(mat, M.DiffuseTransmission):
            self.put(pre + "type", '"mattetranslucent"')
            s = mat.scale
            reflectance = _scaled(mat.reflectance, s) if isinstance(s, (int, float)) else mat.reflectance
            self.put(pre + "kr", self.value(reflectance, what))
            # LuxCore renders t = kt (1 - kr) (semantics.py): kt = T / (1 - R)
            transmittance = _scaled(mat.transmittance, s) if isinstance(s, (int, float)) else mat.transmittance
            kt, exact = sem.luxcore_kt_for(sem.constant_of(reflectance, self.scene.textures),
                                           sem.constant_of(transmittance, self.scene.textures))
            if not exact and not isinstance(kt, (int, float, RGB)):
                kt = transmittance  # a texture: written as it is
            if not exact:
                why = ("reflectance + transmittance above 1, kt clamped to 1" if isinstance(kt, (int, float, RGB))
                       else "a textured transmittance is written as kt")
                self.warn("approximated", f"{what}: LuxCore's mattetranslucent transmits kt (1 - kr); {why}")
            self.put(pre + "kt", self.value(kt, what))
        elif isinstance(mat, M.TwoSided):
            self.put(pre + "type", '"twosided"')
            self.put(pre + "frontmaterial", quote(self.id("material", mat.front)))
            self.put(pre + "backmaterial", quote(self.id("material", mat.back or mat.front)))
        elif isinstance(mat, M.Principled) and self.scene.source_format != "luxcore":
            self.principled(pre, mat, what)
        elif isinstance(mat, M.Principled):  # LuxCore's own disney, kept as authored
            self.put(pre + "type", '"disney"')
            for key, attr in (("basecolor", "base_color"), ("metallic", "metallic"), ("roughness", "roughness"),
                              ("specular", "specular"), ("speculartint", "specular_tint"),
                              ("clearcoat", "clearcoat"), ("clearcoatgloss", "clearcoat_gloss"),
                              ("anisotropic", "anisotropic"), ("sheen", "sheen"), ("sheentint", "sheen_tint")):
                self.put(pre + key, self.value(getattr(mat, attr), what))
            if not (_is_zero(mat.spec_trans) and _is_zero(mat.diff_trans)):
                self.warn("dropped", f"{what}: principled transmission is not written")
        elif isinstance(mat, M.CoatedConductor):
            self.coated_conductor(pre, mat, what)
        elif isinstance(mat, M.Unknown) and mat.source_format == "luxcore":
            self.put(pre + "type", quote(mat.type))
            for k in sorted(mat.params):
                self.put(pre + k, " ".join(mat.params[k]))
        elif isinstance(mat, M.Unknown) and mat.source_format == "luxrender":
            self.luxrender_material(pre, name, mat, what)
        else:
            self.warn("approximated", f"{what}: {type(mat).__name__} {getattr(mat, 'type', '')} has no LuxCore "
                      "equivalent; written as a grey matte")
            self.put(pre + "type", '"matte"')
            self.put(pre + "kd", "0.5")
        if mat.bump is not None:
            self.put(pre + "bumptex", self.value(mat.bump, what, "0"))
        same = [n for n in sorted(self.written_textures) if isinstance(self.scene.textures.get(n), T.ImageTexture)
                and self.scene.textures[n].filename == mat.normal_map
                and self.scene.textures[n].encoding == "linear"]
        if mat.normal_map and same:
            self.put(pre + "normaltex", self.id("texture", same[0]))
        elif mat.normal_map:
            tex = self.id("texture", f"{name}__normalmap")
            self.lines_before.append(f'scene.textures.{tex}.type = "imagemap"')
            self.lines_before.append(f"scene.textures.{tex}.file = {quote(self.copy_file(mat.normal_map, 'textures'))}")
            self.lines_before.append(f"scene.textures.{tex}.gamma = 1")
            self.put(pre + "normaltex", tex)
        if mat.one_sided and not isinstance(mat, (M.Dielectric, M.Interface, M.Mix, M.TwoSided)):
            self.warn("approximated", f"{what}: a one-sided material is two-sided in LuxCore")

    def luxrender_material(self, pre: str, name: str, mat: M.Unknown, what: str) -> None:
        """A LuxRender v1 material without a family in the model: the five
        LuxCore shares translated exactly (formats/luxrender/
        luxcore_materials.py), the others approximated as for every target
        (passes/foreign_materials.py), their parts written first."""
        from ..luxrender import luxcore_materials as shared
        if mat.type not in shared.SHARED:
            from ...passes.foreign_materials import approximate_material
            new, parts = approximate_material(self.scene, name, "luxcore", self.diags)
            for part_name in M.dependency_order(parts):
                self.material_body(part_name, parts[part_name])
            new.bump, new.normal_map = None, None  # written by the caller
            self.material_body(name, new)
            return
        values, notes = shared.from_luxrender(mat.type, mat.params, self.scene.textures)
        for message in notes:
            self.warn("dropped", f"{what} (LuxRender {mat.type}): {message}")
        self.put(pre + "type", quote(mat.type))
        for key, v in values.items():
            if key == "base":
                self.put(pre + key, quote(self.id("material", v)))
            elif isinstance(v, bool):
                self.put(pre + key, "1" if v else "0")
            elif isinstance(v, str):
                if v:
                    self.put(pre + key, quote(v))
            else:
                self.put(pre + key, self.value(v, what))

    def materials(self) -> None:
        from ..luxrender.luxcore_materials import definition_order  # a coating's base first, too
        for name in definition_order(self.scene.materials, sorted(self.scene.materials)):
            self.material_body(name, self.scene.materials[name])

    def variant(self, shape: S.Shape, index: int) -> str:
        """The material name a shape uses: its own, or a copy that carries
        the shape's emission, media and cut-out (LuxCore keeps those on the
        material)."""
        base = shape.material if shape.material in self.scene.materials else None
        if base is None:
            if shape.material is not None:
                self.warn("undefined-reference", f"shape '{shape.name}': material '{shape.material}' is undefined; "
                          "a grey matte is used")
            base = "__sceneport_default"
            if base not in self.scene.materials and base not in self.material_variants.values():
                self.material_variants[("__default",)] = base
                self.put(f"scene.materials.{self.id('material', base)}.type", '"matte"')
                self.put(f"scene.materials.{self.id('material', base)}.kd", "0.5")
        em, media, alpha = shape.emission, shape.media, shape.alpha
        if em is None and media is None and alpha is None:
            return base
        key = (base, id(em) if em is not None else None,
               (media.inside, media.outside) if media else None, repr(alpha))
        if key in self.material_variants:
            return self.material_variants[key]
        name = base if self._only_user(shape, base) else f"{base}__{shape.name or 'shape'}{index}"
        self.material_variants[key] = name
        pre = f"scene.materials.{self.id('material', name)}."
        if name != base:
            self.diags.add("approximated", f"shape '{shape.name or index}': material '{base}' copied as '{name}' to "
                           "carry the shape's emission, media or cut-out (LuxCore keeps them on materials)",
                           None, "note", FMT)
            self.material_body(name, self.scene.materials.get(base) or M.Diffuse())
        what = f"shape '{shape.name or index}'"
        if em is not None:
            self.put(pre + "emission", self.value(em.radiance, what, "1", kind="emission"))
            gain = em.scale
            if gain != 1.0:
                self.put(pre + "emission.gain", nums((gain,) * 3))
            if em.power is not None:
                # L = colour*gain*P/(pi*A), pbrt-v4's and the canonical power, is
                # LuxCore's without its division by Y(colour) (semantics.py)
                self.put(pre + "emission.power", num(em.power))
                self.put(pre + "emission.efficiency", "1")
                self.put(pre + "emission.normalizebycolor", "0")
            # slg/lights/trianglelight.cpp IsDirectLightSamplingEnabled: with the
            # default AUTO, a mesh of more than 24 triangles is never sampled as a
            # light, only hit (a tessellated sphere light then lights the scene
            # by fireflies alone: killeroo-simple 24x darker). pbrt and Mitsuba
            # always sample emitters.
            self.put(pre + "emission.directlightsampling.type", '"ENABLED"')
            if em.two_sided:
                self.warn("approximated", f"{what}: two-sided emission is one-sided in LuxCore")
            if em.filename:
                self.warn("dropped", f"{what}: an emission image is not written")
        if media is not None:
            if media.inside:
                self.put(pre + "volume.interior", quote(self.id("volume", media.inside)))
            if media.outside:
                self.put(pre + "volume.exterior", quote(self.id("volume", media.outside)))
            if media.inside != media.outside and \
                    isinstance(self.scene.materials.get(base), (M.Diffuse, M.Conductor, M.CoatedDiffuse,
                                                                M.CoatedConductor)):
                # pbrt and Mitsuba give any ray leaving a surface the medium of the side
                # it leaves into (inside by the normal); LuxCore changes volumes only on
                # transmission (slg/utils/pathvolumeinfo.cpp Update). They differ where a
                # ray reaches the surface from the side its medium is not declared on
                # (pbrt-v3 spotfog: fog on the room side of walls declared vacuum
                # inside: Mitsuba 0.2845, the same scene with fog both sides 0.2184)
                self.diags.add("approximated", f"{what}: an opaque surface between media: LuxCore keeps a "
                               "reflected ray in its volume, pbrt and Mitsuba switch it to the side it leaves "
                               "into (alike only where the interface matches where rays come from)", None,
                               "note", FMT)
        if alpha is not None:
            self.put(pre + "transparency", self.value(alpha, what, "1"))
        return name

    def _only_user(self, shape, base) -> bool:
        users = [s for s in self.scene.all_shapes() if s.material == base]
        # every shape of this material carries the same extras: put them on the material itself
        return all(s.media == shape.media and s.emission is shape.emission and repr(s.alpha) == repr(shape.alpha)
                   for s in users)

    # ---------------------------------------------------------------- shapes
    def mesh_of(self, shape: S.Shape) -> S.MeshData | None:
        if isinstance(shape, S.TriangleMesh):
            return shape.mesh
        if isinstance(shape, (S.Rectangle, S.Cube)):
            self.diags.add("approximated", f"shape '{shape.name}': {type(shape).__name__} written as a triangle mesh",
                           None, "note", FMT)
            return primitive_mesh(shape)
        if isinstance(shape, S.Sphere):
            self.diags.add("approximated", f"shape '{shape.name}': sphere written as a triangle mesh "
                           "(LuxCore has no analytic sphere)", None, "note", FMT)
            return tessellate_sphere(shape.radius)
        if isinstance(shape, S.Disk):
            self.diags.add("approximated", f"shape '{shape.name}': disk written as a triangle mesh", None, "note", FMT)
            return tessellate_disk(shape.radius, shape.inner_radius, shape.height)
        if isinstance(shape, S.Cylinder):
            self.diags.add("approximated", f"shape '{shape.name}': cylinder written as a triangle mesh "
                           "(LuxCore has no analytic cylinder)", None, "note", FMT)
            return tessellate_cylinder(shape.radius, shape.z_min, shape.z_max, shape.phi_max)
        if isinstance(shape, S.SubdivisionSurface) and shape.rule == "luxcore":  # with uvs (see `shapes`)
            from ...passes.luxcore_subdiv import opensubdiv_loop
            return opensubdiv_loop(shape.mesh, shape.levels)
        if isinstance(shape, S.SubdivisionSurface):
            self.warn("approximated", f"shape '{shape.name}': subdivision surface written as its control mesh")
            return shape.mesh
        self.warn("dropped", f"shape '{shape.name}': {type(shape).__name__} {getattr(shape, 'type', '')} "
                  "is not written")
        return None

    def ply_for(self, shape: S.Shape, mesh: S.MeshData, label: str) -> str:
        key = (id(mesh), shape.reverse_orientation)
        self.meshes_seen.setdefault(id(mesh), mesh)  # alive while keyed by id: ids are reused
        if key in self.mesh_files:
            return self.mesh_files[key]
        mesh.load()
        if mesh.tangents is not None:
            self.warn("dropped", f"{label}: mesh tangents are not written (LuxCore computes its own from the uvs)")
        idx = np.asarray(mesh.indices)
        if shape.reverse_orientation:
            idx = idx[:, ::-1]  # LuxCore has no reverse-orientation flag: flip the winding
        rel = self.out.unique(f"meshes/{_safe(label)}.ply")
        # LuxCore v = 0 is the top row: flipped block by block, no copy
        write_ply(self.out.path(rel), mesh.positions, idx, mesh.normals, mesh.uvs, uv_names=("s", "t"),
                  flip_v=mesh.uvs is not None)
        self.mesh_files[key] = rel
        return rel

    def shapes(self) -> None:
        entries = [(s, np.asarray(s.transform), _moving(s.transform, s.transform_end)) for s in self.scene.shapes]
        if self.scene.instances:
            self.diags.add("approximated", f"{len(self.scene.instances)} instances expanded into objects "
                           "(they share their PLY files)", None, "note", FMT)
        if any(not s.name for s in self.scene.all_shapes()):
            self.diags.add("approximated", "unnamed shapes are named after their position (shapeN)", None, "note", FMT)
        for inst in self.scene.instances:
            g = self.scene.groups.get(inst.group)
            if g is None:
                self.warn("undefined-reference", f"instance of undefined group '{inst.group}' is dropped")
                continue
            for s in g.shapes:
                inst_end = _moving(inst.transform, inst.transform_end)
                shape_end = _moving(s.transform, s.transform_end)
                end = None
                if inst_end is not None or shape_end is not None:
                    end = (np.asarray(inst.transform if inst_end is None else inst_end)
                           @ np.asarray(s.transform if shape_end is None else shape_end))
                entries.append((s, np.asarray(inst.transform) @ np.asarray(s.transform), end))
        used: set = set()  # source names already written: a repeated one gets its position
        for i, (shape, xf, xf_end) in enumerate(entries):
            curves = isinstance(shape, S.Curves)
            # pyluxcore 2.11 aborts ("malloc(): invalid size") on a subdiv whose
            # source mesh has uvs (measured, inline and PLY): those get the triangles
            native = isinstance(shape, S.SubdivisionSurface) and shape.rule == "luxcore" and shape.mesh.uvs is None
            mesh = None if curves or native else self.mesh_of(shape)
            if mesh is None and not (curves or native):
                continue
            # the i-th entry: a repeated source name (instances) gets its position
            name = self.id("object", f"{shape.name}_{i}" if shape.name in used else shape.name or f"shape{i}")
            if shape.name:
                used.add(shape.name)
            mat = self.variant(shape, i)
            pre = f"scene.objects.{name}."
            # objects after every texture and material line, as LuxCore's own files
            # are laid out (definitions before their users)
            if curves:
                self.object_lines.append(f"{pre}shape = {quote(self.strands(shape, name))}")
            elif isinstance(shape, S.SubdivisionSurface) and shape.rule == "luxcore":
                self.object_lines.append(f"{pre}shape = {quote(self.subdiv(shape, name))}")
            else:
                self.object_lines.append(f"{pre}ply = {quote(self.ply_for(shape, mesh, name))}")
            self.object_lines.append(f"{pre}material = {quote(self.id('material', mat))}")
            t0, t1 = self.scene.options.transform_times
            if xf_end is not None and t1 <= t0:
                # LuxCore refuses motion times that do not increase (parseobjects.cpp)
                self.warn("dropped", f"shape '{shape.name}': motion with equal transform times; start transform used")
                xf_end = None
            if xf_end is not None:
                # slg/scene/parseobjects.cpp: `motion.N.time` (increasing) with the
                # object-to-world `motion.N.transformation` at that time (LuxCore
                # inverts it). Measured (tests/test_render_gaps.py): a sphere moving
                # over the shutter gives a uniform smear of the expected length.
                for k, (time, m) in enumerate(((t0, xf), (t1, xf_end))):
                    self.object_lines.append(f"{pre}motion.{k}.time = {num(time)}")
                    self.object_lines.append(f"{pre}motion.{k}.transformation = "
                                             f"{nums(np.asarray(m, dtype=np.float64).T.reshape(-1))}")
            elif not np.allclose(xf, np.eye(4)):
                self.object_lines.append(f"{pre}transformation = "
                                         f"{nums(np.asarray(xf, dtype=np.float64).T.reshape(-1))}")

    def subdiv(self, shape: S.SubdivisionSurface, name: str) -> str:
        """LuxCore's own `subdiv` shape over its control mesh: the same
        surface only for a SubdivisionSurface of rule "luxcore" (slg/shapes/
        subdiv.cpp; scene/shapes.py)."""
        written = self.__dict__.setdefault("_subdiv_written", {})  # (mesh, levels, flip) -> shape name
        key = (id(shape.mesh), shape.levels, shape.reverse_orientation)
        if key in written:
            return written[key]
        src, sub = self.id("shape", f"{name}_control"), self.id("shape", name)
        self.put(f"scene.shapes.{src}.type", '"mesh"')
        self.put(f"scene.shapes.{src}.ply", quote(self.ply_for(shape, shape.mesh, f"{name}_control")))
        self.put(f"scene.shapes.{sub}.type", '"subdiv"')
        self.put(f"scene.shapes.{sub}.source", quote(src))
        self.put(f"scene.shapes.{sub}.maxlevel", str(int(shape.levels)))
        written[key] = sub
        return sub

    def strands(self, shape: S.Curves, name: str) -> str:
        """A `strands` shape (slg/shapes/strands.cpp): a Cem Yuksel .hair file
        whose points are joined by straight tubes ("solid" tessellation, 12
        sides) of radius thickness / 2. The curves are sampled into 8 straight
        pieces per segment; LuxCore's curves are tubes (pbrt flat curves too)."""
        if id(shape) in self.strand_shapes:
            return self.strand_shapes[id(shape)]
        offsets = curves_io.offsets_of(shape.points, shape.curve_offsets)
        widths = curves_io.point_widths(shape)
        what = f"shape '{shape.name or name}'"
        straight = curves_io.as_polylines(shape.points, widths, offsets, shape.basis, shape.degree)
        if straight is not None:  # polylines already (strands read back): exact
            pts, widths, off = straight
        else:
            pts, widths, off = curves_io.to_polylines(shape.points, widths, offsets, shape.basis, shape.degree)
            self.warn("approximated", f"{what}: curves written as LuxCore strands: 8 straight tube pieces per curve "
                      "segment")
        if shape.curve_type != "cylinder":
            self.warn("approximated", f"{what}: {shape.curve_type} curves written as LuxCore's tubes (same "
                      "silhouette, tube shading)")
        rel = self.out.unique(f"curves/{_safe(name)}.hair")
        curves_io.write_cyhair(self.out.path(rel), pts, widths, off)
        sid = self.id("shape", name)
        pre = f"scene.shapes.{sid}."
        self.put(pre + "type", '"strands"')
        self.put(pre + "file", quote(rel))
        self.put(pre + "tessellation.type", '"solid"')
        self.put(pre + "tessellation.solid.sidecount", "12")
        self.strand_shapes[id(shape)] = sid
        return sid

    # ---------------------------------------------------------------- lights
    def lights(self) -> None:
        for i, light in enumerate(self.scene.lights):
            name = self.id("light", light.name or f"light{i}")
            pre = f"scene.lights.{name}."
            m = np.asarray(light.transform, dtype=np.float64)
            what = f"light '{name}'"
            if light.scale != 1.0:
                self.diags.add("approximated", f"{what}: scale {light.scale:g} folded into its colour", None,
                               "note", FMT)
            if isinstance(light, L.PointLight):
                self.put(pre + "type", '"sphere"' if light.radius > 0 else '"point"')
                self.put(pre + "position", nums(m[:3, 3]))
                if light.radius > 0:
                    self.put(pre + "radius", num(light.radius))
                # slg/lights/pointlight.cpp: the intensity is gain*color/(4 pi), or
                # with power gain*color*P/(4 pi), the canonical one
                four_pi = 1.0 if light.power is not None else 4.0 * math.pi
                self.put(pre + "color", self.spectrum(light.intensity, what, light.scale * four_pi))
                self._power(pre, light)
            elif isinstance(light, L.SpotLight):
                self.put(pre + "type", '"spot"')
                self.put(pre + "position", nums(m[:3, 3]))
                self.put(pre + "target", nums(m[:3, 3] + m[:3, 2]))
                self.diags.add("approximated", f"{what}: written as position and target (a rotation about "
                               "its axis does not matter and is not kept)", None, "note", FMT)
                cone, delta = light.cone_angle, light.cone_delta
                if light.falloff != "quartic" and delta > 0:
                    # LuxCore's cone closest to the source's profile (passes/spot_profile.py)
                    from ...passes.spot_profile import cone_fit
                    cone, delta, residual = cone_fit(light.falloff, cone, delta, "luxcore", keep_power=True)
                    self.warn("approximated", f"{what}: {light.falloff} spot falloff written as LuxCore's "
                              f"(quartic over cos) of the closest cone: cone {light.cone_angle:g}, delta "
                              f"{light.cone_delta:g} -> {cone:g}, {delta:g} (the same power, {residual:.1%} rms "
                              "off)")
                self.put(pre + "coneangle", num(cone))
                self.put(pre + "conedeltaangle", num(delta))
                self.put(pre + "color", self.spectrum(light.intensity, what, light.scale))
                # slg/lights/spotlight.cpp Illuminate/Emit: emittedFactor * falloff / cos(theta);
                # measured against the single-scattering integral, tests/test_spotfog.py
                self.diags.add("approximated", f"{what}: LuxCore's spot emits intensity x falloff / cos(theta), "
                               f"up to {1 / math.cos(math.radians(min(light.cone_angle, 89.0))):.3g}x pbrt's at the "
                               "cone's edge", None, "note", FMT)
                self._power(pre, light)
            elif isinstance(light, L.DistantLight):
                self.put(pre + "type", '"sharpdistant"')
                d = m[:3, 2] / np.linalg.norm(m[:3, 2])
                self.put(pre + "direction", nums(d))
                self.diags.add("approximated", f"{what}: written as a direction (a rotation about it does not "
                               "matter and is not kept)", None, "note", FMT)
                self.put(pre + "color", self.spectrum(light.irradiance, what, light.scale))
                if light.power is not None:
                    self.warn("approximated", f"{what}: a distant light's power is written as its colour")
            elif isinstance(light, L.EnvironmentLight):
                self.environment(pre, light, what)
            elif isinstance(light, L.SunLight):
                self.put(pre + "type", '"sun"')
                self.put(pre + "dir", nums(light.direction))
                self.put(pre + "turbidity", num(light.turbidity))
                self.put(pre + "relsize", num(light.size))
                self.put(pre + "gain", self.sun_gain(light, what))
            elif isinstance(light, L.SkyLight):
                self.put(pre + "type", '"sky2"')
                self.put(pre + "dir", nums(light.direction))
                self.put(pre + "turbidity", num(light.turbidity))
                self.put(pre + "groundalbedo", self.spectrum(light.albedo, what))
                # canonical units are Mitsuba 3's sunsky; sky2's are LUXCORE_SKY2_SCALE times more
                from ...assets.sky import LUXCORE_SKY2_SCALE
                self.put(pre + "gain", self.spectrum(light.params.get("luxcore:gain", 1.0), what,
                                                     light.scale / LUXCORE_SKY2_SCALE))
                if light.below_horizon == "black" and "luxcore:ground.color" not in light.params:
                    self.warn("approximated", f"{what}: a sky black below the horizon written as sky2, "
                              "which continues the horizon there")
                if "luxcore:ground.color" in light.params:
                    self.put(pre + "ground.enable", "1")
                    self.put(pre + "ground.color", self.spectrum(light.params["luxcore:ground.color"], what))
                    self.put(pre + "ground.autoscale", "1" if light.params.get("luxcore:ground.autoscale", True)
                             else "0")
                if light.model != "hosek-wilkie":
                    self.warn("approximated", f"{what}: a {light.model} sky written as LuxCore's sky2")
            elif isinstance(light, (L.GoniometricLight, L.ProjectionLight)):
                if not self.image_light(pre, light, what):
                    continue
            elif isinstance(light, L.UnknownLight) and light.source_format == "luxcore":
                self.put(pre + "type", quote(light.type))
                for k in sorted(light.params):
                    value = " ".join(light.params[k])
                    if k in ("file", "mapfile", "iesfile"):  # the reader resolved it (read.py)
                        value = quote(self.copy_file(value, "lights"))
                    self.put(pre + k, value)
                continue
            else:
                self.warn("dropped", f"{what}: {type(light).__name__} has no LuxCore equivalent")
                continue
            # an environment map's orientation (LuxCore's equirect frame is the
            # canonical one, FORMAT-FACTS); sun and sky take world directions
            if isinstance(light, L.EnvironmentLight) and (light.filename or light.image is not None) \
                    and not np.allclose(m, np.eye(4)):
                self.put(pre + "transformation", nums(m.T.reshape(-1)))
            # the volume light paths start in (slg/scene/parselights.cpp `volume`,
            # used by BIDIRCPU's light subpaths, bidircputhread.cpp); without it
            # they start in the world default volume, or none
            if light.medium and light.medium in self.scene.media:
                self.put(pre + "volume", quote(self.id("volume", light.medium)))

    def sun_gain(self, sun: L.SunLight, what: str) -> str:
        """LuxCore's sun is the Preetham sun (slg/lights/sunlight.cpp), rendering
        preetham_sun_irradiance x PREETHAM_NITS_PER_UNIT x gain (measured,
        assets/sky.py). Another model gets the per-channel gain that gives
        its own irradiance (the colour and the disk's profile differ)."""
        from ...assets import sky as SKY
        tint = sun.params.get("luxcore:gain", 1.0)
        if sun.model == "preetham":
            return self.spectrum(tint, what, sun.scale / SKY.PREETHAM_NITS_PER_UNIT)
        up = np.asarray(sun.up, np.float64) / np.linalg.norm(sun.up)
        d = np.asarray(sun.direction, np.float64) / np.linalg.norm(sun.direction)
        elevation = math.asin(max(-1.0, min(1.0, float(d @ up))))
        preetham = SKY.preetham_sun_irradiance(elevation, sun.turbidity) * SKY.PREETHAM_NITS_PER_UNIT
        try:
            wanted = SKY.hosek_wilkie_sun_irradiance(elevation, sun.turbidity) * sun.scale \
                if sun.model == "hosek-wilkie" else None
        except SceneError:  # the Hosek-Wilkie data is not installed (no mitsuba wheel)
            wanted = None
        if wanted is None or not np.all(preetham > 0):
            self.warn("approximated", f"{what}: a {sun.model} sun written as LuxCore's Preetham sun "
                      "with the canonical scale")
            return self.spectrum(tint, what, sun.scale / SKY.PREETHAM_NITS_PER_UNIT)
        gain = wanted / preetham
        self.warn("approximated", f"{what}: a Hosek-Wilkie sun written as LuxCore's Preetham sun of the same "
                  f"irradiance (gain {nums(gain)} per channel; the spectrum within a channel differs)")
        if tint != 1.0:
            self.warn("dropped", f"{what}: the coloured gain of the source sun is not written")
        return nums(gain)

    def image_light(self, pre: str, light, what: str) -> bool:
        """A goniometric light as LuxCore's mappoint, a projection light as
        its projection light: the inverses of the reader's `mappoint` and
        `projection` (their docstrings give the frames and the scale)."""
        from .read import _sphere_mean
        if not light.filename:
            self.warn("dropped", f"{what}: an image light without an image is not written")
            return False
        src = light.filename if os.path.isabs(light.filename) else os.path.join(self.scene.base_dir, light.filename)
        if not os.path.exists(src):
            self.warn("missing-file", f"{what}: image '{light.filename}' does not exist; not written")
            return False
        # LuxCore decodes every image with gamma 2.2 unless told: float files are linear
        gamma = 1.0 if os.path.splitext(src)[1].lower() in (".exr", ".hdr", ".pfm") else sem.LUXCORE_IMAGE_GAMMA
        m = np.asarray(light.transform, dtype=np.float64)
        if isinstance(light, L.GoniometricLight):
            swap_yz = np.array([[1.0, 0, 0, 0], [0, 0, 1, 0], [0, 1, 0, 0], [0, 0, 0, 1]])
            factor = 4.0 * math.pi * 4.0 * math.pi * _sphere_mean(src, gamma)
            self.put(pre + "type", '"mappoint"')
            self.put(pre + "color", self.spectrum(light.intensity, what, light.scale * factor))
            xf = m @ swap_yz
        else:
            # CoordinateSystem((0, 0, 1)) gives du = +y, dv = +x: F = that frame, its own inverse
            frame = np.array([[0.0, 1, 0, 0], [1, 0, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]])
            self.put(pre + "type", '"projection"')
            self.put(pre + "gain", self.spectrum(light.intensity, what, light.scale))
            self.put(pre + "fov", num(light.fov))
            self.put(pre + "target", "0 0 1")
            xf = m @ frame
        self.put(pre + "mapfile", quote(self.copy_file(light.filename, "textures")))
        self.put(pre + "gamma", num(gamma))
        self.put(pre + "transformation", nums(xf.T.reshape(-1)))
        if light.power is not None:
            self._power(pre, light)
        return True

    def _power(self, pre: str, light: L.Light) -> None:
        """A light's power: canonical (pbrt-v4) I = colour*P/k is LuxCore's
        without its division by Y(colour) (semantics.py)."""
        if light.power is not None:
            self.put(pre + "power", num(light.power))
            self.put(pre + "efficiency", "1")
            self.put(pre + "normalizebycolor", "0")

    def environment(self, pre: str, light: L.EnvironmentLight, what: str) -> None:
        if light.filename is None and light.image is not None:
            # an in-memory map (a baked sky, resampled rows): linear float, written as EXR
            from ...assets.envmap import equal_area_to_equirect
            from ...assets.images import write_image
            img = np.asarray(light.image, np.float32)
            if light.mapping == "equal-area":
                img = equal_area_to_equirect(img)
            rel = self.out.unique(f"textures/{_safe(light.image_name or light.name or 'environment')}.exr")
            write_image(self.out.path(rel), img)
            self.put(pre + "type", '"infinite"')
            self.put(pre + "file", quote(rel))
            self.put(pre + "gamma", "1")
            self.put(pre + "gain", self.spectrum(light.radiance, what, light.scale))
            return
        if light.filename is None:
            self.put(pre + "type", '"constantinfinite"')
            self.put(pre + "color", self.spectrum(light.radiance, what, light.scale))
            return
        self.put(pre + "type", '"infinite"')
        if light.mapping == "equal-area":
            from ...assets.envmap import equal_area_to_equirect
            from ...assets.images import read_image, write_image
            src = light.filename if os.path.isabs(light.filename) else os.path.join(self.scene.base_dir,
                                                                                   light.filename)
            img = equal_area_to_equirect(read_image(src))
            rel = self.out.unique(f"textures/{os.path.splitext(os.path.basename(light.filename))[0]}-equirect.exr")
            write_image(self.out.path(rel), img)
            self.diags.add("asset", f"{what}: equal-area map resampled to equirect for LuxCore", None, "note", FMT)
            self.put(pre + "file", quote(rel))
            gamma = 1.0
        else:
            self.put(pre + "file", quote(self.copy_file(light.filename, "textures")))
            gamma, exact = sem.gamma_of_encoding(light.encoding)
            if not exact:
                self.warn("approximated", f"{what}: sRGB environment map written with gamma 2.2")
        # LuxCore's infinite gamma defaults to 2.2 even for EXR: always write it (FORMAT-FACTS)
        self.put(pre + "gamma", num(gamma))
        self.put(pre + "gain", self.spectrum(light.radiance, what, light.scale))

    # ---------------------------------------------------------------- all
    def run(self) -> None:
        self.lines_before: list[str] = []
        self.object_lines: list[str] = []
        self.camera()
        self.media()
        self.textures()
        self.materials()
        self.shapes()
        self.lights()
        if not self.scene.lights and not any(s.emission for s in self.scene.all_shapes()):
            self.diags.add("unsupported", "the scene has no light; LuxCore will refuse to render it",
                           None, "warning", FMT)
        scn = "# written by sceneport\n" + "\n".join(self.lines_before + self.lines + self.object_lines) + "\n"
        self.out.write_text(self.stem + ".scn", scn)
        self.out.write_text(self.main_name, self.cfg())




def _scaled(v, s):
    if not isinstance(s, (int, float)) or s == 1.0:
        return v
    if isinstance(v, (int, float)):
        return v * s
    if isinstance(v, RGB):
        return v.scaled(s)
    return v


def _moving(start, end):
    """`end` when a transform moves (start != end), else None."""
    if end is None or np.array_equal(np.asarray(start), np.asarray(end)):
        return None
    return np.asarray(end)


def _is_zero(v) -> bool:
    return (isinstance(v, (int, float)) and v == 0) or (isinstance(v, RGB) and v == RGB(0, 0, 0))


def _safe(name: str) -> str:
    """A name LuxCore accepts as one property-name component and as a
    texture reference: ASCII letters, digits, '_' and '-' ('.' splits the
    property key, luxrays/utils/properties.cpp; LuxCore's own scenes use
    '-', e.g. the corpus cornell-glass; measured with pyluxcore 2.11: a
    texture named "7" is still found by name, not read as a constant)."""
    return "".join(c if (c.isascii() and c.isalnum()) or c in "_-" else "_" for c in name or "")


def tessellate_sphere(radius: float, n_theta: int = 48, n_phi: int = 96) -> S.MeshData:
    """A UV sphere with outward normals and pbrt's (u, v) = (phi/2pi, theta/pi from -z)."""
    th = np.linspace(0, math.pi, n_theta + 1)
    ph = np.linspace(0, 2 * math.pi, n_phi + 1)
    T_, P_ = np.meshgrid(th, ph, indexing="ij")
    nrm = np.stack([np.sin(T_) * np.cos(P_), np.sin(T_) * np.sin(P_), np.cos(T_)], -1).reshape(-1, 3)
    uv = np.stack([P_ / (2 * math.pi), 1 - T_ / math.pi], -1).reshape(-1, 2)
    w = n_phi + 1
    i, j = np.meshgrid(np.arange(n_theta), np.arange(n_phi), indexing="ij")
    a, b = i * w + j, i * w + j + 1
    c, d = a + w, b + w
    # per quad (row-major) the triangles (a, c, b) and (b, c, d); none of
    # the first kind in the top row or of the second in the bottom row (poles)
    tris = np.stack([np.stack([a, c, b], -1), np.stack([b, c, d], -1)], 2)  # (n_theta, n_phi, 2, 3)
    keep = np.ones((n_theta, n_phi, 2), bool)
    keep[0, :, 0] = False
    keep[n_theta - 1, :, 1] = False
    return S.MeshData(nrm * radius, tris[keep], nrm, uv)


def tessellate_disk(radius: float, inner: float, height: float, n: int = 96) -> S.MeshData:
    ph = np.linspace(0, 2 * math.pi, n + 1)
    outer = np.stack([radius * np.cos(ph), radius * np.sin(ph), np.full_like(ph, height)], -1)
    inn = np.stack([inner * np.cos(ph), inner * np.sin(ph), np.full_like(ph, height)], -1)
    pos = np.concatenate([outer, inn])
    idx = []
    for j in range(n):
        a, b, c, d = j, j + 1, n + 1 + j, n + 2 + j
        idx += [(a, b, d), (a, d, c)]  # counter-clockwise seen from +z: normal +z
    nrm = np.tile([0.0, 0.0, 1.0], (len(pos), 1))
    return S.MeshData(pos, np.array(idx), nrm, None)


def tessellate_cylinder(radius: float, z_min: float, z_max: float, phi_max: float = 360.0,
                        n_full: int = 96) -> S.MeshData:
    """pbrt's open cylinder (shapes/cylinder.cpp): phi from 0 to phi_max
    (degrees), z from z_min to z_max, uv = (phi/phi_max, (z - z_min)/(z_max - z_min)),
    normals outward; triangles wound so that the geometric normal is outward
    too (dpdu x dpdv). Exact along z; `n_full` segments for a full turn."""
    z0, z1 = min(z_min, z_max), max(z_min, z_max)
    n = max(4, int(math.ceil(n_full * min(abs(phi_max), 360.0) / 360.0)))
    ph = np.linspace(0.0, math.radians(min(abs(phi_max), 360.0)), n + 1)
    ring = np.stack([np.cos(ph), np.sin(ph), np.zeros_like(ph)], -1)
    pos = np.concatenate([ring * [radius, radius, 0] + [0, 0, z0], ring * [radius, radius, 0] + [0, 0, z1]])
    nrm = np.concatenate([ring, ring])
    u = np.linspace(0.0, 1.0, n + 1)
    uv = np.concatenate([np.stack([u, np.zeros_like(u)], -1), np.stack([u, np.ones_like(u)], -1)])
    j = np.arange(n)
    a, b, c, d = j, j + 1, n + 1 + j, n + 2 + j  # (phi, z0) (phi+, z0) (phi, z1) (phi+, z1)
    idx = np.concatenate([np.stack([a, b, c], -1), np.stack([b, d, c], -1)])
    return S.MeshData(pos, idx, nrm, uv)


def write(scene: Scene, out: Output, diagnostics: Diagnostics, main_name: str = "scene.cfg") -> str:
    if not main_name.endswith(".cfg"):
        main_name = os.path.splitext(main_name)[0] + ".cfg"
    from ...passes.envmap import center_rows
    from ...passes.sky import bake_sky_lights
    # LuxCore reads equirect rows at their centres, like pbrt (passes/envmap.py)
    scene = center_rows(scene, diagnostics, target="luxcore")
    # pyluxcore 2.11 has sky2 (Hosek-Wilkie) and sun (Preetham) but no Preetham
    # sky (slg/scene/parselights.cpp): that one is baked into an infinite light
    scene = bake_sky_lights(scene, diagnostics, target="luxcore", models=("preetham",), kinds=(L.SkyLight,))
    # LuxCore's sun and sky2 take the sun's elevation from world +z (slg/lights/
    # sunlight.cpp, sky2light.cpp: SphericalTheta of the world direction): about
    # another up axis (Mitsuba's and Tungsten's +y) the sun renders black and
    # the sky wrong (measured: Bitterli classroom 20x too dark), so they are baked
    tilted = [x for x in scene.lights if isinstance(x, (L.SunLight, L.SkyLight))
              and not np.allclose(np.asarray(x.up, dtype=float), (0.0, 0.0, 1.0))]
    if tilted:
        diagnostics.add("approximated", f"sun/sky about up {tuple(tilted[0].up)}: LuxCore's sun and sky "
                        "are about +z; baked into an environment map and a distant light", None, "warning", FMT)
        scene = bake_sky_lights(scene, diagnostics, target="luxcore")
    _Writer(scene, out, diagnostics, main_name).run()
    return main_name
