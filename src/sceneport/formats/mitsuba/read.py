"""Mitsuba 0.x and 2.x/3.x reader: the plugin tree of xml.py lowered to the
canonical Scene.

Semantics come from the renderers' sources (mitsuba3 src/<family>/<plugin>.cpp;
0.6 src/<family>/<plugin>.cpp where it differs) and ../shared/docs/FORMAT-FACTS.md.
Each plugin's file version decides its defaults (0.6 conductor copper, 3 mirror).
"""

from __future__ import annotations

import math
import os
import re

import numpy as np

from ...diagnostics import Diagnostics, SceneError, SourceLoc
from ...scene import camera as cam
from ...scene import lights as L
from ...scene import materials as M
from ...scene import media as MD
from ...scene import shapes as S
from ...scene import textures as T
from ...scene.scene import Scene
from ...scene.spectra import RGB, Blackbody, NamedSpectrum, SampledSpectrum, sampled_luminance
from . import xml as X
from ...assets.volgrid import read_vol
from .sky import SKY06_TO_CANONICAL, SUN06_TO_CANONICAL
from .bsdfs import BsdfLowering, scaled
from .presets import KNOWN

# The camera mirror: Mitsuba's camera +x is image left, the canonical one image
# right (FORMAT-FACTS "Camera"; mitsuba3 render/sensor.h scales x by -0.5).
MIRROR_X = np.diag([-1.0, 1.0, 1.0, 1.0])
# Mitsuba envmap light space (+y up, u = atan2(x, -z)) to the canonical (pbrt)
# one: canonical T = M @ A.T (FORMAT-FACTS "Environment maps", verified by rendering).
ENV_A = np.array([[0.0, 0.0, -1.0, 0.0], [1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]])
D65 = NamedSpectrum("stdillum-D65")
EIGHT_BIT = (".png", ".jpg", ".jpeg", ".bmp", ".tga", ".ppm")


class _Reader(BsdfLowering):
    def __init__(self, path: str, diags: Diagnostics, defines: dict[str, str] | None):
        self.path = path
        self.diags = diags
        self.defines = defines
        self.scene = Scene()
        self.mat_cache: dict[int, str] = {}
        self.tex_cache: dict[int, str] = {}
        self.med_cache: dict[int, str] = {}
        self.group_names: dict[int, str] = {}
        self.mask_alpha: dict[str, object] = {}  # material name -> opacity, for shapes using a mask bsdf
        self.seen: dict[int, X.Plugin] = {}  # every plugin lowered, in order, for the unused report
        self.counter = 0
        self.fmt = "mitsuba-3"

    # ------------------------------------------------------------------ helpers

    def warn(self, code, message, loc, severity="warning"):
        self.diags.add(code, message, loc, severity, (self.fmt,))

    def find(self, name: str, loc: SourceLoc) -> str | None:
        folders = [os.path.dirname(loc.file)] + self.doc.search_paths + [self.doc.main_dir]
        return X._find(name, folders)

    def resolve(self, name: str, loc: SourceLoc) -> str:
        full = self.find(name, loc)
        if full is None:
            raise SceneError(f"file not found: '{name}'", loc)
        return full

    def fresh(self, stem: str) -> str:
        self.counter += 1
        return f"{stem}-{self.counter}"

    def visit(self, p: X.Plugin):
        self.seen.setdefault(id(p), p)

    def keep_all(self, p: X.Plugin) -> dict:
        """Every property of a plugin the model keeps as unknown, in Mitsuba's vocabulary."""
        params = {}
        for name, pr in p.props.items():
            pr.used = True
            v = pr.value
            if pr.kind == "plugin":
                v = f"<{v.tag} {v.type}>"
            elif pr.kind == "spectrum":
                v = v[0]
            elif isinstance(v, np.ndarray):
                v = v.tolist()
            params[f"{pr.kind} {name}"] = v
        for i in range(len(p.children)):
            p.child_used[i] = True
        return params

    def check_known(self, p: X.Plugin):
        if p.type not in KNOWN.get(p.tag, ()):
            raise SceneError(f"unknown {p.tag} plugin '{p.type}'", p.loc)

    def unknown(self, p: X.Plugin, what: str):
        self.warn("unknown-type", f"{p.tag} '{p.type}' has no canonical meaning; kept as unknown ({what})", p.loc)
        return self.keep_all(p)

    # ------------------------------------------------------------------ values

    def spectrum_of(self, p: X.Plugin, name: str, default, light=False):
        """(value, factor): a float, RGB or spectrum, and a scale to apply
        (a 0.x <blackbody scale>, or a <spectrum type> plugin's scale)."""
        pr = p.get(name)
        if pr is None:
            return default, 1.0
        if pr.kind in ("float", "integer"):
            return float(pr.value), 1.0
        if pr.kind == "rgb":
            return pr.value, 1.0
        if pr.kind == "spectrum":
            return pr.value
        if pr.kind == "plugin" and pr.value.tag == "spectrum":
            return self.spectrum_plugin(pr.value)
        raise SceneError(f"{p.tag} '{p.type}': property '{pr.written}' must be a colour or spectrum, "
                         f"found <{pr.kind}>", pr.loc)

    def spectrum_plugin(self, s: X.Plugin):
        self.visit(s)
        self.check_known(s)
        if s.type == "blackbody":
            return Blackbody(s.float("temperature", 6504.0), "none"), s.float("scale", 1.0)
        if s.type == "d65":
            return NamedSpectrum("stdillum-D65"), s.float("scale", 1.0)
        if s.type == "uniform":
            return s.float("value", 1.0), 1.0
        if s.type == "srgb":
            c = s.get("color", ("rgb",))
            s.bool("unbounded", False)  # mitsuba3 src/spectra/srgb.cpp: lifts the [0, 1] check only
            return (c.value if c else RGB(1, 1, 1)), 1.0
        if s.type == "irregular":
            lam = X._floats(s.string("wavelengths", ""), X.Element("spectrum", {}, s.loc), "wavelengths")
            val = X._floats(s.string("values", ""), X.Element("spectrum", {}, s.loc), "values")
            return SampledSpectrum(tuple(lam), tuple(val)), 1.0
        if s.type == "regular":
            lo, hi = s.float("wavelength_min", 360.0), s.float("wavelength_max", 830.0)
            val = X._floats(s.string("values", ""), X.Element("spectrum", {}, s.loc), "values")
            lam = np.linspace(lo, hi, len(val)).tolist()
            return SampledSpectrum(tuple(lam), tuple(val)), 1.0
        self.warn("approximated", f"spectrum '{s.type}' is read as 1", s.loc)
        self.keep_all(s)
        return 1.0, 1.0

    def value(self, p: X.Plugin, name: str, default, kind="spectrum", owner=""):
        """A material/texture parameter: a value, or a TextureRef."""
        pr = p.props.get(name)
        if pr is not None and pr.kind == "plugin" and pr.value.tag == "texture":
            pr.used = True
            return T.TextureRef(self.texture(pr.value, kind, f"{owner or p.id or p.type}.{name}"))
        if pr is not None and pr.kind == "plugin" and pr.value.tag == "volume":
            pr.used = True
            v = pr.value
            self.visit(v)
            if v.type in ("constvolume", "const"):
                return self.value(v, "value", 1.0, kind)
            self.keep_all(v)
            self.warn("approximated", f"a '{v.type}' volume as a surface value is read as {default}", pr.loc)
            return default
        v, factor = self.spectrum_of(p, name, default)
        if factor != 1.0:
            v = scaled(v, factor)
            if v is None:
                self.warn("approximated", f"'{name}': a scaled spectrum is kept without its scale {factor}", pr.loc)
                v, _ = self.spectrum_of(p, name, default)
        if kind == "float" and isinstance(v, RGB):
            if not (v.r == v.g == v.b):
                self.warn("approximated", f"'{name}': a colour where a float is expected; its mean is used", pr.loc)
            v = (v.r + v.g + v.b) / 3
        return v

    # --------------------------------------------------------------- textures

    def texture(self, t: X.Plugin, kind: str, hint: str) -> str:
        key = id(t)
        if key in self.tex_cache:
            return self.tex_cache[key]
        self.visit(t)
        self.check_known(t)
        name = t.id or hint
        while name in self.scene.textures:
            name = self.fresh(hint)
        self.tex_cache[key] = name
        if t.type == "bitmap":
            fn = t.string("filename")
            if fn is None:
                raise SceneError("texture 'bitmap' needs <string name=\"filename\">", t.loc)
            full = self.find(fn, t.props["filename"].loc)
            if full is None:
                self.warn("missing-file", f"image texture file not found: '{fn}'", t.props["filename"].loc)
            else:
                self.scene.source_files.append(full)
                fn = full
            ext = os.path.splitext(fn)[1].lower()
            # mitsuba3 bitmap.cpp: 8-bit images are sRGB-decoded unless `raw`;
            # 0.6 bitmap.cpp: `gamma` overrides (0 or absent: from the file).
            raw = t.bool("raw", False)
            encoding = "srgb" if ext in EIGHT_BIT and not raw else "linear"
            gamma = t.float("gamma")
            if gamma is not None and gamma not in (0.0,):
                encoding = "srgb" if gamma == -1 else f"gamma {gamma:g}"
            # mitsuba3 bitmap.cpp: bilinear; 0.6 bitmap.cpp: ewa, max anisotropy 20.
            filt = t.string("filter_type", "ewa" if t.v06 else "bilinear").lower()
            filt = {"nearest": "point", "bilinear": "bilinear", "ewa": "ewa", "trilinear": "trilinear"}.get(filt, filt)
            wrap = t.string("wrap_mode", "repeat").lower()
            for extra in ("wrap_mode_u", "wrap_mode_v"):
                if t.has(extra):
                    wrap = t.string(extra).lower()
            wrap = {"repeat": "repeat", "clamp": "clamp", "mirror": "repeat", "zero": "black", "one": "clamp"}.get(wrap, wrap)
            if wrap == "repeat" and t.props.get("wrap_mode") and t.props["wrap_mode"].value.lower() == "mirror":
                self.warn("approximated", "wrap mode 'mirror' read as repeat", t.props["wrap_mode"].loc)
            aniso = t.float("max_anisotropy", 20.0 if t.v06 else 8.0)
            for option in ("accel", "cache", "format"):  # acceleration and file-cache choices, not appearance
                if t.has(option):
                    t.get(option)
            channel = None
            if t.has("channel"):  # 0.6 bitmap.cpp: one channel of the image as a float texture
                ch = t.string("channel").lower()
                channel = {"r": "red", "g": "green", "b": "blue", "a": "alpha"}.get(ch)
                if channel is None:
                    self.warn("dropped", f"bitmap channel '{ch}' is not kept; the texture's mean is used",
                              t.props["channel"].loc)
            tex = T.ImageTexture(name, kind, filename=fn, encoding=encoding, mapping=self.uv_mapping(t, False),
                                 filter=filt, wrap=wrap, max_anisotropy=aniso, channel=channel)
        elif t.type == "checkerboard":
            a = self.value(t, "color0", 0.4, kind, name)
            b = self.value(t, "color1", 0.2, kind, name)
            tex = T.CheckerboardTexture(name, kind, tex1=a, tex2=b, mapping=self.uv_mapping(t, True))
        elif t.type == "scale":  # 0.6 scale texture: `scale` times a nested texture
            inner = [c for c in t.child_plugins("texture")]
            sub = self.value(t, "texture", 1.0, kind, name) if t.has("texture") else (
                T.TextureRef(self.texture(inner[0], kind, name + ".texture")) if inner else 1.0)
            tex = T.ScaleTexture(name, kind, tex=sub, scale=t.float("scale", 1.0))
        else:
            tex = T.ProceduralTexture(name, kind, type=t.type, source_format=self.fmt,
                                      params=self.unknown(t, "procedural texture"))
        self.scene.textures[name] = tex
        return name

    def uv_mapping(self, t: X.Plugin, checker: bool) -> T.UVMapping:
        """Mitsuba's uv transform to the canonical one. Mitsuba's uv has v = 0 at
        the image top (mitsuba3 bitmap.cpp), the canonical one at the bottom, so
        v_mitsuba = 1 - v_canonical on both sides of the transform."""
        su = sv = 1.0
        du = dv = 0.0
        m = t.transform("to_uv")
        if m is not None:
            a = np.asarray(m)
            if abs(a[0, 1]) > 1e-12 or abs(a[1, 0]) > 1e-12:
                self.warn("approximated", "a rotated or sheared to_uv is kept as its scale and offset",
                          t.props["to_uv"].loc)
            # Mitsuba 3 reads a 2D transform from the 4x4 one's rows and columns
            # 0, 1, 3, and a 9-value <matrix> as the upper-left 3x3 of a 4x4
            # (measured with Mitsuba 3.9: mi.traverse(bitmap)["to_uv"] of
            # <matrix value="2 0 0.25 0 3 0.5 0 0 1"/> is diag(2, 3, 1)), so a
            # translation written in the third column of a 3x3 does not move uv.
            if abs(a[0, 2]) > 1e-12 or abs(a[1, 2]) > 1e-12:
                self.warn("dropped", "to_uv: the third column of this matrix (a 2D translation in a 3x3 <matrix>?) "
                          "is ignored, as Mitsuba 3 ignores it; write <translate> for a uv offset",
                          t.props["to_uv"].loc)
            su, sv, du, dv = a[0, 0], a[1, 1], a[0, 3], a[1, 3]
        # 0.6 texture.cpp: uv' = uv * (uscale, vscale) + (uoffset, voffset).
        su, sv = t.float("uscale", su), t.float("vscale", sv)
        du, dv = t.float("uoffset", du), t.float("voffset", dv)
        if checker:
            # mitsuba3 checkerboard.cpp: color0 where frac(u) > .5 == frac(v) > .5,
            # cells of 1/2; pbrt's checkerboard: tex1 where floor(s) + floor(t) is even.
            # s = 2u', t = 1 - 2v' keeps color0 as tex1 (see the tests).
            return T.UVMapping("uv", su=2 * su, sv=2 * sv, du=2 * du, dv=1 - 2 * sv - 2 * dv)
        return T.UVMapping("uv", su=su, sv=sv, du=du, dv=1 - sv - dv)

    # ------------------------------------------------------------------- media

    def medium(self, m: X.Plugin) -> str:
        key = id(m)
        if key in self.med_cache:
            return self.med_cache[key]
        self.visit(m)
        self.check_known(m)
        name = m.id or self.fresh(f"medium-{m.type}")
        self.med_cache[key] = name
        g = 0.0
        phases = m.child_plugins("phase") + [pr.value for nm, pr in sorted(m.props.items())
                                             if pr.kind == "plugin" and pr.value.tag == "phase" and m.get(nm)]
        for ph in phases:
            self.visit(ph)
            self.check_known(ph)
            if ph.type == "hg":
                g = ph.float("g", 0.8)  # mitsuba3 hg.cpp and 0.6 hg.cpp: g = 0.8
            elif ph.type != "isotropic":
                self.unknown(ph, "phase function; read as isotropic")
        scale = m.float("scale", 1.0)
        grids: list[X.Plugin] = []
        coeff = lambda n, d: self._medium_coefficient(m, n, d, grids)  # noqa: E731
        if m.has("material"):
            # 0.6 medium/materials.h: a named preset (Jensen et al.'s table, as pbrt's),
            # its coefficients times 100 (Mitsuba's units), times `scale`.
            preset = m.string("material")
            cls = MD.HomogeneousMedium if m.type == "homogeneous" else MD.GridMedium
            med = cls(name=name, g=g, scale=scale * 100.0, preset=preset)
        else:
            if m.has("sigma_a") or m.has("sigma_s"):  # 0.6 sigmaA/sigmaS
                sa, ss = coeff("sigma_a", 1.0), coeff("sigma_s", 1.0)
            else:
                # mitsuba3 homogeneous.cpp/heterogeneous.cpp: sigma_t 1, albedo 0.75;
                # sigma_s = albedo sigma_t, sigma_a = sigma_t - sigma_s.
                density = coeff("density", 1.0) if m.v06 else 1.0  # 0.6 heterogeneous.cpp
                st = _mul(coeff("sigma_t", 1.0), density)
                ss = _mul(coeff("albedo", 0.75), st)
                sa = _sub(st, ss)
            if m.type == "homogeneous" or not grids:  # a heterogeneous medium of constant volumes is homogeneous
                med = MD.HomogeneousMedium(name=name, sigma_a=sa, sigma_s=ss, scale=scale, g=g)
            else:
                med = MD.GridMedium(name=name, sigma_a=sa, sigma_s=ss, scale=scale, g=g,
                                    filename=grids[0].props["filename"].value if grids else None)
        if len(grids) > 1:
            self.warn("approximated", f"medium '{name}': only the first grid ({grids[0].props['filename'].value}) is "
                      "kept as the density; the other grids are read as 1", grids[1].loc)
        if grids:
            med.transform = grids[0].transform("to_world", np.eye(4))
            if isinstance(med, MD.GridMedium):
                self._grid_density(med, grids[0], m.v06)
        for option in ("has_spectral_extinction", "sample_emitters", "method", "step_size"):
            if m.has(option):
                m.get(option)  # sampling and integration choices; the medium is the same
        self.scene.media[name] = med
        return name

    def _medium_coefficient(self, m: X.Plugin, name: str, default, grids: list):
        """A medium coefficient: a value, a constvolume, or a gridvolume (then
        1, and the grid becomes the medium's density)."""
        pr = m.props.get(name)
        if pr is None or pr.kind != "plugin":
            v = self.value(m, name, default)
            if isinstance(v, T.TextureRef):
                raise SceneError(f"medium '{m.type}': '{name}' cannot be a texture", pr.loc)
            return v
        pr.used = True
        vol = pr.value
        self.visit(vol)
        self.check_known(vol)
        if vol.type in ("constvolume", "const"):
            return self.value(vol, "value", 1.0)
        fn = vol.string("filename")
        if fn is None:
            self.keep_all(vol)
            self.warn("approximated", f"a '{vol.type}' volume without a file is read as 1", vol.loc)
            return 1.0
        full = self.find(fn, vol.props["filename"].loc)
        if full is None:
            self.warn("missing-file", f"volume file not found: '{fn}'", vol.props["filename"].loc)
        else:
            vol.props["filename"].value = full
            self.scene.source_files.append(full)
        for option in ("raw", "send_data", "accel", "max_value"):
            if vol.has(option):
                vol.get(option)  # loading and sampling choices; the values are the same
        if name == "albedo":
            return self._grid_mean(m, vol, full)
        grids.append(vol)
        return 1.0

    def _grid_mean(self, m: X.Plugin, vol: X.Plugin, full: str | None):
        """An albedo grid, which the model cannot hold (its albedo is one
        colour): its mean, said so."""
        self.keep_all(vol)
        if full is None:
            return 0.75
        try:
            grid = read_vol(full).data
        except SceneError as e:
            self.warn("unsupported", f"medium '{m.type}': the albedo grid cannot be read ({e.message}); "
                      "read as 0.75", vol.loc)
            return 0.75
        mean = [float(v) for v in np.mean(grid.reshape(-1, grid.shape[3]), axis=0)]
        self.warn("approximated", f"medium '{m.type}': the albedo grid '{os.path.basename(full)}' is read as its "
                  f"mean {[round(v, 4) for v in mean]}", vol.loc)
        return RGB(*mean[:3]) if len(mean) >= 3 else mean[0]

    def _grid_density(self, med: MD.GridMedium, vol: X.Plugin, v06: bool) -> None:
        """Load the density of `med` from its gridvolume `vol` and place its box.

        Mitsuba 3 (src/volumes/grid.cpp): the grid spans the unit cube of the
        volume's space, or the file's bounding box with `use_grid_bbox`; then
        `to_world`. Lookups are cell-centred (drjit Texture3f) and clamp at the
        border (`wrap_mode` clamp), like pbrt's SampledGrid.
        Mitsuba 0.6 (src/volume/gridvolume.cpp): the file's bbox (or the `min`
        and `max` properties) then `toWorld`; sample i sits at
        min + i (max - min) / (res - 1), on the box's corners, so the canonical
        cell-centred box is half a cell larger on every side."""
        if med.filename is None or not os.path.exists(med.filename):
            return
        try:
            grid = read_vol(med.filename)
        except SceneError as e:  # kept by name: a writer that needs the values says it cannot have them
            self.warn("unsupported", f"medium '{med.name}': the grid file cannot be read ({e.message}); "
                      "only its name is kept", vol.props["filename"].loc)
            return
        data = grid.data
        if grid.channels > 1:
            self.warn("approximated", f"medium '{med.name}': the {grid.channels}-channel extinction grid is read "
                      "as the mean of its channels", vol.loc)
            data = np.mean(data, axis=3, dtype=np.float32)
        else:
            data = data[..., 0]
        med.density = data
        res = np.array(data.shape[::-1], dtype=np.float64)  # x, y, z
        lo, hi = np.array(grid.bbox_min, dtype=np.float64), np.array(grid.bbox_max, dtype=np.float64)
        if v06:
            if vol.has("min") and vol.has("max"):
                lo, hi = np.asarray(vol.point("min"), dtype=np.float64), np.asarray(vol.point("max"), dtype=np.float64)
            half = np.where(res > 1, (hi - lo) / np.maximum(res - 1, 1), 0.0) / 2
            lo, hi = lo - half, hi + half
        elif not vol.bool("use_grid_bbox", False):
            lo, hi = np.zeros(3), np.ones(3)
        med.p0, med.p1 = tuple(float(v) for v in lo), tuple(float(v) for v in hi)
        if vol.string("filter_type", "trilinear") == "nearest":
            self.warn("approximated", f"medium '{med.name}': nearest-neighbour grid lookups are read as "
                      "trilinear", vol.props["filter_type"].loc)
        wrap = vol.string("wrap_mode", "clamp")
        if wrap != "clamp":
            self.warn("approximated", f"medium '{med.name}': wrap_mode '{wrap}' is read as clamp",
                      vol.props["wrap_mode"].loc)

    # ----------------------------------------------------------------- emitters

    def emission(self, e: X.Plugin, name: str):
        # 0.6 point, directional, constant and area lights default to D65
        # (Spectrum::getD65(), luminance 1: the canonical light convention for a
        # named spectrum); Mitsuba 3's and 0.6 spot's to 1. Only Mitsuba 3's
        # projector (and the envmaps and skies, read elsewhere) have a `scale`.
        default = D65 if e.v06 and e.type in ("point", "directional", "constant", "area") else 1.0
        v, f = self.spectrum_of(e, name, default, light=True)
        if isinstance(v, SampledSpectrum):
            # Mitsuba takes an emitter's spectrum as absolute radiance (mitsuba3
            # src/emitters/area.cpp evaluates it as given); the model's light
            # spectra are luminance-normalised with the magnitude in `scale`
            # (scene/lights.py, pbrt-v4's convention).
            f *= sampled_luminance(v)
        if e.type == "projector":
            f *= e.float("scale", 1.0)
        return v, f

    def emitter(self, e: X.Plugin):
        self.visit(e)
        self.check_known(e)
        t = e.type
        m = e.transform("to_world", np.eye(4))
        if e.has("sampling_weight"):
            e.get("sampling_weight")
            self.warn("dropped", "sampling_weight (a light-selection hint) is not kept", e.props["sampling_weight"].loc,
                      "note")
        medium = self.medium(e.get("medium", ("plugin",)).value) if e.has("medium") else None
        for md in e.child_plugins("medium"):  # 0.6 emitter.cpp addChild: the medium it sits in
            medium = self.medium(md)
        if t == "point":
            i, s = self.emission(e, "intensity")
            pos = e.point("position")
            if pos is not None:
                m = m @ _translate(pos)
            return L.PointLight(transform=m, intensity=i, scale=s, medium=medium)
        if t == "spot":
            i, s = self.emission(e, "intensity")
            cutoff = e.float("cutoff_angle", 20.0)
            beam = e.float("beam_width", cutoff * 3 / 4)  # mitsuba3 spot.cpp; 0.6 spot.cpp the same
            if e.has("texture"):
                profile = self.spot_profile(e, cutoff)
                if profile is not None:
                    return L.SpotLight(transform=m, intensity=i, scale=s, cone_angle=cutoff, cone_delta=profile[1],
                                       falloff=profile[0], medium=medium)
            return L.SpotLight(transform=m, intensity=i, scale=s, cone_angle=cutoff, cone_delta=cutoff - beam,
                               falloff="linear", medium=medium)
        if t == "directional":
            i, s = self.emission(e, "irradiance")
            d = e.point("direction")
            if d is not None:
                # mitsuba3 directional.cpp: to_world = look_at(0, direction, up): light travels along +z.
                m = m @ _frame_z(d)
            return L.DistantLight(transform=m, irradiance=i, scale=s, medium=medium)
        if t == "constant":
            i, s = self.emission(e, "radiance")
            return L.EnvironmentLight(transform=m, radiance=i, scale=s)
        if t == "envmap":
            fn = e.string("filename")
            if fn is None:
                raise SceneError("emitter 'envmap' needs <string name=\"filename\">", e.loc)
            floc = e.props["filename"].loc
            full = self.find(fn, floc)
            if full is None:
                self.warn("missing-file", f"environment map not found: '{fn}'", floc)
            else:
                self.scene.source_files.append(full)
            scale = e.float("scale", 1.0)
            if e.has("gamma"):
                e.get("gamma")
            if e.has("mis_compensation"):
                e.get("mis_compensation")
            if e.has("cache"):
                e.get("cache")
            enc = "srgb" if os.path.splitext(fn)[1].lower() in EIGHT_BIT else "linear"
            # mitsuba3 src/emitters/envmap.cpp eval_spectrum: row j at theta = pi j/(h-1) (assets/envmap.py);
            # 0.6's placement is not measured and taken as pbrt's.
            return L.EnvironmentLight(transform=m @ ENV_A.T, filename=full or fn, mapping="equirect", encoding=enc,
                                      scale=scale, rows="centers" if e.v06 else "poles")
        if t in ("sun", "sky", "sunsky"):
            return self.sky(e, m)
        if t == "projector":
            return self.projector(e, m)
        return L.UnknownLight(transform=m, type=t, source_format=self.fmt, params=self.unknown(e, "emitter"))

    def spot_profile(self, e: X.Plugin, cutoff: float) -> tuple[str, float] | None:
        """(falloff, cone_delta) of a spot whose `texture` is a radial
        profile as sceneport writes it (passes/spot_profile.py: a linear
        bitmap, beam_width = cutoff_angle); None, with a diagnostic, for any
        other texture (the model's spot has no projected image)."""
        from ...passes.spot_profile import recognise
        pr = e.props["texture"]
        e.get("texture")
        tex = pr.value if pr.kind == "plugin" else None
        if tex is not None:
            self.visit(tex)
        fn = tex.string("filename") if tex is not None and tex.type == "bitmap" else None
        beam = e.float("beam_width", cutoff * 3 / 4)
        if fn is not None and beam == cutoff:
            full = self.find(fn, tex.props["filename"].loc)
            if full is not None and os.path.splitext(full)[1].lower() not in EIGHT_BIT:
                found = recognise(_projector_image(full, tex.props["filename"].loc), cutoff)
                if found is not None:
                    for name in ("wrap_mode", "filter_type", "raw"):  # a profile is smooth and black at the edge
                        if tex.has(name):
                            tex.get(name)
                    return found
        self.warn("dropped", "spot light texture is not kept (only a radial falloff profile is read)", pr.loc)
        return None

    def projector(self, e: X.Plugin, m) -> L.ProjectionLight:
        """mitsuba3 src/emitters/projector.cpp as the model's projection light
        (pbrt's definition): the irradiance image un-baked, flipped and over
        cos^3 (passes/projector.py); the camera mirror in the transform."""
        from ...passes.projector import pbrt_image
        from ...scene.spectra import srgb_to_linear
        pr = e.props.get("irradiance")
        if pr is not None and pr.kind == "plugin" and pr.value.tag == "texture":
            pr.used = True
            bmp = pr.value
            self.visit(bmp)
            if bmp.type != "bitmap":
                raise SceneError(f"projector: an irradiance texture '{bmp.type}' is not supported (bitmap only)",
                                 bmp.loc)
            fn = bmp.string("filename")
            if fn is None:
                raise SceneError("projector: the irradiance bitmap has no filename", bmp.loc)
            full = self.resolve(fn, bmp.props["filename"].loc)
            img = _projector_image(full, bmp.props["filename"].loc)
            eight_bit = os.path.splitext(full)[1].lower() in EIGHT_BIT
            if eight_bit and not bmp.bool("raw", False):
                img = np.vectorize(srgb_to_linear)(img)  # mitsuba3 bitmap.cpp: sRGB unless raw
            for name in ("filter_type", "wrap_mode"):
                if bmp.has(name):
                    self.warn("approximated", f"projector bitmap '{name}' is not kept", bmp.props[name].loc)
                    bmp.get(name)
            intensity, scale = 1.0, e.float("scale", 1.0)
        elif e.has("filename"):
            # not a Mitsuba 3 property (mitsuba3 rejects it as unreferenced); older
            # sceneport output wrote one: read as an irradiance bitmap, and say so
            fp = e.props["filename"]
            self.warn("approximated", "projector 'filename' is not a Mitsuba 3 property (Mitsuba rejects it); "
                      "read as the irradiance bitmap", fp.loc)
            full = self.resolve(e.string("filename"), fp.loc)
            img = _projector_image(full, fp.loc)
            if os.path.splitext(full)[1].lower() in EIGHT_BIT:
                img = np.vectorize(srgb_to_linear)(img)  # as a bitmap would (sRGB)
            intensity, scale = self.emission(e, "irradiance")
        else:
            intensity, scale = self.emission(e, "irradiance")  # with the projector's scale
            img = np.ones((64, 64, 3))  # a constant: Mitsuba's window is square
        h, w = img.shape[:2]
        # mitsuba3 sensor.h parse_fov: fov along fov_axis (default x), else a 50 mm focal length
        if e.has("fov"):
            fov, axis = e.float("fov", 45.0), e.string("fov_axis", "x").lower()
        else:
            f = e.string("focal_length", "50mm")
            mm = float(f[:-2]) if f.endswith("mm") else float(f)
            fov, axis = math.degrees(2 * math.atan(36.0 / (2 * mm))), "x"
        fov = cam.convert_fov(fov, axis, "smaller", w, h)
        return L.ProjectionLight(transform=m @ MIRROR_X, intensity=intensity, scale=scale, fov=fov,
                                 filename="", image=pbrt_image(img, fov))

    def sky(self, e: X.Plugin, m):
        # Up: 0.6 sky.cpp "+Y is up" in the emitter's frame; mitsuba3 sunsky.cpp
        # "Z-up". sun_direction is world space for 0.6 sunsky (sunsky.cpp hands
        # its sky trafo.inverse() of it) and mitsuba3 sunsky (m_to_world.inverse()
        # * m_sun_dir), emitter space for 0.6 sun and sky.
        local_up = np.array([0.0, 1.0, 0.0]) if e.v06 else np.array([0.0, 0.0, 1.0])
        up = m[:3, :3] @ local_up
        up = tuple(float(x) for x in up / (np.linalg.norm(up) or 1.0))
        d = e.point("sun_direction")
        if d is None:
            for k in ("latitude", "longitude", "timezone", "year", "month", "day", "hour", "minute", "second"):
                if e.has(k):
                    e.get(k)
            self.warn("approximated", "sun position from date and place is not computed; the sun is put at the "
                      "zenith", e.loc)
            d = np.array(up)
        elif e.v06 and e.type in ("sun", "sky"):
            d = m[:3, :3] @ d
        d = tuple(float(x) for x in d / (np.linalg.norm(d) or 1.0))
        # 0.6: the sky is Hosek-Wilkie (src/emitters/sky.cpp), the sun Preetham's
        # (sunmodel.h); its units against the canonical ones: sky.py (derived from
        # the sources, not measured: no Mitsuba 0.6 here).
        # Mitsuba 3: both Hosek-Wilkie (sunsky.cpp).
        sun_model = "preetham" if e.v06 else "hosek-wilkie"
        model = "hosek-wilkie"
        turb = e.float("turbidity", 3.0)
        kept = {}  # model options, in Mitsuba's names, for the Mitsuba writers
        for k in ("stretch", "resolution", "sun_radius_scale", "extend", "complex_sun", "sun_aperture"):
            if e.has(k):
                kept[k] = e.get(k).value
        scale = e.float("scale", 1.0) if e.v06 else 1.0  # 0.6 sun/sky/sunsky.cpp; 3 has sun_scale/sky_scale only
        if e.v06:
            # 0.6 sunsky.cpp: sunScale and skyScale default to scale and replace it
            # (getFloat("sunScale", scale)); sun.cpp and sky.cpp have scale only.
            # Units: formats/mitsuba/sky.py (from the sources, not measured).
            sun_scale = (e.float("sun_scale", scale) if e.type == "sunsky" else scale) * SUN06_TO_CANONICAL
            sky_scale = (e.float("sky_scale", scale) if e.type == "sunsky" else scale) * SKY06_TO_CANONICAL
        else:
            sun_scale, sky_scale = e.float("sun_scale", 1.0), e.float("sky_scale", 1.0)
        # albedo: mitsuba3 sunsky.h 0.3, 0.6 sky.cpp 0.2
        albedo = self.value(e, "albedo", 0.3 if not e.v06 else 0.2)
        if e.type == "sun":
            return [L.SunLight(direction=d, turbidity=turb, model=sun_model, scale=sun_scale, params=kept, up=up)]
        sky = L.SkyLight(direction=d, turbidity=turb, albedo=albedo, up=up, model=model,
                         scale=sky_scale, params=kept)
        if e.type == "sky":
            return [sky]
        return [L.SunLight(direction=d, turbidity=turb, model=sun_model, scale=sun_scale, params=kept, up=up), sky]

    # ------------------------------------------------------------------ shapes

    def shape(self, s: X.Plugin, group: S.ObjectGroup | None = None) -> list:
        self.visit(s)
        self.check_known(s)
        t = s.type
        if t == "shapegroup":
            if group is not None:
                raise SceneError("a shapegroup cannot be nested in another", s.loc)
            if id(s) in self.group_names:  # already lowered for an instance that came first
                return []
            name = s.id or self.fresh("shapegroup")
            self.group_names[id(s)] = name
            g = S.ObjectGroup(name)
            for c in s.child_plugins("shape"):
                g.shapes.extend(self.shape(c, g))
            self.scene.groups[name] = g
            return []
        if t == "merge":
            # mitsuba3 src/shapes/merge.cpp: its shapes merged into one mesh
            # per bsdf for speed; the shapes are the same
            out = []
            for c in s.child_plugins("shape"):
                out.extend(self.shape(c, group))
            return out
        if t == "instance":
            refs = s.child_plugins("shape")
            if len(refs) != 1 or refs[0].type != "shapegroup":
                raise SceneError("shape 'instance' needs one reference to a shapegroup", s.loc)
            self.shape(refs[0])
            gname = self.group_names[id(refs[0])]
            self.scene.instances.append(S.Instance(gname, s.transform("to_world", np.eye(4)), name=s.id or ""))
            return []
        m = s.transform("to_world", np.eye(4))
        common = dict(transform=m, name=s.id or "")
        bsdfs = s.child_plugins("bsdf")
        if s.has("bsdf"):
            bsdfs.append(s.get("bsdf", ("plugin",)).value)
        if len(bsdfs) > 1:
            raise SceneError(f"shape '{t}' has {len(bsdfs)} bsdfs; one is allowed", s.loc)
        ems = s.child_plugins("emitter")
        transition = s.has("interior") or s.has("exterior")
        mat = self.material(bsdfs[0]) if bsdfs else self.default_material(s, bool(ems), transition)
        common["material"] = mat
        if mat in self.mask_alpha:
            common["alpha"] = self.mask_alpha[mat]
        if ems:
            e = ems[0]
            self.visit(e)
            if e.type != "area":
                raise SceneError(f"only an 'area' emitter can be attached to a shape, found '{e.type}'", e.loc)
            tex_p = e.props.get("radiance")
            if tex_p is not None and tex_p.kind == "plugin" and tex_p.value.tag == "texture":
                # mitsuba3 area.cpp takes a texture too (mitsuba-data various_emitters):
                # an image becomes the emission's image (pbrt-v4 "filename"), other
                # textures a texture reference; writers say what they cannot take
                e.get("radiance")
                tex_name = self.texture(tex_p.value, "spectrum", f"{s.id or 'shape'}.emission")
                tex = self.scene.textures.get(tex_name)
                emission = L.AreaEmission(radiance=1.0, two_sided=False, filename=tex.filename) \
                    if isinstance(tex, T.ImageTexture) else L.AreaEmission(radiance=T.TextureRef(tex_name))
                self.warn("approximated", "a textured area emitter: its uv orientation and image encoding are "
                          "each target's own", tex_p.loc)
            else:
                rad, f = self.emission(e, "radiance")
                # mitsuba3 area.cpp: emits on the side the surface normal faces only.
                emission = L.AreaEmission(radiance=rad, scale=f, two_sided=False)
            if e.has("sampling_weight"):
                e.get("sampling_weight")
            common["emission"] = emission
        inside = self.medium(s.get("interior", ("plugin",)).value) if s.has("interior") else None
        outside = self.medium(s.get("exterior", ("plugin",)).value) if s.has("exterior") else None
        if inside or outside:
            common["media"] = S.MediumInterface(inside, outside)
        flip = s.bool("flip_normals", False)
        if t in ("obj", "ply", "serialized"):
            # Mitsuba bakes to_world into the vertices and takes the face normal
            # from the world-space cross product, so a mirroring to_world turns it
            # over; canonical (pbrt) keeps the object-space side (shapes.py).
            # (A mirrored 0.6 serialized mesh is turned back by 0.6 itself, and
            # the model holds the turned indices: _load_mesh `turn`, so the
            # rule here holds for it too.)
            # Vertex normals (transformed as normals) decide when the mesh has
            # them, and it has them unless face_normals (given, or computed as
            # Mitsuba computes them: _load_mesh): then nothing turns (measured
            # with Mitsuba 3 renders, tests/test_mitsuba_read.py emitting-side
            # tests). Only a mirrored mesh is loaded here to know. Mitsuba 3
            # picks the medium by the face normal all the same (mitsuba3
            # interaction.h target_medium uses si.n): split_by_winding.
            mesh = self.mesh(s, m)
            if np.linalg.det(m[:3, :3]) < 0 and mesh.normals is None:
                flip = not flip
            shape = S.TriangleMesh(**common, mesh=mesh, reverse_orientation=flip)
            if "media" in common and not s.v06 and mesh.normals is not None:
                return self.split_by_winding(shape, m, s)
        elif t == "sphere":
            c = s.point("center", np.zeros(3))
            # A mirroring to_world turns Mitsuba 3's sphere inside out (measured, as
            # for meshes), not its rectangle, disk or cube (see write.py shape()).
            flip ^= bool(np.linalg.det(m[:3, :3]) < 0)
            shape = S.Sphere(**{**common, "transform": m @ _translate(c)}, radius=s.float("radius", 1.0),
                             reverse_orientation=flip)
        elif t == "disk":
            shape = S.Disk(**common, reverse_orientation=flip)
        elif t == "rectangle":
            # The canonical rectangle's uv is Mitsuba's (scene/shapes.py). A mirrored
            # Mitsuba rectangle keeps its emitting side (its vertex normals are
            # to_world applied to a Normal3f: mitsuba3 rectangle.cpp) but its
            # winding turns, and the medium follows the winding (si.n): the
            # media swap sides (measured: test_mitsuba_meshes.py
            # test_media_of_a_mirrored_shape_are_read_on_mitsubas_sides). The
            # cube (cube.cpp: a mesh with per-face normals) does the same, in
            # 0.6 too (a TriMesh); 0.6's rectangle does not: it is analytic,
            # its geometric normal to_world applied to a Normal (0.6
            # src/shapes/rectangle.cpp). A mirrored rectangle is kept
            # unmirrored in the model (mirrored in z again: the same points
            # and uv, the other side, as 0.6 implements flipNormals), so that
            # each rectangle has one canonical form (the writer mirrors
            # reversed ones).
            if np.linalg.det(m[:3, :3]) < 0:
                if not s.v06:
                    _swap_media(common)
                common["transform"] = m @ np.diag([1.0, 1.0, -1.0, 1.0])
                flip = not flip
            shape = S.Rectangle(**common, reverse_orientation=flip)
        elif t == "cube":
            if np.linalg.det(m[:3, :3]) < 0:
                _swap_media(common)
            shape = S.Cube(**common, reverse_orientation=flip)
        elif t == "cylinder":
            p0 = s.point("p0", np.zeros(3))
            p1 = s.point("p1", np.array([0.0, 0.0, 1.0]))
            length = float(np.linalg.norm(p1 - p0))
            shape = S.Cylinder(**{**common, "transform": m @ _translate(p0) @ _frame_z(p1 - p0)},
                               radius=s.float("radius", 1.0), z_min=0.0, z_max=length, reverse_orientation=flip)
        elif t in ("bsplinecurve", "linearcurve", "hair"):
            shape = self.curves(s, common)
        else:
            shape = S.UnknownShape(**common, type=t, source_format=self.fmt, params=self.unknown(s, "shape"))
        return [shape]

    def split_by_winding(self, shape: S.TriangleMesh, m: np.ndarray, s: X.Plugin) -> list:
        """A Mitsuba 3 mesh with vertex normals and media, as canonical shapes.

        Mitsuba 3 takes the medium from the winding's face normal (mitsuba3
        include/mitsuba/render/interaction.h target_medium: dot(d, si.n);
        src/render/mesh.cpp compute_surface_interaction: si.n is the
        world-space cross product, negated with the vertex normals by
        flip_normals, so flip_normals changes nothing here), the canonical
        model from the vertex normals (pbrt). Triangles whose winding faces
        away from their normals (a mirroring to_world turns every one; a
        mesh can hold both kinds) are a shape of their own, with the media
        swapped; the emitting side needs no split (mitsuba3 area.cpp takes
        the shading normal's side, as pbrt). Mitsuba 0.6 is not split: it
        turns the face normal toward the vertex normals, as pbrt (0.6
        include/mitsuba/render/skdtree.h)."""
        import dataclasses
        from ...assets.normals import winding_sides
        from ...passes.meshes import triangle_subset
        mesh = shape.mesh
        away, mixed = winding_sides(mesh.positions, mesh.indices, mesh.normals, m)
        if mixed.any():
            self.warn("approximated", f"{s.type} shape: {int(mixed.sum())} of {len(mixed)} triangles have vertex "
                      "normals on both sides of the face; Mitsuba's medium side (the winding's) holds for the whole "
                      "triangle, the model's (the normals') changes inside it: the side of their sum is used", s.loc)
        if not away.any():
            return [shape]
        swapped = dataclasses.replace(shape, media=S.MediumInterface(shape.media.outside, shape.media.inside))
        if away.all():
            return [swapped]
        self.warn("approximated", f"{s.type} shape: {int(away.sum())} of {len(away)} triangles face away from their "
                  "vertex normals, so Mitsuba puts the media on the other sides there: they are a shape of their "
                  "own with the media swapped", s.loc, "note")
        swapped.name = f"{shape.name}-swapped-media" if shape.name else ""
        return [dataclasses.replace(shape, mesh=S.MeshData(**triangle_subset(mesh, ~away))),
                dataclasses.replace(swapped, mesh=S.MeshData(**triangle_subset(mesh, away)))]

    def curves(self, s: X.Plugin, common: dict) -> S.Curves:
        """mitsuba3 src/shapes/bsplinecurve.cpp: uniform cubic b-splines, a
        radius per point that to_world does not scale; linearcurve.cpp: the
        same file as polylines; mitsuba src/shapes/hair.cpp (0.6): polylines
        with one world-space `radius` (default 0.025). All are tubes. The
        canonical width is in object space: radius * 2 / (to_world's scale)."""
        from ...assets import curves as curves_io
        fn = s.string("filename")
        if fn is None:
            raise SceneError(f"shape '{s.type}' needs <string name=\"filename\">", s.loc)
        floc = s.props["filename"].loc
        full = self.resolve(fn, floc)
        self.scene.source_files.append(full)
        m = common["transform"]
        scale = float(np.cbrt(abs(np.linalg.det(m[:3, :3])))) or 1.0
        what = f"{s.type} file '{fn}'"
        if s.type == "hair":
            pts, offsets = curves_io.read_mitsuba_hair(full, what)
            counts = np.diff(offsets)
            if (counts < 2).any():
                i = int(np.argmax(counts < 2))
                raise SceneError(f"{what}: hair {i} has a single vertex (a segment needs two)", floc)
            radii = np.full(len(pts), s.float("radius", 0.025))
            if s.has("angle_threshold"):
                s.get("angle_threshold")  # hair.cpp merges nearly straight segments: a speed-up, same hair
            reduction = s.float("reduction", 0.0)
            if reduction > 0:
                self.warn("dropped", f"hair reduction {reduction}: Mitsuba culls that fraction of the hairs at "
                          "random (and widens the rest); all hairs are kept", s.props["reduction"].loc)
            # hair.cpp transforms the vertices by toWorld, not the radius: world units
            return self._polyline_curves(common, pts, 2.0 * radii / scale, offsets)
        pts, radii, offsets = curves_io.read_mitsuba_curves(full, 4 if s.type == "bsplinecurve" else 2, what)
        widths = 2.0 * radii / scale
        if s.type == "linearcurve":
            return self._polyline_curves(common, pts, widths, offsets)
        return S.Curves(**common, points=pts, basis="bspline", degree=3, curve_type="cylinder",
                        curve_offsets=offsets, widths=widths, width0=float(widths[0]), width1=float(widths[0]))

    @staticmethod
    def _polyline_curves(common: dict, pts, widths, offsets) -> S.Curves:
        from ...assets import curves as curves_io
        bp, bw, boff = curves_io.polyline_to_bezier(pts, widths, offsets)
        return S.Curves(**common, points=bp, basis="bezier", degree=3, curve_type="cylinder", curve_offsets=boff,
                        widths=bw, width0=float(bw[0]), width1=float(bw[0]))

    def default_material(self, s: X.Plugin, emits: bool, transition: bool) -> str:
        """The bsdf Mitsuba gives a shape that has none. Mitsuba 3: a one-sided
        diffuse of 0.5, media or not (mitsuba3 src/render/shape.cpp; measured:
        mi.load_string gives SmoothDiffuse to a medium boundary). 0.6
        (src/librender/shape.cpp Shape::configure): an emitter gets a black
        diffuse, a medium transition the null bsdf, any other shape a diffuse
        of 0.5."""
        if s.v06 and emits:
            name, mat = "mitsuba06-default-emitter", M.Diffuse(reflectance=0.0, one_sided=True)
        elif s.v06 and transition:
            name, mat = "mitsuba06-default-null", M.Interface()
        else:
            name, mat = "mitsuba-default-diffuse", M.Diffuse(reflectance=0.5, one_sided=True)
        if name not in self.scene.materials:
            mat.name = name
            self.scene.materials[name] = mat
        return name

    def mesh(self, s: X.Plugin, to_world: np.ndarray) -> S.MeshData:
        fn = s.string("filename")
        if fn is None:
            raise SceneError(f"shape '{s.type}' needs <string name=\"filename\">", s.loc)
        floc = s.props["filename"].loc
        full = self.find(fn, floc)
        if full is None:
            raise SceneError(f"{s.type}: mesh file not found: '{fn}'", floc)
        self.scene.source_files.append(full)
        # None: not given, so a Mitsuba 3 .serialized file's own flag decides
        # (_load_mesh; mitsuba3 master serialized.cpp). Mitsuba 0.6's serialized.cpp
        # replaces the file's flag by faceNormals (default false) after loading,
        # and the 3.9.1 release ignores it (both read here): there it is not used.
        face_normals = (s.bool("face_normals", False) if s.has("face_normals") or s.v06 or s.type != "serialized"
                        else None)
        # mitsuba3 obj.cpp: flip_tex_coords defaults to true, ply.cpp to false;
        # serialized.cpp has no such option (v = 0 is the image top, as in Mitsuba's uv).
        if s.type == "obj":
            flip_tc = s.bool("flip_tex_coords", True)
        elif s.type == "ply":
            flip_tc = s.bool("flip_tex_coords", False)
        else:
            flip_tc = False
        index = s.int("shape_index", 0) if s.type == "serialized" else 0
        smooth_angle = None  # maxSmoothAngle (Mitsuba 0.6 only): assets/normals.max_smooth_angle_mesh
        if s.has("max_smooth_angle"):
            angle_loc = s.props["max_smooth_angle"].loc
            if not s.v06:
                # mitsuba3 src/shapes/obj.cpp, ply.cpp, serialized.cpp have no such
                # property: Mitsuba 3 rejects the file ("unreferenced property").
                self.warn("unsupported", "'max_smooth_angle' is a Mitsuba 0.6 option that Mitsuba 3 does not have "
                          "(it rejects the file); ignored", angle_loc)
                s.get("max_smooth_angle")
            elif face_normals:
                # 0.6 obj.cpp, ply.cpp, serialized.cpp: Log(EError, ...)
                raise SceneError("'maxSmoothAngle' and 'faceNormals' cannot be given together (Mitsuba 0.6 "
                                 "refuses them)", angle_loc)
            else:
                smooth_angle = s.float("max_smooth_angle")
        kind = s.type
        # The file's own uv convention, for writers that copy it: a PLY read
        # with flip_tex_coords stores v up (pbrt's PLY convention, "ply"); one
        # read without stores Mitsuba's v = 0 at the image top ("mitsuba-ply",
        # which a pbrt writer must not copy as it is).
        file_format = "mitsuba-ply" if kind == "ply" and not flip_tc else kind
        def report_lost(what: str) -> None:  # called when the mesh is loaded (by a writer): it is lost then
            self.warn("dropped", f"{kind} '{fn}': {what} not kept (the canonical mesh has no vertex colours)", floc)

        v06 = s.v06

        def report_partial_normals() -> None:
            if v06:
                # 0.6 obj.cpp createMesh: a run with some vn gives its other corners
                # Normal(0) and computeNormals keeps them; a run without vn is computed.
                self.warn("approximated", f"obj '{fn}': only some faces have normals (vn); Mitsuba 0.6 keeps them "
                          "and gives the other corners of their g/usemtl run a zero normal (obj.cpp), here all "
                          "normals are computed smooth, per run", floc)
                return
            self.warn("approximated", f"obj '{fn}': only some faces have normals (vn); Mitsuba 3 leaves the "
                      "other vertices' normals unset (obj.cpp), here all are computed smooth", floc)

        # 0.6 serialized.cpp swaps idx[0] and idx[1] of every triangle when
        # toWorld mirrors (det3x3 < 0), before computeNormals and
        # rebuildTopology; 0.6 obj.cpp and ply.cpp do not, nor does Mitsuba 3.9.
        turn = s.v06 and kind == "serialized" and bool(np.linalg.det(to_world[:3, :3]) < 0)
        # 0.6 obj.cpp: one TriMesh per run of faces between g and usemtl lines, unless `collapse`.
        obj_runs = s.v06 and kind == "obj" and not s.bool("collapse", False)
        if smooth_angle is not None:
            # A new kind of mesh: no writer may copy the file for it.
            return S.MeshData(loader=lambda: _max_smooth_angle(
                _load_mesh(kind, full, index, flip_tc, True, report_lost, to_world, turn=turn), smooth_angle,
                to_world, obj_runs),
                source_file=full, source_format=f"{file_format}+max_smooth_angle")
        return S.MeshData(loader=lambda: _load_mesh(kind, full, index, flip_tc, face_normals, report_lost,
                                                    to_world, report_partial_normals, turn, obj_runs),
                          source_file=full, source_format=file_format)

    # ------------------------------------------------------------------ sensor

    def sensor(self, p: X.Plugin):
        self.visit(p)
        self.check_known(p)
        o = self.scene.options
        c = o.camera
        t = p.type
        m = p.transform("to_world", np.eye(4))
        c.transform = m @ MIRROR_X
        if t in ("perspective", "thinlens"):
            c.projection = "perspective"
            if p.has("fov"):
                c.fov = p.float("fov")
                c.fov_axis = p.string("fov_axis", "x").lower()
            else:
                fl = p.string("focal_length", "50mm")
                try:
                    f = float(fl[:-2] if fl.endswith("mm") else fl)
                except ValueError:
                    raise SceneError(f"focal_length '{fl}' is not of the form <x>mm", p.props["focal_length"].loc) from None
                # mitsuba3 render/sensor.cpp parse_fov: a 36x24 mm frame's diagonal.
                c.fov = math.degrees(2 * math.atan(math.hypot(36, 24) / (2 * f)))
                c.fov_axis = "diagonal"
                if p.has("fov_axis"):
                    p.get("fov_axis")
            if c.fov_axis not in ("x", "y", "smaller", "larger", "diagonal"):
                raise SceneError(f"fov_axis '{c.fov_axis}' is not x, y, diagonal, smaller or larger",
                                 p.props["fov_axis"].loc)
            if t == "thinlens":
                c.lens_radius = p.float("aperture_radius", 0.1 if p.v06 else 0.0)
        elif t == "orthographic":
            c.projection = "orthographic"  # its screen window is set once the film is known
        elif t == "spherical":
            c.projection = "spherical"
            self.warn("approximated", "the 0.6 spherical sensor is read as an equirect panorama in the canonical "
                      "camera frame; its orientation is not verified", p.loc)
        else:
            self.unknown(p, "sensor; read as perspective")
        near = p.float("near_clip")
        far = p.float("far_clip")
        c.near_clip, c.far_clip = near, far
        fd = p.float("focus_distance")
        if fd is not None:
            c.focus_distance = fd
        so, sc = p.float("shutter_open"), p.float("shutter_close")
        if so is not None or sc is not None:
            c.shutter_open, c.shutter_close = so or 0.0, sc if sc is not None else (so or 0.0)
        if p.has("principal_point_offset_x") or p.has("principal_point_offset_y"):
            c.params["mitsuba:principal_point_offset"] = (p.float("principal_point_offset_x", 0.0),
                                                          p.float("principal_point_offset_y", 0.0))
        if p.has("exterior"):
            c.medium = self.medium(p.get("exterior", ("plugin",)).value)
        for md in p.child_plugins("medium"):  # 0.6 sensor.cpp addChild: the medium the sensor sits in
            c.medium = self.medium(md)
        if p.has("srf"):
            self.warn("dropped", "sensor response function 'srf' is not kept", p.props["srf"].loc)
            p.get("srf")
        for f in p.child_plugins("film"):
            self.film(f)
        for s in p.child_plugins("sampler"):
            self.sampler(s)
        if c.projection == "orthographic":
            # mitsuba3 (and 0.6) orthographic.cpp: the near plane spans x in [-1, 1]
            # and y in [-1/aspect, 1/aspect], before to_world's scale.
            aspect = o.film.width / o.film.height
            c.screen_window = (-1.0, 1.0, -1.0 / aspect, 1.0 / aspect)

    def film(self, f: X.Plugin):
        self.visit(f)
        self.check_known(f)
        film = self.scene.options.film
        film.kind = {"hdrfilm": "hdr", "ldrfilm": "ldr"}.get(f.type, f.type)
        # mitsuba3 hdrfilm.cpp and 0.6: 768 x 576.
        film.width = f.int("width", 768)
        film.height = f.int("height", 576)
        if any(f.has(k) for k in ("crop_offset_x", "crop_offset_y", "crop_width", "crop_height")):
            x0, y0 = f.int("crop_offset_x", 0), f.int("crop_offset_y", 0)
            w, h = f.int("crop_width", film.width), f.int("crop_height", film.height)
            film.crop = (x0 / film.width, (x0 + w) / film.width, y0 / film.height, (y0 + h) / film.height)
        for k in ("pixel_format", "component_format", "file_format", "tonemap_method", "gamma", "banner",
                  "high_quality_edges", "attach_log", "sample_border", "compensate", "key", "burn"):
            pr = f.get(k)
            if pr is not None:
                film.params[f"mitsuba:{k}"] = pr.value  # output encoding; kept for the Mitsuba writers
        if f.type == "ldrfilm":
            film.exposure = 2.0 ** f.float("exposure", 0.0)
        for r in f.child_plugins("rfilter"):
            self.rfilter(r)

    def rfilter(self, r: X.Plugin):
        self.visit(r)
        self.check_known(r)
        pf = self.scene.options.filter
        t = r.type
        if t == "box":
            pf.kind, pf.radius = "box", (0.5, 0.5)  # mitsuba3 box.cpp: radius 0.5
        elif t == "tent":
            rad = r.float("radius", 1.0)
            pf.kind, pf.radius = "triangle", (rad, rad)
        elif t == "gaussian":
            sd = r.float("stddev", 0.5)
            pf.kind, pf.sigma, pf.radius = "gaussian", sd, (4 * sd, 4 * sd)  # mitsuba3 gaussian.cpp: radius 4 stddev
        elif t in ("mitchell", "catmullrom"):
            b, cc = (r.float("B", 1 / 3), r.float("C", 1 / 3)) if t == "mitchell" else (0.0, 0.5)
            rad = r.float("radius", 2.0)
            pf.kind, pf.b, pf.c, pf.radius = "mitchell", b, cc, (rad, rad)
        elif t == "lanczos":
            lobes = r.int("lobes", 3)
            pf.kind, pf.tau, pf.radius = "lanczos", float(lobes), (float(lobes), float(lobes))

    def sampler(self, s: X.Plugin):
        self.visit(s)
        self.check_known(s)
        sm = self.scene.options.sampler
        # mitsuba3 and 0.6: sample_count 4.
        sm.spp = s.int("sample_count", 4)
        sm.seed = s.int("seed")
        kind = {"independent": "independent", "stratified": "stratified", "multijitter": "pmj02bn",
                "orthogonal": "pmj02bn", "ldsampler": "paddedsobol", "halton": "halton", "hammersley": "halton",
                "sobol": "sobol"}[s.type]
        if s.type in ("multijitter", "orthogonal", "hammersley"):
            self.warn("approximated", f"sampler '{s.type}' read as '{kind}'", s.loc, "note")
        sm.kind = kind
        sm.params["mitsuba:sampler"] = s.type
        sm.jitter = s.bool("jitter", True)
        for k in ("dimension", "scramble", "strength"):
            if s.has(k):
                sm.params[f"mitsuba:{k}"] = s.get(k).value

    def integrator(self, p: X.Plugin):
        self.visit(p)
        self.check_known(p)
        integ = self.scene.options.integrator
        t = p.type
        if t in ("moment", "aov", "stokes"):
            inner = p.child_plugins("integrator")
            self.warn("dropped", f"integrator '{t}' (extra output channels) is not kept; its nested integrator is used",
                      p.loc)
            self.keep_all(p)
            if inner:
                self.integrator(inner[0])
            return
        kinds = {"path": "path", "volpath": "volpath", "volpathmis": "volpath", "direct": "direct", "bdpt": "bdpt",
                 "ptracer": "lightpath", "photonmapper": "sppm", "ppm": "sppm", "sppm": "sppm", "pssmlt": "mlt",
                 "mlt": "mlt", "ao": "ao",
                 # the differentiable integrators render forward like these (mitsuba3 src/python/python/ad/integrators)
                 "prb": "path", "prb_basic": "path", "prb_projective": "path", "direct_projective": "direct",
                 "prbvolpath": "volpath"}
        if t not in kinds:
            integ.params = self.unknown(p, "integrator; rendering with volpath")
            integ.kind = "volpath"
            return
        integ.kind = kinds[t]
        if t in ("photonmapper", "ppm", "pssmlt", "volpathmis", "ptracer", "prb", "prb_basic", "prb_projective",
                 "direct_projective", "prbvolpath"):
            self.warn("approximated", f"integrator '{t}' read as '{kinds[t]}'", p.loc)
        # Mitsuba's max_depth counts path vertices (-1 unlimited); canonical
        # counts bounces (camera.py: Mitsuba's value minus 1).
        md = p.int("max_depth", -1)
        integ.max_depth = -1 if md < 0 else max(md - 1, 0)
        if t == "direct":
            integ.max_depth = 1
            for k in ("shading_samples", "emitter_samples", "bsdf_samples"):
                if p.has(k):
                    integ.params[f"mitsuba:{k}"] = p.int(k)
        for k in ("rr_depth", "hide_emitters", "strict_normals", "light_image", "sample_direct", "lvc",
                  "photon_count", "global_photons", "caustic_photons", "volume_photons", "global_lookup_radius",
                  "caustic_lookup_radius", "lookup_size", "granularity", "initial_radius", "alpha",
                  "max_passes", "samples_per_pass", "shading_samples"):
            pr = p.get(k)
            if pr is not None:
                integ.params[f"mitsuba:{k}"] = pr.value

    # --------------------------------------------------------------------- run

    def run(self) -> Scene:
        self.doc = X.load(self.path, self.defines)
        self.fmt = "mitsuba-0.6" if self.doc.version[0] < 2 else "mitsuba-3"
        sc = self.scene
        sc.source_format = self.fmt
        sc.base_dir = os.path.dirname(os.path.abspath(self.path))
        for message, loc in self.doc.warnings:
            self.warn("missing-file", message, loc)
        top = X.Builder(self.resolve).build(self.doc.elements)
        sensors = [p for p in top if p.tag == "sensor"]
        integrators = [p for p in top if p.tag == "integrator"]
        if len(sensors) > 1:
            self.warn("dropped", f"{len(sensors) - 1} more sensor(s) after the first are ignored", sensors[1].loc)
        for p in top:
            if p.tag == "sensor":
                if p is sensors[0]:
                    self.sensor(p)
                else:
                    self.visit(p)
                    self.keep_all(p)
            elif p.tag == "integrator":
                if p is integrators[0]:
                    self.integrator(p)
                else:
                    self.warn("duplicate", "a second integrator is ignored", p.loc)
                    self.visit(p)
                    self.keep_all(p)
            elif p.tag == "bsdf":
                self.material(p)
            elif p.tag == "texture":
                continue  # lowered where it is used, with that use's kind (float or spectrum); see below
            elif p.tag == "medium":
                self.medium(p)
            elif p.tag == "emitter" and p.type == "area":
                continue  # an area emitter with an id, lowered by the shapes that refer to it
            elif p.tag == "emitter":
                light = self.emitter(p)
                sc.lights.extend(light if isinstance(light, list) else [light])
            elif p.tag == "shape":
                sc.shapes.extend(self.shape(p))
            else:
                self.visit(p)
                self.check_known(p)
                self.unknown(p, f"a top-level {p.tag} is not used")
        for p in top:
            if p.tag == "texture" and id(p) not in self.tex_cache:
                self.texture(p, "spectrum", p.id or p.type)  # a top-level texture nothing uses
        if not integrators:
            # Mitsuba 3's default when a scene has none: path, max_depth -1 (scene.cpp).
            sc.options.integrator = cam.Integrator("path", -1)
        for p in top:
            if p.tag == "emitter" and p.type == "area" and id(p) not in self.seen:
                self.warn("dropped", f"area emitter '{p.id}' is attached to no shape; Mitsuba ignores it", p.loc)
        sc.source_files[:0] = self.doc.files
        for p in self.seen.values():
            for what, loc in p.unused():
                self.warn("unused-parameter", f"{what} is not used by the conversion", loc)
        sc.diagnostics = self.diags
        return sc


_PLY_COLOUR = re.compile(r"vertex\.(red|green|blue|alpha|r|g|b|a|diffuse_\w+)$")


def _load_mesh(kind: str, path: str, index: int, flip_tc: bool, face_normals: bool | None,
               report_lost=None, to_world=None, report_partial_normals=None, turn: bool = False,
               obj_runs: bool = False) -> dict:
    """Arrays in canonical form: uv (0, 0) at the bottom-left. Vertex colours
    of the file (the mesh readers name them in ``info["unused"]``) are
    passed to `report_lost`: the canonical mesh does not hold them.

    `turn`: every triangle's winding turned, as Mitsuba 0.6 turns a
    serialized mesh under a mirroring toWorld (before its normals are
    computed), so that the model's indices are the ones 0.6 renders.
    `obj_runs`: the normals an OBJ without vn gets are computed as 0.6 does,
    per run of faces, with vertices welded by value (_obj06_smooth_normals).

    Without face_normals, a mesh whose file has no normals gets the smooth
    normals Mitsuba computes for it (ply.cpp, obj.cpp, serialized.cpp call
    ``recompute_vertex_normals`` when ``!m_face_normals`` and the file has
    none; 0.6 trimesh.cpp computeNormals likewise), on the world-space
    vertices of `to_world` (assets/normals.py): in the model a mesh without
    normals is flat, which Mitsuba would not render."""
    info: dict = {}
    if kind == "obj":
        from ...assets.obj import read_obj
        arrays = read_obj(path, info=info)  # uvs as the file stores them: OBJ's v is up, already canonical
        colours = [k for k in info.get("unused", {}) if "colour" in k or "color" in k]
        # Mitsuba flips OBJ v on load by default (so the image top is v = 1, as
        # canonical); without the flip the file's v is Mitsuba's top-down v.
        flip_to_canonical = not flip_tc
    elif kind == "ply":
        from ...assets.ply import read_ply
        arrays = read_ply(path, info=info)  # uvs as stored
        colours = [k for k in info.get("unused", []) if _PLY_COLOUR.match(k)]
        # Mitsuba's v = 0 is the image top: stored v is top-down unless flipped on load.
        flip_to_canonical = not flip_tc
    else:
        from ...assets.serialized import read_serialized
        arrays = read_serialized(path, shape_index=index, info=info)  # uvs already canonical (v up)
        colours = ["vertex colours"] if "colors" in info.get("unused", []) else []
        flip_to_canonical = False
        # mitsuba3 serialized.cpp: the file's own FaceNormals flag makes the mesh
        # flat "when the scene description does not specify face_normals"
        if face_normals is None:
            face_normals = bool(arrays.get("face_normals"))
    if colours and report_lost is not None:
        report_lost(", ".join(colours))
    arrays = dict(arrays)
    if turn:
        arrays["indices"] = np.asarray(arrays["indices"])[:, [1, 0, 2]]
    uv = arrays.get("uvs")
    if uv is not None and flip_to_canonical:
        uv = np.array(uv, dtype=np.float64, copy=True)
        uv[:, 1] = 1.0 - uv[:, 1]
        arrays["uvs"] = uv
    if face_normals:
        arrays["normals"] = None  # mitsuba: face_normals drops the vertex normals
    elif arrays.get("normals") is None and arrays.get("positions") is not None:
        from ...assets.normals import angle_weighted_normals
        if kind == "obj" and "normals" in info.get("dropped", []) and report_partial_normals is not None:
            report_partial_normals()
        if obj_runs:
            arrays.update(_obj06_smooth_normals(arrays, _obj06_runs(arrays), to_world))
        else:
            arrays["normals"] = angle_weighted_normals(arrays["positions"], arrays["indices"], to_world)
    return arrays


def _obj06_runs(arrays: dict) -> np.ndarray | None:
    """A run number per triangle of an OBJ read by read_obj, or None when
    all are one run. 0.6 obj.cpp makes a TriMesh of each run of faces
    between `g` and `usemtl` lines (createMesh at each line that follows
    faces); here a run ends where the faces' group or material changes: an
    `o` line starts a group here, not in 0.6, and two `g` (or `usemtl`)
    lines of one name around faces are one run here, two in 0.6."""
    groups, materials = arrays.get("face_groups"), arrays.get("face_materials")
    if groups is None or materials is None or len(groups) < 2:
        return None
    change = (groups[1:] != groups[:-1]) | (materials[1:] != materials[:-1])
    if not change.any():
        return None
    return np.concatenate([[0], np.cumsum(change)])


def _obj06_smooth_normals(arrays: dict, runs, to_world) -> dict:
    """Positions, indices, uvs and normals of an OBJ without vn as Mitsuba
    0.6 makes them (0.6 src/shapes/obj.cpp createMesh, then
    src/librender/trimesh.cpp computeNormals on each TriMesh):

    - each run (`runs`, a number per triangle; None: one run) is a mesh of
      its own, so a vertex two runs share is one vertex in each, with the
      normal of its own run's faces: a crease along the runs' border where
      one smooth mesh would blend the two sides;
    - within a run the corners are welded by value (createMesh keys its
      vertex map on the position, normal and uv read as float; without vn
      the normal is 0 for all), so coincident vertices that the file keeps
      apart are smoothed together (Mitsuba 3 keys on the index triple and
      keeps them apart). The model's vertices stay the file's (one per run
      that uses it): the welding decides the normals only.

    Normals as assets/normals.angle_weighted_normals on the world-space
    vertices of `to_world`; the triangles keep their order and corners."""
    from ...assets.normals import angle_weighted_normals
    p = np.asarray(arrays["positions"], np.float64).reshape(-1, 3)
    idx = np.asarray(arrays["indices"]).reshape(-1, 3)
    uv = arrays.get("uvs")
    n = len(p)
    if runs is None:
        vertex = np.arange(n)  # the model's vertex k is the file's vertex vertex[k]
        run = np.zeros(n, np.int64)
        corners = idx
    else:
        pair, corners = np.unique(np.repeat(np.asarray(runs, np.int64), 3) * n + idx.ravel(), return_inverse=True)
        vertex, run = pair % n, pair // n
        corners = corners.reshape(-1, 3)
    # The welding key of each model vertex: (run, x, y, z, u, v) as float32
    # (0.6 reads them as Float), in lexicographic order.
    key = [run] + [p[vertex, a].astype(np.float32) for a in range(3)]
    if uv is not None:
        uv32 = np.asarray(uv).reshape(-1, 2)[vertex].astype(np.float32)
        key += [uv32[:, 0], uv32[:, 1]]
    order = np.lexsort(key[::-1])
    starts = np.zeros(len(order), bool)  # where a new key begins in sorted order
    starts[:1] = True
    for column in key:
        starts[1:] |= column[order[1:]] != column[order[:-1]]
    welded = np.empty(len(order), np.int64)
    welded[order] = np.cumsum(starts) - 1
    welded_normals = angle_weighted_normals(p[vertex[order[starts]]], welded[corners], to_world)
    out = {"normals": welded_normals[welded]}
    if runs is not None:
        out["positions"] = p[vertex]
        out["uvs"] = None if uv is None else np.asarray(uv).reshape(-1, 2)[vertex]
        out["indices"] = corners.astype(np.int32 if len(vertex) < 2 ** 31 else np.int64)
    return out


def _max_smooth_angle(arrays: dict, angle: float, to_world, obj_runs: bool) -> dict:
    """The arrays of a mesh loaded without normals (and with 0.6's winding:
    _load_mesh `turn`), as Mitsuba 0.6 makes them with maxSmoothAngle
    (assets/normals.max_smooth_angle_mesh). `obj_runs`: 0.6 obj.cpp makes a
    mesh of each run of faces between `g` and `usemtl` lines, each rebuilt
    on its own (_obj06_runs)."""
    from ...assets.normals import max_smooth_angle_mesh
    parts = _obj06_runs(arrays) if obj_runs else None
    smooth = max_smooth_angle_mesh(arrays["positions"], arrays["indices"], arrays.get("uvs"), angle, to_world,
                                   parts)
    # rebuildTopology drops the file's normals and tangents; triangles keep their order (face_ids stay)
    return {**arrays, "positions": smooth["positions"], "indices": smooth["indices"], "uvs": smooth["uvs"],
            "normals": smooth["normals"], "tangents": None}


def _swap_media(common: dict) -> None:
    """Exchange the inside and outside media of a shape's keyword arguments."""
    mi = common.get("media")
    if mi is not None:
        common["media"] = S.MediumInterface(mi.outside, mi.inside)


def _translate(p) -> np.ndarray:
    m = np.eye(4)
    m[:3, 3] = p
    return m


def _frame_z(d) -> np.ndarray:
    """A rotation taking +z to direction d."""
    d = np.asarray(d, dtype=np.float64)
    n = np.linalg.norm(d)
    if n == 0:
        return np.eye(4)
    z = d / n
    a = np.array([1.0, 0, 0]) if abs(z[0]) < 0.9 else np.array([0, 1.0, 0])
    x = np.cross(a, z)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    m = np.eye(4)
    m[:3, 0], m[:3, 1], m[:3, 2] = x, y, z
    return m


def _mul(a, b):
    if isinstance(a, (int, float)) and isinstance(b, (int, float)):
        return float(a) * float(b)
    if isinstance(a, (int, float)):
        a, b = b, a
    if isinstance(a, RGB) and isinstance(b, (int, float)):
        return a.scaled(float(b))
    if isinstance(a, RGB) and isinstance(b, RGB):
        return RGB(a.r * b.r, a.g * b.g, a.b * b.b)
    raise SceneError("medium albedo times sigma_t: only numbers and RGB values are supported")


def _sub(a, b):
    if isinstance(a, (int, float)) and isinstance(b, (int, float)):
        return float(a) - float(b)
    ra = a if isinstance(a, RGB) else RGB(a, a, a)
    rb = b if isinstance(b, RGB) else RGB(b, b, b)
    return RGB(ra.r - rb.r, ra.g - rb.g, ra.b - rb.b)


def read(path: str, diagnostics: Diagnostics | None = None, defines: dict[str, str] | None = None) -> Scene:
    """Read a Mitsuba 0.x or 2.x/3.x scene. `defines` are `$name` values that
    override the file's `<default>`s, as Mitsuba's `-D name=value`."""
    diags = diagnostics if diagnostics is not None else Diagnostics()
    return _Reader(os.fspath(path), diags, defines).run()


def _projector_image(path: str, loc: SourceLoc) -> np.ndarray:
    """A projector's image as float (h, w, 3), values as stored (8-bit / 255);
    PIL for the 8-bit formats Mitsuba reads that assets/images does not (.ppm)."""
    from ...assets.images import read_image
    try:
        return read_image(path).astype(np.float64)
    except SceneError:
        try:
            from PIL import Image
            with Image.open(path) as im:
                return np.asarray(im.convert("RGB"), dtype=np.float64) / 255.0
        except OSError as err:
            raise SceneError(f"projector image '{path}' cannot be read: {err}", loc) from None
