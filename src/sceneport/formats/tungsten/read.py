"""Tungsten JSON reader: the scene document lowered to the canonical Scene.

Semantics from tunabrain/tungsten (commit 88ea020) src/core: each fact cites
the file. Every key the lowering does not look at is reported as
`unused-parameter` at its line and column (`jsonloc` records positions).
"""

from __future__ import annotations

import dataclasses
import math
import os

import numpy as np

from ...assets import curves as curves_io
from ...diagnostics import Diagnostics, SceneError, SourceLoc
from ...scene import camera as cam
from ...scene import lights as L
from ...scene import materials as M
from ...scene import media as MD
from ...scene import shapes as S
from ...scene import textures as T
from ...scene.scene import Scene
from ...scene.spectra import RGB, NamedSpectrum
from . import transform as X
from ..jsonloc import JArray, JObject, parse

FORMAT = "tungsten"

# ComplexIorData.hpp names with a pbrt-v4 named spectrum of the same metal.
NAMED_METALS = {"Ag": "Ag", "Al": "Al", "Au": "Au", "Cu": "Cu", "CuZn": "CuZn", "MgO": "MgO", "TiO2": "TiO2"}

# Keys a writer of Tungsten needs back, kept verbatim in params (no meaning
# for other renderers).
RENDERER_KEYS = ("output_directory", "output_file", "hdr_output_file", "resume_render_file", "overwrite_output_files",
                 "adaptive_sampling", "enable_resume_render", "scene_bvh",
                 "spp_step", "checkpoint_interval", "timeout", "output_buffers", "variance_output_file")
INTEGRATOR_KEYS = ("min_bounces", "enable_consistency_checks", "enable_two_sided_shading",
                   "enable_light_sampling", "enable_volume_light_sampling")


class _Reader:
    def __init__(self, path: str, diagnostics: Diagnostics):
        self.path = path
        self.diags = diagnostics
        self.scene = Scene(base_dir=os.path.dirname(os.path.abspath(path)), source_format=FORMAT,
                           diagnostics=diagnostics)
        self.scene.source_files.append(os.path.abspath(path))
        self.objects: list[JObject] = []  # every object seen, for the unused-key report
        self.bsdf_names: dict[str, str] = {}  # Tungsten name -> Scene.materials key
        self.medium_names: set[str] = set()
        self._alpha_by_copy: list = []  # (material read from a transparency bsdf, its alpha)
        self._anon = 0

    # ------------------------------------------------------------ helpers
    def loc(self, obj, key: str | None = None) -> SourceLoc:
        if isinstance(obj, JObject) and key is not None:
            return self.lines.loc(obj.key_pos.get(key, obj.pos))
        return self.lines.loc(getattr(obj, "pos", 0))

    def vloc(self, obj: JObject, key: str) -> SourceLoc:
        return self.lines.loc(obj.value_pos.get(key, obj.pos))

    def obj(self, value, what: str, where: SourceLoc) -> JObject:
        if not isinstance(value, JObject):
            raise SceneError(f"{what}: expected an object", where)
        self.objects.append(value)
        return value

    def num(self, o: JObject, key: str, default: float) -> float:
        v = o.take(key)
        if v is None:
            return default
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise SceneError(f"\"{key}\": expected a number", self.vloc(o, key))
        return float(v)

    def flag(self, o: JObject, key: str, default: bool) -> bool:
        v = o.take(key)
        if v is None:
            return default
        if not isinstance(v, bool):
            raise SceneError(f"\"{key}\": expected true or false", self.vloc(o, key))
        return v

    def string(self, o: JObject, key: str, default: str | None = None) -> str | None:
        v = o.take(key)
        if v is None:
            return default
        if not isinstance(v, str):
            raise SceneError(f"\"{key}\": expected a string", self.vloc(o, key))
        return v

    def vec(self, o: JObject, key: str, n: int = 3):
        """A Vec of n floats; Tungsten accepts one number for all (JsonPtr.cpp get(Vec))."""
        v = o.take(key)
        if v is None:
            return None
        if isinstance(v, (int, float)) and not isinstance(v, bool):
            return [float(v)] * n
        if isinstance(v, list) and len(v) == n and all(isinstance(x, (int, float)) and not isinstance(x, bool)
                                                       for x in v):
            return [float(x) for x in v]
        raise SceneError(f"\"{key}\": expected a number or {n} numbers", self.vloc(o, key))

    def colour(self, o: JObject, key: str, default):
        v = self.vec(o, key)
        if v is None:
            return default
        return v[0] if v[0] == v[1] == v[2] else RGB(*v)

    def name(self, prefix: str) -> str:
        self._anon += 1
        return f"{prefix}-{self._anon}"

    def transform(self, o: JObject, key: str = "transform") -> np.ndarray:
        v = o.take(key)
        if v is None:
            return np.eye(4)
        if isinstance(v, JArray):
            if len(v) != 16 or not all(isinstance(x, (int, float)) for x in v):
                raise SceneError(f"\"{key}\": a matrix needs 16 numbers, found {len(v)}", self.vloc(o, key))
            return np.array(v, dtype=np.float64).reshape(4, 4)  # row-major (Mat4f.hpp)
        t = self.obj(v, f"\"{key}\"", self.vloc(o, key))
        parts = {k: self.vec(t, k) for k in ("position", "look_at", "up", "x_axis", "y_axis", "z_axis",
                                             "scale", "rotation")}
        return X.frame_matrix(**parts)

    # ------------------------------------------------------------ textures
    def texture(self, o: JObject, key: str, default, kind: str = "spectrum"):
        """A texture value (Scene.cpp fetchTexture): a number or 3 numbers are
        constants, a string is a bitmap file, an object has a `type`."""
        v = o.take(key)
        if v is None:
            return default
        where = self.vloc(o, key)
        if isinstance(v, bool):
            raise SceneError(f"\"{key}\": expected a texture", where)
        if isinstance(v, (int, float)):
            return float(v)
        if isinstance(v, list):
            if len(v) != 3 or not all(isinstance(x, (int, float)) for x in v):
                raise SceneError(f"\"{key}\": expected a number or 3 numbers", where)
            return float(v[0]) if v[0] == v[1] == v[2] else RGB(*map(float, v))
        if isinstance(v, str):
            return self._bitmap(None, v, kind, where)
        t = self.obj(v, f"\"{key}\"", where)
        ttype = self.string(t, "type")
        if ttype == "bitmap":
            return self._bitmap(t, None, kind, where)
        if ttype == "constant":
            val = self.texture(t, "value", 1.0, kind)
            return val
        if ttype == "checker":
            # CheckerTexture.cpp: on_color / off_color, res_u / res_v (20 default)
            name = self.name("checker")
            on = self.texture(t, "on_color", 0.8, kind)
            off = self.texture(t, "off_color", 0.2, kind)
            ru, rv = self.num(t, "res_u", 20.0), self.num(t, "res_v", 20.0)
            # CheckerTexture.cpp: on = (int(u*res_u) ^ int(v*res_v)) & 1, so the
            # cells of even index sum are off_color: the canonical (pbrt) tex1.
            self.scene.textures[name] = T.CheckerboardTexture(name, kind, tex1=off, tex2=on,
                                                              mapping=T.UVMapping(su=ru, sv=rv))
            return T.TextureRef(name)
        if ttype in ("disk", "blade", "ies"):
            name = self.name(ttype)
            params = {k: t.take(k) for k in list(t) if k != "type"}
            self.scene.textures[name] = T.ProceduralTexture(name, kind, type=ttype, source_format=FORMAT,
                                                            params=params)
            self.diags.add("unsupported", f"procedural texture '{ttype}' kept by name; other renderers "
                           "have no equivalent", where, formats=(FORMAT,))
            return T.TextureRef(name)
        raise SceneError(f"unknown texture type '{ttype}'", where)

    def _bitmap(self, t: JObject | None, file: str | None, kind: str, where: SourceLoc):
        # BitmapTexture.cpp: gamma_correct true (sRGB decode of 8-bit files),
        # interpolate true, clamp false, scale 1.
        if t is not None:
            file = self.string(t, "file")
            if file is None:
                raise SceneError("bitmap texture without \"file\"", where)
        full = file if os.path.isabs(file) else os.path.join(self.scene.base_dir, file)
        if not os.path.exists(full):
            raise SceneError(f"texture file not found: '{file}'", where)
        self.scene.source_files.append(os.path.abspath(full))
        gamma = self.flag(t, "gamma_correct", True) if t is not None else True
        interp = self.flag(t, "interpolate", True) if t is not None else True
        clamp = self.flag(t, "clamp", False) if t is not None else False
        scale = self.num(t, "scale", 1.0) if t is not None else 1.0
        hdr = file.lower().endswith((".exr", ".hdr", ".pfm"))
        name = self.name("bitmap")
        self.scene.textures[name] = T.ImageTexture(
            name, kind, filename=file, encoding="srgb" if gamma and not hdr else "linear",
            filter="bilinear" if interp else "point", wrap="clamp" if clamp else "repeat", scale=scale)
        return T.TextureRef(name)

    # ------------------------------------------------------------ bsdfs
    def bsdf_ref(self, o: JObject, key: str) -> str | None:
        """A bsdf by name (Scene.cpp fetchBsdf) or inline."""
        v = o.take(key)
        if v is None:
            return None
        where = self.vloc(o, key)
        if isinstance(v, str):
            if v not in self.bsdf_names:
                raise SceneError(f"unknown bsdf '{v}'", where)
            return self.bsdf_names[v]
        return self.bsdf(self.obj(v, "bsdf", where))

    def bsdf(self, b: JObject) -> str:
        where = self.loc(b)
        given = self.string(b, "name")
        name = given or self.name("bsdf")
        if name in self.scene.materials:
            name = self.name(name)
        btype = self.string(b, "type")
        if btype is None:
            raise SceneError("bsdf without \"type\"", where)
        albedo = self.texture(b, "albedo", 1.0)  # Bsdf.cpp: every bsdf's weight times albedo
        bump = self.texture(b, "bump", None, "float")
        m = self._bsdf_family(b, btype, albedo, where)
        m.name = name
        if bump is not None:
            m.bump = bump
            self.diags.add("approximated", "bump: Tungsten perturbs normals by the texture's gradient; "
                           "kept as a bump texture", self.loc(b, "bump"), formats=(FORMAT,))
        self.scene.materials[name] = m
        if given:
            self.bsdf_names[given] = name
        return name

    def _roughness(self, b: JObject, default: float) -> M.Roughness:
        # Microfacet.hpp roughnessToAlpha: alpha = roughness for beckmann and
        # ggx (clamped to 1e-3 there); distribution default ggx.
        dist = self.string(b, "distribution", "ggx")
        if dist not in ("ggx", "beckmann", "phong"):
            raise SceneError(f"unknown distribution '{dist}'", self.vloc(b, "distribution"))
        r = self.texture(b, "roughness", default, "float")
        if dist == "phong":
            self.diags.add("approximated", "phong microfacet distribution read as beckmann",
                           self.loc(b, "distribution"), formats=(FORMAT,))
            dist = "beckmann"
        return M.Roughness(r, r, dist)

    def _metal(self, b: JObject, where):
        eta, k = self.vec(b, "eta"), self.vec(b, "k")
        if eta is not None and k is not None:  # ConductorBsdf.cpp: explicit eta and k clear the name
            return RGB(*eta), RGB(*k)
        if (eta is None) != (k is None):
            self.diags.add("invalid-value", "conductor needs both eta and k; the other is ignored",
                           where, formats=(FORMAT,))
        metal = self.string(b, "material", "Cu")  # default Cu (ConductorBsdf.cpp)
        pbrt_name = NAMED_METALS.get(metal)
        if pbrt_name is None:
            self.diags.add("approximated", f"metal '{metal}' has no named spectrum here; copper used",
                           self.loc(b, "material"), formats=(FORMAT,))
            pbrt_name = "Cu"
        return NamedSpectrum(f"metal-{pbrt_name}-eta"), NamedSpectrum(f"metal-{pbrt_name}-k")

    def _hair(self, b: JObject, tint_lost) -> M.Material:
        """Tungsten hair (src/core/bsdfs/HairBcsdf.cpp: defaults scale_angle 2
        degrees, melanin_ratio 0.5, melanin_concentration 0.25, roughness 0.1,
        index 1.55) in pbrt's terms (formats/hair.py): melanin exactly, beta_m
        with the same longitudinal variance, beta_n with the azimuthal
        Gaussian's standard deviation (approximated: other lobe shape)."""
        from ..hair import TUNGSTEN_ETA, beta_m_from_tungsten, beta_n_from_tungsten
        tint_lost("hair")
        sigma_a = self.vec(b, "sigma_a")  # fromJson: a given sigma_a overrides the melanin
        ratio = self.num(b, "melanin_ratio", 0.5)
        conc = self.num(b, "melanin_concentration", 0.25)
        rough = self.num(b, "roughness", 0.1)
        self.diags.add("approximated", "hair: Tungsten's azimuthal roughness (a wrapped Gaussian) read as pbrt's "
                       "beta_n of the same standard deviation", self.loc(b, "type"), "note", formats=(FORMAT,))
        hair = M.Hair(eta=TUNGSTEN_ETA, beta_m=beta_m_from_tungsten(rough), beta_n=beta_n_from_tungsten(rough),
                      alpha=self.num(b, "scale_angle", 2.0))
        if sigma_a is not None:
            hair.sigma_a = RGB(*sigma_a)
        else:
            hair.eumelanin, hair.pheomelanin = conc * (1.0 - ratio), conc * ratio
        return hair

    def _bsdf_family(self, b: JObject, btype: str, albedo, where) -> M.Material:
        def tint_lost(what):
            if albedo != 1.0:
                self.diags.add("approximated", f"{what}: albedo (a tint on the whole bsdf) dropped",
                               self.loc(b, "albedo"), formats=(FORMAT,))

        if btype == "lambert":
            return M.Diffuse(reflectance=albedo)
        if btype == "oren_nayar":
            # OrenNayarBsdf.cpp: sigma = roughness / sqrt(2) radians, default roughness 1
            r = self.texture(b, "roughness", 1.0, "float")
            if isinstance(r, T.TextureRef):
                self.diags.add("approximated", "textured Oren-Nayar roughness: sigma of 20 degrees used",
                               self.loc(b, "roughness"), formats=(FORMAT,))
                r = math.radians(20.0) * math.sqrt(2.0)
            return M.Diffuse(reflectance=albedo, sigma=math.degrees(r / math.sqrt(2.0)))
        if btype in ("plastic", "rough_plastic"):
            # PlasticBsdf.cpp / RoughPlasticBsdf.cpp: ior 1.5, thickness 1,
            # sigma_a 0 (absorption in the layer); albedo is the substrate.
            eta = self.num(b, "ior", 1.5)
            thickness = self.num(b, "thickness", 1.0)
            sigma_a = self.vec(b, "sigma_a")
            if sigma_a is not None and any(sigma_a):
                self.diags.add("approximated", "plastic sigma_a (coat absorption) dropped",
                               self.loc(b, "sigma_a"), formats=(FORMAT,))
            rough = self._roughness(b, 0.02) if btype == "rough_plastic" else M.Roughness()
            return M.CoatedDiffuse(diffuse=albedo, eta=eta, roughness=rough, thickness=thickness,
                                   model="mitsuba-plastic")
        if btype in ("conductor", "rough_conductor"):
            eta, k = self._metal(b, where)
            tint_lost(btype)
            rough = self._roughness(b, 0.1) if btype == "rough_conductor" else M.Roughness()
            return M.Conductor(eta=eta, k=k, roughness=rough)
        if btype == "mirror":
            return M.Conductor(reflectance=albedo)
        if btype in ("dielectric", "rough_dielectric"):
            eta = self.num(b, "ior", 1.5)
            refract = self.flag(b, "enable_refraction", True)
            rough = self._roughness(b, 0.1) if btype == "rough_dielectric" else M.Roughness()
            return M.Dielectric(eta=eta, roughness=rough, reflectance=albedo,
                                transmittance=albedo if refract else 0.0)
        if btype == "thinsheet":
            eta = self.num(b, "ior", 1.5)
            if self.flag(b, "enable_interference", False):
                self.diags.add("approximated", "thin-film interference dropped",
                               self.loc(b, "enable_interference"), formats=(FORMAT,))
            for k in ("thickness", "sigma_a"):
                if k in b:
                    b.take(k)
                    self.diags.add("approximated", f"thinsheet {k} dropped", self.loc(b, k), formats=(FORMAT,))
            return M.Dielectric(eta=eta, thin=True, reflectance=albedo, transmittance=albedo)
        if btype == "mixed":
            # MixedBsdf.cpp: ratio * bsdf0 + (1 - ratio) * bsdf1; canonical
            # amount weights materials[1], so the order is swapped.
            for k in ("bsdf0", "bsdf1"):
                if k not in b:
                    raise SceneError(f"mixed bsdf without \"{k}\"", where)
            b0, b1 = self.bsdf_ref(b, "bsdf0"), self.bsdf_ref(b, "bsdf1")
            tint_lost("mixed")
            return M.Mix(materials=(b1, b0), amount=self.texture(b, "ratio", 0.5, "float"))
        if btype == "transparency":
            # TransparencyBsdf.cpp: `alpha` is opacity over `base` (default lambert)
            base = self.bsdf_ref(b, "base")
            alpha = self.texture(b, "alpha", 1.0, "float")
            m = self.scene.materials[base] if base else M.Diffuse(reflectance=1.0)
            self.diags.add("approximated", "transparency read as its base bsdf; its alpha is put on "
                           "the shapes that use it", where, formats=(FORMAT,))
            copy = type(m)(**{f: getattr(m, f) for f in m.__dataclass_fields__})
            self._alpha_by_copy.append((copy, alpha))
            return copy
        if btype == "null":
            # NullBsdf.cpp: sample() fails, so a path ends there (an emitter
            # still shows its emission): a black surface, not a pass-through.
            return M.Diffuse(reflectance=0.0)
        if btype == "forward":
            # ForwardBsdf.cpp: rays pass on unchanged (media boundaries)
            tint_lost(btype)
            return M.Interface()
        if btype == "diffuse_transmission":
            t = self.num(b, "transmittance", 0.5)
            return M.DiffuseTransmission(reflectance=albedo, transmittance=t, scale=1.0)
        if btype == "hair":
            return self._hair(b, tint_lost)
        params = {k: b.take(k) for k in list(b) if k != "name"}  # raw JSON, for the Tungsten writer
        self.diags.add("unknown-type", f"bsdf '{btype}' has no canonical family; kept as unknown",
                       self.loc(b, "type"), formats=(FORMAT,))
        return M.Unknown(type=btype, source_format=FORMAT, params=params)

    # ------------------------------------------------------------ media
    def medium(self, md: JObject) -> None:
        where = self.loc(md)
        name = self.string(md, "name") or self.name("medium")
        mtype = self.string(md, "type")
        phase = md.take("phase_function")
        g = 0.0
        if phase is not None:
            ph = self.obj(phase, "phase_function", self.vloc(md, "phase_function"))
            ptype = self.string(ph, "type", "isotropic")
            if ptype == "henyey_greenstein":
                g = self.num(ph, "g", 0.0)
            elif ptype != "isotropic":
                self.diags.add("approximated", f"phase function '{ptype}' read as isotropic",
                               self.loc(ph, "type"), formats=(FORMAT,))
        max_bounces = md.take("max_bounces")
        if max_bounces is not None:
            self.scene.options.params[f"tungsten:medium.{name}.max_bounces"] = max_bounces
        if mtype == "homogeneous":
            # HomogeneousMedium.cpp: sigma = material sigma * density
            sa = self.colour(md, "sigma_a", 0.0)
            ss = self.colour(md, "sigma_s", 0.0)
            density = self.num(md, "density", 1.0)
            self.scene.media[name] = MD.HomogeneousMedium(name=name, sigma_a=sa, sigma_s=ss, scale=density, g=g)
        else:
            params = {k: md.take(k) for k in list(md)}
            self.diags.add("unknown-type", f"medium '{mtype}' kept as unknown", where, formats=(FORMAT,))
            self.scene.media[name] = MD.UnknownMedium(name=name, type=mtype or "", source_format=FORMAT,
                                                      params=params, g=g)
        self.medium_names.add(name)

    def medium_ref(self, o: JObject, key: str) -> str | None:
        v = o.take(key)
        if v is None:
            return None
        if not isinstance(v, str) or v not in self.medium_names:
            raise SceneError(f"unknown medium {v!r}", self.vloc(o, key))
        return v

    # ------------------------------------------------------------ primitives
    def primitive(self, p: JObject) -> None:
        where = self.loc(p)
        ptype = self.string(p, "type")
        if ptype is None:
            raise SceneError("primitive without \"type\"", where)
        name = self.string(p, "name", "") or ""
        m = self.transform(p)
        emission = self.texture(p, "emission", None)
        power = self.texture(p, "power", None)
        inside, outside = self.medium_ref(p, "int_medium"), self.medium_ref(p, "ext_medium")
        media = S.MediumInterface(inside, outside) if (inside or outside) else None

        if ptype in ("infinite_sphere", "skydome", "infinite_sphere_cap"):
            self._environment(p, ptype, m, emission, power, name, where)
            return
        if ptype == "point":
            # Point.cpp: power / (4 pi) is its intensity
            light = L.PointLight(name=name, transform=X.frame_matrix(position=m[:3, 3]))
            if power is not None:
                light.intensity = self._scaled(power, 1 / (4 * math.pi), p, "power")
            elif emission is not None:
                light.intensity = emission
            self.scene.lights.append(light)
            return

        if ptype == "instances":
            self._instances(p, m, name, where)
            return

        shape: S.Shape
        per_triangle: list[str | None] = []
        if ptype == "mesh" and isinstance(p.get("bsdf"), list):
            # TriangleMesh.cpp: one bsdf per material index of the triangles
            names = p.take("bsdf")
            if not names:
                raise SceneError("empty bsdf list", self.vloc(p, "bsdf"))
            per_triangle = []
            for bsdf in names:
                holder = JObject(p.value_pos["bsdf"])
                holder["bsdf"], holder.value_pos["bsdf"] = bsdf, p.value_pos["bsdf"]
                per_triangle.append(self.bsdf_ref(holder, "bsdf"))
            material = per_triangle[0]
        else:
            material = self.bsdf_ref(p, "bsdf")
        if material is None:
            # Primitive.cpp: _defaultBsdf is a lambert of albedo 1
            material = "tungsten-default"
            self.scene.materials.setdefault(material, M.Diffuse(name=material, reflectance=1.0))
        area = None
        if ptype == "quad":
            shape = S.Rectangle(transform=m @ X.QUAD_FROM_RECTANGLE)
            area = float(np.linalg.norm(np.cross(m[:3, 2], m[:3, 0])))
        elif ptype == "disk":
            # Disk.cpp: radius = largest of the x and z scales
            r = max(np.linalg.norm(m[:3, 0]), np.linalg.norm(m[:3, 2]))
            frame = m.copy()
            for c in range(3):
                frame[:3, c] /= np.linalg.norm(m[:3, c]) or 1.0
            shape = S.Disk(transform=frame @ X.DISK_FROM_CANONICAL, radius=float(r))
            area = math.pi * r * r
            if "cone_angle" in p:
                p.take("cone_angle")
                self.diags.add("approximated", "disk cone_angle (a spot-like emission cone) dropped",
                               self.loc(p, "cone_angle"), formats=(FORMAT,))
        elif ptype == "sphere":
            # Sphere.cpp: radius = largest scale, rotation and translation kept
            r = float(max(np.linalg.norm(m[:3, c]) for c in range(3)))
            frame = m.copy()
            for c in range(3):
                frame[:3, c] /= np.linalg.norm(m[:3, c]) or 1.0
            shape = S.Sphere(transform=frame, radius=r)
            area = 4 * math.pi * r * r
        elif ptype == "cube":
            shape = S.Cube(transform=m @ X.CUBE_FROM_CANONICAL)
            sx, sy, sz = (np.linalg.norm(m[:3, c]) for c in range(3))
            area = float(2 * (sx * sy + sy * sz + sx * sz))
        elif ptype == "cylinder":
            shape = self._cylinder(p, m)
        elif ptype == "mesh":
            shape, face_ids = self._mesh(p, m, where)
            if power is not None:  # the area needs the triangles: load them only then
                area = self._mesh_area(shape)
        elif ptype == "curves":
            shape = self._curves(p, m, where)
        else:
            params = {k: p.take(k) for k in list(p)}
            self.diags.add("unknown-type", f"primitive '{ptype}' kept as unknown", self.loc(p, "type"),
                           formats=(FORMAT,))
            shape = S.UnknownShape(transform=m, type=ptype, source_format=FORMAT, params=params)
        shape.name = name
        shape.material = material
        shape.media = media
        alpha = self._alpha_for(material)
        if alpha is not None:
            shape.alpha = alpha
        if power is not None:
            # Primitive::prepareForRender: radiance = power * powerToRadianceFactor
            # = power / (pi * area) for quad, disk, sphere, cube, mesh.
            if area is None or area <= 0:
                raise SceneError(f"\"power\" on a {ptype} whose area is unknown", self.loc(p, "power"))
            shape.emission = L.AreaEmission(radiance=self._scaled(power, 1 / (math.pi * area), p, "power"))
        elif emission is not None:
            shape.emission = L.AreaEmission(radiance=emission)
        if len(per_triangle) > 1:
            self.scene.shapes.extend(self._split_by_bsdf(shape, face_ids, per_triangle, p))
            return
        self.scene.shapes.append(shape)

    def _split_by_bsdf(self, shape: S.TriangleMesh, ids, materials: list, p: JObject) -> list[S.Shape]:
        """TriangleMesh.cpp: triangle t takes bsdf[clamp(t.material, 0, n - 1)]
        (`ids`, the mesh file's material indices); one mesh per bsdf used,
        each with the vertices it uses."""
        if ids is None:
            self.diags.add("approximated", f"per-triangle bsdfs of a mesh without material indices: the first "
                           f"of {len(materials)} is used", self.vloc(p, "bsdf"), formats=(FORMAT,))
            return [shape]
        from ...passes.meshes import triangle_subset
        ids = np.clip(np.asarray(ids, dtype=np.int64), 0, len(materials) - 1)
        parts = []
        for k in np.unique(ids):
            name = f"{shape.name}-{int(k)}" if shape.name else ""
            parts.append(dataclasses.replace(shape, mesh=S.MeshData(**triangle_subset(shape.mesh, ids == k)),
                                             material=materials[k], name=name))
        return parts

    def _instances(self, p: JObject, m: np.ndarray, name: str, where) -> None:
        """Instance.cpp: `masters` (primitives) placed by `instances`, each a
        master `id` and a `transform` of which only the translation and the
        rotation count; the primitive's own transform then moves the
        positions (all of it) and turns the rotations (prepareForRender)."""
        def rotation(t: np.ndarray) -> np.ndarray:
            r = np.asarray(t, dtype=np.float64)[:3, :3].copy()
            for c in range(3):
                r[:, c] /= np.linalg.norm(r[:, c]) or 1.0
            return r

        groups = []
        for k, master in enumerate(p.take("masters") or []):
            if not isinstance(master, JObject):
                raise SceneError("an instances master must be a primitive object", where)
            kept, self.scene.shapes = self.scene.shapes, []
            self.primitive(master)
            shapes, self.scene.shapes = self.scene.shapes, kept
            gname = f"{name or 'instances'}-master-{k}"
            self.scene.groups[gname] = S.ObjectGroup(gname, shapes)
            groups.append(gname)
        placed = p.take("instances")
        for key in ("instancesA", "instancesB", "ratio"):
            if key in p:
                p.take(key)
                placed = placed if placed is not None else "file"
                self.diags.add("unsupported", f"instances: '{key}' (instances from a binary file) is not read",
                               self.loc(p, key), formats=(FORMAT,))
        if isinstance(placed, str) or placed is None:
            if isinstance(placed, str) and placed != "file":
                self.diags.add("unsupported", "instances: a binary instance file is not read",
                               self.vloc(p, "instances"), formats=(FORMAT,))
            return
        turn = rotation(m)
        for inst in placed:
            if not isinstance(inst, JObject):
                raise SceneError("an instance must be an object with \"id\" and \"transform\"", where)
            index = inst.take("id", 0)
            if not isinstance(index, int) or not 0 <= index < len(groups):
                raise SceneError(f"instance id {index!r}: there are {len(groups)} masters", self.vloc(inst, "id"))
            t = self.transform(inst)
            world = np.eye(4)
            world[:3, :3] = turn @ rotation(t)
            world[:3, 3] = (m @ np.append(t[:3, 3], 1.0))[:3]
            self.scene.instances.append(S.Instance(groups[index], world))

    def _scaled(self, value, factor: float, p: JObject, key: str):
        if isinstance(value, RGB):
            return value.scaled(factor)
        if isinstance(value, (int, float)):
            return value * factor
        raise SceneError(f"\"{key}\": a textured power is not supported", self.vloc(p, key))

    def _alpha_for(self, material: str):
        m = self.scene.materials.get(material)
        for copy, alpha in self._alpha_by_copy:
            if copy is m:
                return alpha
        return None

    def _cylinder(self, p: JObject, m: np.ndarray) -> S.Shape:
        # Cylinder.cpp: radius 0.5 * max(scale.x, scale.z), axis y, half
        # height scale.y / 2: canonical cylinder about z from -h to h.
        sx, sy, sz = (np.linalg.norm(m[:3, c]) for c in range(3))
        frame = m.copy()
        for c in range(3):
            frame[:3, c] /= [sx, sy, sz][c] or 1.0
        capped = self.flag(p, "capped", True)
        if capped:
            self.diags.add("approximated", "cylinder caps dropped (the canonical cylinder is open)",
                           self.loc(p), formats=(FORMAT,))
        return S.Cylinder(transform=frame @ X.DISK_FROM_CANONICAL, radius=0.5 * max(sx, sz),
                          z_min=-0.5 * sy, z_max=0.5 * sy)

    def _file(self, p: JObject, what: str, where) -> tuple[str, str, SourceLoc]:
        """The primitive's "file": (as written, full path, its location)."""
        file = self.string(p, "file")
        if file is None:
            raise SceneError(f"{what} without \"file\"", where)
        fwhere = self.vloc(p, "file")
        full = file if os.path.isabs(file) else os.path.join(self.scene.base_dir, file)
        if not os.path.exists(full):
            raise SceneError(f"{what} file not found: '{file}'", fwhere)
        self.scene.source_files.append(os.path.abspath(full))
        return file, full, fwhere

    def _mesh(self, p: JObject, m: np.ndarray, where) -> tuple[S.TriangleMesh, np.ndarray | None]:
        """The mesh primitive, and its .wo3 per-triangle material indices
        (which choose among a bsdf list: _split_by_bsdf), or None."""
        file, full, fwhere = self._file(p, "mesh", where)
        smooth = self.flag(p, "smooth", False)  # TriangleMesh.cpp defaults
        if self.flag(p, "backface_culling", False):
            self.diags.add("approximated", "backface_culling dropped", self.loc(p, "backface_culling"),
                           formats=(FORMAT,))
        recompute = self.flag(p, "recompute_normals", False)
        lower = file.lower()
        try:
            if lower.endswith(".wo3"):
                from ...assets.wo3 import read_wo3
                arrays, fmt = read_wo3(full), "wo3"
            elif lower.endswith(".obj"):
                from ...assets.obj import read_obj
                arrays, fmt = read_obj(full), "obj"
            else:
                raise SceneError(f"mesh file '{file}': only .wo3 and .obj are read", fwhere)
        except SceneError as e:
            raise SceneError(e.message, e.loc or fwhere) from None
        except (OSError, ValueError) as e:
            raise SceneError(f"mesh file '{file}': {e}", fwhere) from None
        arrays = dict(arrays)
        if not smooth or recompute:
            # smooth false: facet normals (TriangleMesh.cpp); recompute: new smooth normals
            arrays["normals"] = None
            if smooth and recompute:
                self.diags.add("approximated", "recompute_normals: the renderer's own vertex normals "
                               "are used instead", self.loc(p, "recompute_normals"), formats=(FORMAT,))
        face_ids = arrays.pop("face_ids", None) if fmt == "wo3" else None
        mesh = S.MeshData(**{k: arrays.get(k) for k in S.MeshData._FIELDS},
                          source_file=file, source_format=fmt)
        n = len(mesh.positions)
        idx = np.asarray(mesh.indices, int).reshape(-1, 3)
        if idx.size and (idx.max() >= n or idx.min() < 0):
            raise SceneError(f"mesh file '{file}': index {int(idx.max())} out of range for {n} points", fwhere)
        return S.TriangleMesh(transform=m, mesh=mesh), face_ids

    @staticmethod
    def _mesh_area(shape: S.TriangleMesh) -> float:
        pos = np.asarray(shape.mesh.positions, float) @ shape.transform[:3, :3].T
        idx = np.asarray(shape.mesh.indices, int).reshape(-1, 3)
        return float(0.5 * np.linalg.norm(np.cross(pos[idx[:, 1]] - pos[idx[:, 0]],
                                                   pos[idx[:, 2]] - pos[idx[:, 0]]), axis=1).sum())

    def _curves(self, p: JObject, m: np.ndarray, where) -> S.Shape:
        """Curves.cpp: uniform quadratic b-splines (BSpline::quadratic) whose
        node `w` is a radius (intersectHalfCylinder hits within `w` of the
        axis), read from .fiber or .hair (CurveIO.cpp load); the transform's
        average scale scales the radii (prepareForRender)."""
        bsdf_given = "bsdf" in p
        file, full, fwhere = self._file(p, "curves", where)
        lower = file.lower()
        if not lower.endswith((".fiber", ".hair", ".obj")):
            # CurveIO.cpp load: nothing else is read (the curves stay empty)
            raise SceneError(f"curves file '{file}': Tungsten reads .fiber, .hair and .obj curve files", fwhere)
        try:
            if lower.endswith(".fiber"):
                data = curves_io.read_fiber(full, f"curves file '{file}'")
                radii = data["widths"]
                if data["ignored"]:
                    self.diags.add("dropped", f"curves file '{file}': attributes {', '.join(data['ignored'])} are "
                                   "not read (nor by Tungsten: CurveIO.cpp loadFiber)", fwhere, "note",
                                   formats=(FORMAT,))
            elif lower.endswith(".obj"):
                data = curves_io.read_obj_curves(full, f"curves file '{file}'")
                radii = data["widths"]
            else:
                data = curves_io.read_cyhair(full, f"curves file '{file}'")
                # CurveIO.cpp loadHair: the node w is the file's thickness as it is
                radii = np.broadcast_to(np.asarray(data["thickness"], np.float64), (len(data["points"]),)).copy()
                if data["colors"] is not None or data["transparency"]:
                    self.diags.add("dropped", f"curves file '{file}': per-point colours/transparency not kept",
                                   fwhere, formats=(FORMAT,))
        except SceneError as e:
            raise SceneError(e.message, e.loc or fwhere) from None
        points, offsets = data["points"], data["offsets"]
        counts = np.diff(offsets)
        if (counts < 3).any():
            # a quadratic segment needs 3 nodes: Curves.cpp prepareForRender
            # makes no segment of a shorter curve (it is not drawn)
            short = counts < 3
            self.diags.add("dropped", f"curves file '{file}': {int(short.sum())} curve(s) of fewer than 3 nodes "
                           f"(the first: curve {int(np.argmax(short))}) are not drawn by Tungsten; dropped", fwhere,
                           formats=(FORMAT,))
            keep = np.repeat(~short, counts)
            points = points[keep]
            if radii is not None:
                radii = radii[keep]
            counts = counts[~short]
            offsets = np.concatenate([[0], np.cumsum(counts)])
            if not len(counts):
                raise SceneError(f"curves file '{file}': no curve of 3 nodes or more", fwhere)
        if "curve_thickness" in p:  # Curves.cpp loadCurves: overrides every node
            radii = np.full(len(points), self.num(p, "curve_thickness", 0.01))
        elif radii is None:
            radii = np.full(len(points), 0.01)
            self.diags.add("invalid-value", f"curves file '{file}' has no width: 0.01 (Tungsten's curve_thickness "
                           "default) is used", fwhere, formats=(FORMAT,))
        if self.flag(p, "curve_taper", False):
            # loadCurves: w *= 1 - (k - 0.5)/(n - 1) at node k of an n-node curve
            k = np.arange(len(points)) - np.repeat(offsets[:-1], counts)
            radii = radii * (1.0 - (k - 0.5) / np.repeat(counts - 1, counts))
        sub = self.num(p, "subsample", 0.0)
        if sub > 0:
            # prepareForRender skips each curve with probability `subsample`
            # (its own random sequence: the same fraction, other curves, here)
            keep = np.random.default_rng(0).random(len(counts)) >= sub
            idx = np.repeat(keep, counts)
            points, radii, offsets = points[idx], radii[idx], np.concatenate([[0], np.cumsum(counts[keep])])
            self.diags.add("approximated", f"curves subsample {sub}: {int((~keep).sum())} of {len(keep)} curves "
                           "dropped at random (not Tungsten's random choice)", self.loc(p, "subsample"),
                           formats=(FORMAT,))
        mode = self.string(p, "mode", "half_cylinder")
        # Curves.cpp intersectionInfo: cylinder and half_cylinder have the
        # tube's normal; bcsdf_cylinder faces the ray (pbrt's flat); ribbon
        # twists along random minimum-torsion normals (CurveIO initializeRandomNormals).
        types = {"half_cylinder": "cylinder", "cylinder": "cylinder", "bcsdf_cylinder": "flat", "ribbon": "flat"}
        if mode not in types:
            raise SceneError(f"curves: unknown mode \"{mode}\" (Tungsten has {', '.join(types)})",
                             self.vloc(p, "mode"))
        if mode == "ribbon":
            self.diags.add("approximated", "curves mode ribbon: Tungsten's random ribbon normals are not kept; "
                           "written as ray-facing flat curves", self.loc(p, "mode"), formats=(FORMAT,))
        if not bsdf_given:
            self.diags.add("approximated", "curves without a bsdf: Tungsten renders them with its hair BCSDF "
                           "(Curves.cpp); the default lambert is used", where, formats=(FORMAT,))
        return S.Curves(transform=m, points=np.asarray(points, np.float64), basis="bspline", degree=2,
                        curve_type=types[mode], curve_offsets=np.asarray(offsets, np.int64),
                        widths=2.0 * np.asarray(radii, np.float64), width0=float(2 * radii[0]),
                        width1=float(2 * radii[0]))

    def _environment(self, p, ptype, m, emission, power, name, where):
        p.take("sample")
        if ptype == "skydome":
            # Skydome.cpp: a Hosek-Wilkie sky; its sun direction is the
            # transform's +y (up is the world +y).
            turbidity = self.num(p, "turbidity", 3.0)
            p.take("temperature"), p.take("gamma_scale"), p.take("intensity")
            sun = m[:3, 1] / (np.linalg.norm(m[:3, 1]) or 1.0)
            self.diags.add("approximated", "skydome: temperature, gamma_scale and intensity are "
                           "Tungsten's own controls; a Hosek-Wilkie sky with the same sun is used",
                           where, formats=(FORMAT,))
            self.scene.lights.append(L.SkyLight(name=name, direction=tuple(sun), turbidity=turbidity,
                                                up=(0.0, 1.0, 0.0)))
            return
        if ptype == "infinite_sphere_cap":
            self.diags.add("unsupported", "infinite_sphere_cap kept as an unknown light", where,
                           formats=(FORMAT,))
            self.scene.lights.append(L.UnknownLight(name=name, transform=m, type=ptype, source_format=FORMAT,
                                                    params={k: p.take(k) for k in list(p)}))
            return
        rot = m.copy()
        rot[:3, 3] = 0
        light = L.EnvironmentLight(name=name, transform=rot @ X.ENV_FROM_CANONICAL)
        value = emission
        if power is not None:
            value = self._scaled(power, 1 / (4 * math.pi), p, "power")  # InfiniteSphere.cpp: INV_FOUR_PI
        if isinstance(value, T.TextureRef):
            tex = self.scene.textures.pop(value.name)
            light.filename, light.encoding = tex.filename, tex.encoding
            light.scale = tex.scale
        elif value is not None:
            light.radiance = value
        self.scene.lights.append(light)

    # ------------------------------------------------------------ camera etc.
    def camera(self, c: JObject) -> None:
        o = self.scene.options
        ctype = self.string(c, "type", "pinhole")
        res = self.vec(c, "resolution", 2)
        if res is not None:
            o.film.width, o.film.height = int(res[0]), int(res[1])
        else:
            o.film.width, o.film.height = 1000, 563  # Camera.cpp default resolution
        tm = self.string(c, "tonemap", "gamma")
        o.params["tungsten:camera.tonemap"] = tm
        if tm not in ("linear", "gamma"):
            self.diags.add("dropped", f"tonemap '{tm}' applies to Tungsten's LDR output only; "
                           "the image is kept linear", self.loc(c, "tonemap"), severity="note",
                           formats=(FORMAT,))
        filt = self.string(c, "reconstruction_filter", "tent")
        # ReconstructionFilter.hpp eval(): x in pixels
        filters = {
            "tent": cam.PixelFilter(kind="triangle", radius=(1.0, 1.0)),
            "box": cam.PixelFilter(kind="box", radius=(0.5, 0.5)),
            "gaussian": cam.PixelFilter(kind="gaussian", radius=(2.0, 2.0), sigma=0.5),  # exp(-2 x^2)
            "mitchell_netravali": cam.PixelFilter(kind="mitchell", radius=(2.0, 2.0), b=1 / 3, c=1 / 3),
            "catmull_rom": cam.PixelFilter(kind="mitchell", radius=(2.0, 2.0), b=0.0, c=0.5),
            "lanczos": cam.PixelFilter(kind="lanczos", radius=(2.0, 2.0), tau=2.0),
        }
        if filt in filters:
            o.filter = filters[filt]
        else:
            o.filter = cam.PixelFilter(kind="box", radius=(0.5, 0.5))
            self.diags.add("approximated", f"filter '{filt}' read as a box of one pixel",
                           self.loc(c, "reconstruction_filter"), formats=(FORMAT,))
        medium = self.medium_ref(c, "medium")
        m = self.transform(c)
        # Camera.cpp: after reading the transform, setRight(-right); the
        # pinhole's image x grows along that negated right (PinholeCamera.cpp
        # sampleDirection: localD.x from -1 at the left). So the resulting
        # matrix is already the canonical camera-to-world (+x image right,
        # +y up, +z forward).
        m = m.copy()
        m[:3, 0] = -m[:3, 0]
        for ccol in range(3):
            m[:3, ccol] /= np.linalg.norm(m[:3, ccol]) or 1.0
        camera = cam.Camera(transform=m, medium=medium)
        # PinholeCamera.cpp: the image plane spans [-1, 1] in x at distance
        # 1/tan(fov/2): fov is horizontal. Default 60.
        camera.fov = self.num(c, "fov", 60.0)
        camera.fov_axis = "x"
        if ctype == "thinlens":
            camera.focus_distance = self.num(c, "focus_distance", 1.0)
            camera.lens_radius = self.num(c, "aperture_size", 0.001)
            for k in ("cateye", "focus_pivot", "aperture"):
                if k in c:
                    c.take(k)
                    self.diags.add("approximated", f"thinlens {k} dropped", self.loc(c, k), formats=(FORMAT,))
        elif ctype == "equirectangular":
            camera.projection = "spherical"
        elif ctype != "pinhole":
            self.diags.add("approximated", f"camera '{ctype}' read as a pinhole", self.loc(c, "type"),
                           formats=(FORMAT,))
        o.camera = camera

    def integrator(self, i: JObject) -> None:
        o = self.scene.options
        itype = self.string(i, "type", "path_tracer")
        kinds = {"path_tracer": "volpath", "bidirectional_path_tracer": "bdpt",
                 "light_tracer": "lightpath", "kelemen_mlt": "mlt", "multiplexed_mlt": "mlt",
                 "reversible_jump_mlt": "mlt", "photon_map": "sppm", "progressive_photon_map": "sppm"}
        if itype not in kinds:
            raise SceneError(f"unknown integrator '{itype}'", self.vloc(i, "type"))
        o.integrator.kind = kinds[itype]
        o.params["tungsten:integrator.type"] = itype
        # TraceSettings.hpp: max_bounces 64. PathTracer.cpp/TraceBase.cpp: with
        # max_bounces 1 only emitters seen by the camera count, light sampling
        # needs bounce < max_bounces - 1: it counts path segments (Mitsuba's
        # max_depth), one more than the canonical (pbrt) bounce count.
        o.integrator.max_depth = int(self.num(i, "max_bounces", 64)) - 1
        for k in INTEGRATOR_KEYS:
            if k in i:
                o.params[f"tungsten:integrator.{k}"] = i.take(k)

    def renderer(self, r: JObject) -> None:
        o = self.scene.options
        # RendererSettings.hpp: spp 32; `stratified_sampler` (default true)
        # selects its Sobol sampler, otherwise uniform random
        o.sampler.spp = int(self.num(r, "spp", 32))
        o.sampler.kind = "sobol" if self.flag(r, "stratified_sampler", True) else "independent"
        for k in RENDERER_KEYS:
            if k in r:
                o.params[f"tungsten:renderer.{k}"] = r.take(k)
        o.film.filename = o.params.get("tungsten:renderer.hdr_output_file") or \
            o.params.get("tungsten:renderer.output_file")

    # ------------------------------------------------------------ driver
    def read(self) -> Scene:
        try:
            with open(self.path, "rb") as f:
                raw = f.read()
        except OSError as e:
            raise SceneError(f"cannot read '{self.path}': {e.strerror}") from None
        try:
            text = raw.decode("utf-8")
        except UnicodeDecodeError as e:
            line = raw.count(b"\n", 0, e.start) + 1
            col = e.start - (raw.rfind(b"\n", 0, e.start) + 1) + 1
            raise SceneError(f"file is not valid UTF-8 (byte 0x{raw[e.start]:02x})",
                             SourceLoc(self.path, line, col)) from None
        doc, self.lines, dups = parse(text, self.path)
        for off, key in dups:
            self.diags.add("duplicate", f"key \"{key}\" given twice; Tungsten uses the first",
                           self.lines.loc(off), formats=(FORMAT,))
        root = self.obj(doc, "scene", self.lines.loc(0))
        for key, fn in (("media", self.medium), ("bsdfs", self.bsdf)):
            items = root.take(key)
            if items is None:
                continue
            if not isinstance(items, list):
                raise SceneError(f"\"{key}\": expected an array", self.vloc(root, key))
            for it in items:
                fn(self.obj(it, key, self.lines.loc(getattr(items, "pos", 0))))
        prims = root.take("primitives")
        if prims is not None:
            if not isinstance(prims, list):
                raise SceneError("\"primitives\": expected an array", self.vloc(root, "primitives"))
            for it in prims:
                self.primitive(self.obj(it, "primitive", self.vloc(root, "primitives")))
        for key, fn in (("camera", self.camera), ("integrator", self.integrator), ("renderer", self.renderer)):
            v = root.take(key)
            if v is not None:
                fn(self.obj(v, key, self.vloc(root, key)))
            elif key == "camera":
                self.camera(JObject(0))
        for o in self.objects:
            for k in o.unused():
                self.diags.add("unused-parameter", f"\"{k}\" is not used", self.lines.loc(o.key_pos[k]),
                               formats=(FORMAT,))
        return self.scene


def read(path: str, diagnostics: Diagnostics | None = None) -> Scene:
    return _Reader(path, diagnostics if diagnostics is not None else Diagnostics()).read()
