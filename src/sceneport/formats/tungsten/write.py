"""Tungsten JSON writer: the canonical Scene as a Tungsten scene document.

The inverse of read.py, with the same source facts (tunabrain/tungsten
src/core). Transforms are written as 16 row-major numbers (JsonPtr.cpp
accepts them for every primitive and the camera), which is exact for any
matrix; the camera is written as position/look_at/up when that is exact.
Meshes are written as .wo3 next to the scene, one file per distinct mesh.
Instances use Tungsten's `instances` primitive where it holds them (rotation
and translation only, no emission, 256 masters) and are expanded into
primitives sharing the .wo3 files otherwise (`_Writer.instances`). What
Tungsten cannot hold gets a diagnostic.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import replace

import numpy as np

from ...assets import curves as curves_io
from ...diagnostics import Diagnostics
from ...output import Output
from ...scene import lights as L
from ...scene import materials as M
from ...scene import media as MD
from ...scene import shapes as S
from ...scene import textures as T
from ...scene.scene import Scene
from ...scene.spectra import RGB, Blackbody, NamedSpectrum, SampledSpectrum, blackbody_rgb, sampled_luminance
from . import transform as X

FORMAT = "tungsten"
TUNGSTEN_METALS = {"Ag", "Al", "Au", "Cu", "MgO", "TiO2"}  # ComplexIorData.hpp names we have spectra for
INTEGRATORS = {"path": "path_tracer", "volpath": "path_tracer", "bdpt": "bidirectional_path_tracer",
               "lightpath": "light_tracer", "mlt": "kelemen_mlt", "sppm": "progressive_photon_map"}


def _num(x) -> float:
    x = float(x)
    return 0.0 if abs(x) < 1e-15 else x


def _matrix(m: np.ndarray) -> list[float]:
    return [_num(v) for v in np.asarray(m, dtype=np.float64).reshape(-1)]  # row-major


class _Writer:
    def __init__(self, scene: Scene, out: Output, diagnostics: Diagnostics, main_name: str):
        self.scene = scene
        self.out = out
        self.diags = diagnostics
        self.main_name = main_name
        self.asset_dir = os.path.dirname(main_name)
        self.copied: dict[str, str] = {}
        # one .wo3 per distinct MeshData (api.write's share_meshes makes equal
        # meshes one object); Tungsten drops reverse_orientation, so the mesh
        # alone is the key. The mesh is kept in the value so that its id is
        # not reused by another while the writer runs.
        self.mesh_files: dict[int, tuple[S.MeshData, str]] = {}

    def note(self, code: str, message: str, severity: str = "warning") -> None:
        self.diags.add(code, message, severity=severity, formats=(FORMAT,))

    # ------------------------------------------------------------ values
    def spectrum(self, v, what: str):
        if isinstance(v, bool):
            return float(v)
        if isinstance(v, (int, float, np.floating, np.integer)):
            return _num(v)
        if isinstance(v, RGB):
            return [_num(v.r), _num(v.g), _num(v.b)]
        if isinstance(v, Blackbody):
            self.note("approximated", f"{what}: blackbody {v.kelvin} K written as its RGB colour")
            c = blackbody_rgb(v.kelvin)
            return [_num(c.r), _num(c.g), _num(c.b)]
        if isinstance(v, SampledSpectrum):
            self.note("approximated", f"{what}: sampled spectrum written as its luminance")
            return _num(sampled_luminance(v))
        if isinstance(v, NamedSpectrum):
            self.note("approximated", f"{what}: named spectrum '{v.name}' written as 1")
            return 1.0
        self.note("dropped", f"{what}: value {v!r:.40} cannot be written; 1 used")
        return 1.0

    def value(self, v, what: str):
        if isinstance(v, T.TextureRef):
            return self.texture(v.name, what)
        return self.spectrum(v, what)

    def scalar(self, v, what: str):
        val = self.value(v, what)
        if isinstance(val, list):
            self.note("approximated", f"{what}: a colour where Tungsten takes one number; the mean is used")
            return _num(sum(val) / 3)
        return val

    def texture(self, name: str, what: str):
        t = self.scene.textures.get(name)
        if isinstance(t, T.ImageTexture):
            mp = t.mapping
            if mp.kind != "uv" or (mp.su, mp.sv, mp.du, mp.dv) != (1.0, 1.0, 0.0, 0.0):
                self.note("approximated", f"{what}: texture '{name}': uv transform dropped (Tungsten bitmaps "
                          "have none)")
            if t.invert:
                self.note("dropped", f"{what}: texture '{name}': invert dropped")
            # file type and encoding made exact for Tungsten (passes/textures.py)
            from ...passes.textures import image_texture_for_target
            t = image_texture_for_target(t, "tungsten", self.out, self.diags, self.scene.base_dir, self.copied)
            # named relative to the scene file, which may sit in a subfolder
            d = {"type": "bitmap", "file": os.path.relpath(t.filename, self.asset_dir or ".").replace(os.sep, "/"),
                 "gamma_correct": t.encoding == "srgb", "interpolate": t.filter != "point",
                 "clamp": t.wrap == "clamp"}
            if t.encoding.startswith("gamma"):
                self.note("approximated", f"{what}: texture '{name}': {t.encoding} written as sRGB")
                d["gamma_correct"] = True
            if t.scale != 1.0:
                d["scale"] = _num(t.scale)
            return d
        if isinstance(t, T.CheckerboardTexture):
            # read.py: Tungsten's off colour is the even cells (canonical tex1)
            d = {"type": "checker", "on_color": self.value(t.tex2, what), "off_color": self.value(t.tex1, what),
                 "res_u": _num(t.mapping.su), "res_v": _num(t.mapping.sv)}
            if t.mapping.du or t.mapping.dv or t.dimension != 2:
                self.note("approximated", f"{what}: checkerboard offset or 3D checks dropped")
            return d
        if isinstance(t, T.ConstantTexture):
            return self.value(t.value, what)
        if isinstance(t, T.ProceduralTexture) and t.source_format == FORMAT:
            return {"type": t.type, **t.params}
        if isinstance(t, T.ProceduralTexture):
            from ...passes.procedural import bake_planar, fallback
            img = bake_planar(t, 256)
            if img is not None:  # dots, bilerp, uv: baked over the uv square, as for Mitsuba
                from ...assets.images import write_image
                rel = self.out.unique(os.path.join(self.asset_dir, "textures", f"{name}-baked.exr"))
                write_image(self.out.path(rel), img)
                self.note("approximated", f"{what}: {t.source_format} procedural '{t.type}' baked into {rel} "
                          "(256x256 over the uv square)")
                return {"type": "bitmap", "file": os.path.relpath(rel, self.asset_dir or ".").replace(os.sep, "/"),
                        "gamma_correct": False, "interpolate": True, "clamp": False}
            fb = fallback(t, FORMAT)
            if fb is not None and isinstance(fb[0], T.ConstantTexture):  # a solid noise's mean
                self.note(fb[1], f"{what}: {fb[2]}")
                return self.value(fb[0].value, what)
        if isinstance(t, T.ScaleTexture) and not isinstance(t.scale, T.TextureRef) \
                and isinstance(t.tex, T.TextureRef):
            inner = self.texture(t.tex.name, what)
            if isinstance(inner, dict) and inner.get("type") == "bitmap" and isinstance(t.scale, (int, float)):
                inner["scale"] = _num(inner.get("scale", 1.0) * t.scale)
                return inner
        self.note("approximated", f"{what}: texture '{name}' ({type(t).__name__}) has no Tungsten form; "
                  "0.5 used")
        return 0.5

    def asset(self, filename: str) -> str:
        """Copy a file the scene uses into the output folder; its new name."""
        src = filename if os.path.isabs(filename) else os.path.join(self.scene.base_dir, filename)
        if src in self.copied:
            return self.copied[src]
        rel = filename if not os.path.isabs(filename) and not filename.startswith("..") \
            else os.path.join("textures", os.path.basename(filename))
        rel = self.out.unique(os.path.join(self.asset_dir, rel))
        if os.path.exists(src):
            self.out.copy(src, rel)
        else:
            self.note("missing-file", f"'{filename}' does not exist; referenced as is")
        name = os.path.relpath(rel, self.asset_dir or ".").replace(os.sep, "/")
        self.copied[src] = name
        return name

    # ------------------------------------------------------------ bsdfs
    def roughness(self, r: M.Roughness, d: dict, what: str) -> None:
        au, av = r.alpha_u, r.alpha_v
        if au != av:
            self.note("approximated", f"{what}: anisotropic roughness written as alpha_u (Tungsten is isotropic)")
        if r.remap is not None:
            self.note("approximated", f"{what}: a {r.remap}-remapped roughness texture written as alpha")
        d["roughness"] = self.scalar(au, what)
        d["distribution"] = r.distribution if r.distribution in ("ggx", "beckmann") else "ggx"

    def bsdf(self, name: str, m: M.Material) -> dict:
        what = f"material '{name}'"
        d: dict = {"name": name}
        if m.bump is not None:
            d["bump"] = self.scalar(m.bump, what)
        if m.normal_map:
            self.note("dropped", f"{what}: normal map dropped (Tungsten has bump maps only)")
        if isinstance(m, M.Diffuse):
            sigma = m.sigma
            if isinstance(sigma, T.TextureRef) or sigma:
                d["type"] = "oren_nayar"
                # OrenNayarBsdf.cpp: sigma (radians) = roughness / sqrt(2)
                d["roughness"] = _num(math.radians(sigma) * math.sqrt(2.0)) if not isinstance(
                    sigma, T.TextureRef) else self.scalar(sigma, what)
            else:
                d["type"] = "lambert"
            d["albedo"] = self.value(m.reflectance, what)
        elif isinstance(m, M.Dielectric):
            if not isinstance(m.eta, (int, float)):
                self.note("approximated", f"{what}: spectral eta written as 1.5")
            d["ior"] = _num(m.eta) if isinstance(m.eta, (int, float)) else 1.5
            if m.thin:
                d["type"] = "thinsheet"
                if not m.roughness.is_smooth:
                    self.note("approximated", f"{what}: rough thin dielectric written smooth")
            elif m.roughness.is_smooth:
                d["type"] = "dielectric"
            else:
                d["type"] = "rough_dielectric"
                self.roughness(m.roughness, d, what)
            refl, trans = m.reflectance, m.transmittance
            if trans == 0 and not m.thin:
                d["enable_refraction"] = False
                trans = refl
            if refl != trans:
                self.note("approximated", f"{what}: separate reflection and transmission scales written as "
                          "one albedo")
            if refl != 1.0:
                d["albedo"] = self.value(refl, what)
        elif isinstance(m, M.Conductor):
            smooth = m.roughness.is_smooth
            if m.reflectance is not None and m.eta is None:
                if smooth:
                    d["type"] = "mirror"
                    d["albedo"] = self.value(m.reflectance, what)
                else:
                    d["type"] = "rough_conductor"
                    d["material"] = "Ag"
                    d["albedo"] = self.value(m.reflectance, what)
                    self.roughness(m.roughness, d, what)
                    self.note("approximated", f"{what}: rough metal of given reflectance written as silver "
                              "tinted by it")
            else:
                d["type"] = "conductor" if smooth else "rough_conductor"
                self.metal(m.eta, m.k, d, what)
                if not smooth:
                    self.roughness(m.roughness, d, what)
        elif isinstance(m, M.CoatedDiffuse):
            d["type"] = "plastic" if m.roughness.is_smooth else "rough_plastic"
            d["ior"] = _num(m.eta) if isinstance(m.eta, (int, float)) else 1.5
            d["albedo"] = self.value(m.diffuse, what)
            if isinstance(m.thickness, (int, float)) and m.thickness != 1.0 and m.model == "mitsuba-plastic":
                d["thickness"] = _num(m.thickness)
            if not m.roughness.is_smooth:
                self.roughness(m.roughness, d, what)
            if m.specular != 1.0:
                self.note("approximated", f"{what}: specular scale {m.specular!r:.20} dropped")
            if m.model not in ("mitsuba-plastic",):
                self.note("approximated", f"{what}: {m.model} coated diffuse written as Tungsten's plastic",
                          "note")
        elif isinstance(m, M.Mix):
            # MixedBsdf.cpp: ratio weights bsdf0; canonical amount weights materials[1]
            d["type"] = "mixed"
            d["bsdf0"], d["bsdf1"] = m.materials[1], m.materials[0]
            d["ratio"] = self.scalar(m.amount, what)
        elif isinstance(m, M.TwoSided):
            # Tungsten shades both sides (enable_two_sided_shading)
            inner = self.scene.materials.get(m.front)
            d = self.bsdf(name, inner) if inner is not None else {"name": name, "type": "lambert"}
            if m.back and m.back != m.front:
                self.note("approximated", f"{what}: a different back material dropped")
        elif isinstance(m, M.Interface):
            d["type"] = "forward"
        elif isinstance(m, M.DiffuseTransmission):
            d["type"] = "diffuse_transmission"
            d["albedo"] = self.value(m.reflectance, what)
            d["transmittance"] = self.scalar(m.transmittance, what)
            self.note("approximated", f"{what}: diffuse transmission written with Tungsten's single albedo",
                      "note")
        elif isinstance(m, M.Principled):
            metallic = m.metallic if isinstance(m.metallic, (int, float)) else 0.0
            r = m.roughness if isinstance(m.roughness, (int, float)) else 0.5
            alpha = _num(max(r * r, 1e-3))  # Burley: alpha = roughness^2
            if metallic >= 0.5:
                d.update(type="rough_conductor", material="Ag", albedo=self.value(m.base_color, what),
                         roughness=alpha, distribution="ggx")
            else:
                d.update(type="rough_plastic", ior=_num(m.eta) if isinstance(m.eta, (int, float)) else 1.5,
                         albedo=self.value(m.base_color, what), roughness=alpha, distribution="ggx")
            self.note("approximated", f"{what}: principled written as Tungsten's {d['type']}")
        elif isinstance(m, M.Hair):
            self.hair(m, d, what)
        elif isinstance(m, M.Unknown) and m.source_format == FORMAT:
            d["type"] = m.type
            d.update(m.params)
        else:
            d.update(type="lambert", albedo=0.5)
            self.note("approximated", f"{what}: {type(m).__name__} has no Tungsten bsdf; grey lambert written")
        return d

    def hair(self, m: M.Hair, d: dict, what: str) -> None:
        """Tungsten `hair` (src/core/bsdfs/HairBcsdf.cpp, d'Eon et al. 2011):
        sigma_a = melanin_concentration * lerp(eumelanin, pheomelanin,
        melanin_ratio), the same per-radius coefficients as pbrt; one
        `roughness` for both directions; the index fixed at 1.55."""
        from ..hair import TUNGSTEN_ETA, constant_sigma_a, tungsten_azimuthal_matches, tungsten_roughness
        d["type"] = "hair"
        d["scale_angle"] = self.scalar(m.alpha, what)
        if m.sigma_a is None and m.reflectance is None and all(
                isinstance(x, (int, float)) for x in (m.eumelanin, m.pheomelanin)):
            total = float(m.eumelanin) + float(m.pheomelanin)
            d["melanin_concentration"] = _num(total)
            d["melanin_ratio"] = _num(float(m.pheomelanin) / total) if total else 0.0
        else:
            sa = constant_sigma_a(m)
            if sa is None:
                self.note("approximated", f"{what}: textured hair absorption written as pbrt's default "
                          "(eumelanin 1.3)")
                d.update(melanin_concentration=1.3, melanin_ratio=0.0)
            else:
                d["sigma_a"] = self.spectrum(sa, what)
        bm = m.beta_m if isinstance(m.beta_m, (int, float)) else 0.3
        if not isinstance(m.beta_m, (int, float)):
            self.note("approximated", f"{what}: textured beta_m written as 0.3")
        d["roughness"] = _num(tungsten_roughness(bm))
        if not tungsten_azimuthal_matches(m):
            self.note("approximated", f"{what}: Tungsten's azimuthal roughness follows the longitudinal one "
                      f"(beta_n {m.beta_n} not kept)")
        if not (isinstance(m.eta, (int, float)) and abs(float(m.eta) - TUNGSTEN_ETA) < 1e-6):
            self.note("approximated", f"{what}: Tungsten's hair index is fixed at 1.55 (eta {m.eta} not kept)")

    def metal(self, eta, k, d: dict, what: str) -> None:
        if isinstance(eta, NamedSpectrum) and eta.name.startswith("metal-") and eta.name.endswith("-eta"):
            metal = eta.name[len("metal-"):-len("-eta")]
            if metal not in TUNGSTEN_METALS:
                self.note("approximated", f"{what}: metal '{metal}' is not in Tungsten's table; Cu written")
                metal = "Cu"
            d["material"] = metal
            return
        if isinstance(eta, (RGB, int, float)) and isinstance(k, (RGB, int, float)):
            d["eta"] = self.spectrum(eta, what) if isinstance(eta, RGB) else [_num(eta)] * 3
            d["k"] = self.spectrum(k, what) if isinstance(k, RGB) else [_num(k)] * 3
            return
        self.note("approximated", f"{what}: conductor spectra written as copper")
        d["material"] = "Cu"

    # ------------------------------------------------------------ primitives
    def emission(self, s: S.Shape, d: dict, area_known: bool) -> None:
        e = s.emission
        if e is None:
            return
        what = f"shape '{s.name or type(s).__name__}'"
        if e.two_sided:
            self.note("approximated", f"{what}: two-sided emission written one-sided (Tungsten quads emit "
                      "from their front)")
        if e.filename:
            self.note("dropped", f"{what}: emission image dropped")
        if e.power is not None:
            # Primitive.cpp: radiance = power / (pi area); canonical power is
            # the luminance of that total, so the colour is normalised.
            c = e.radiance if isinstance(e.radiance, RGB) else RGB(1.0, 1.0, 1.0)
            y = c.luminance() or 1.0
            d["power"] = self.spectrum(c.scaled(e.power * e.scale / y), what)
            return
        val = self.value(e.radiance, what)
        if e.scale != 1.0:
            val = [_num(x * e.scale) for x in val] if isinstance(val, list) else (
                _num(val * e.scale) if isinstance(val, float) else val)
        d["emission"] = val

    def primitive(self, s: S.Shape, bsdf_name: dict) -> dict | None:
        what = f"shape '{s.name or type(s).__name__}'"
        d: dict = {}
        if s.name:
            d["name"] = s.name
        m = np.asarray(s.transform, dtype=np.float64)
        if s.reverse_orientation:
            self.note("approximated", f"{what}: reverse orientation dropped")
        if s.transform_end is not None:
            self.note("dropped", f"{what}: motion blur dropped")
        if isinstance(s, S.Rectangle):
            d["type"], m = "quad", m @ np.linalg.inv(X.QUAD_FROM_RECTANGLE)
        elif isinstance(s, S.Cube):
            d["type"], m = "cube", m @ np.linalg.inv(X.CUBE_FROM_CANONICAL)
        elif isinstance(s, S.Sphere):
            if s.z_min is not None or s.z_max is not None or s.phi_max != 360.0:
                self.note("approximated", f"{what}: partial sphere written whole")
            d["type"], m = "sphere", m @ np.diag([s.radius, s.radius, s.radius, 1.0])
        elif isinstance(s, S.Disk):
            if s.inner_radius or s.phi_max != 360.0:
                self.note("approximated", f"{what}: annulus or partial disk written whole")
            shift = np.eye(4)
            shift[2, 3] = s.height
            d["type"] = "disk"
            m = m @ shift @ np.linalg.inv(X.DISK_FROM_CANONICAL) @ np.diag([s.radius, s.radius, s.radius, 1.0])
        elif isinstance(s, S.Cylinder):
            if s.phi_max != 360.0:
                self.note("approximated", f"{what}: partial cylinder written whole")
            shift = np.eye(4)
            shift[2, 3] = 0.5 * (s.z_min + s.z_max)
            d["type"], d["capped"] = "cylinder", False
            m = m @ shift @ np.linalg.inv(X.DISK_FROM_CANONICAL) @ np.diag(
                [2 * s.radius, s.z_max - s.z_min, 2 * s.radius, 1.0])
        elif isinstance(s, S.TriangleMesh):
            d["type"] = "mesh"
            d["file"] = self.mesh(s)
            d["smooth"] = s.mesh.normals is not None
        elif isinstance(s, S.Curves):
            d["type"] = "curves"
            d["file"] = self.curves(s, what)
            # Curves.cpp intersectionInfo: "cylinder" has the tube's normal,
            # "bcsdf_cylinder" faces the ray as pbrt's flat curves do.
            d["mode"] = "cylinder" if s.curve_type == "cylinder" else "bcsdf_cylinder"
            if s.curve_type == "ribbon":
                self.note("approximated", f"{what}: a ribbon's normals cannot be given to Tungsten; written as "
                          "ray-facing curves (bcsdf_cylinder)")
        elif isinstance(s, S.UnknownShape) and s.source_format == FORMAT:
            d["type"] = s.type
            d.update(s.params)
        else:
            self.note("dropped", f"{what}: {type(s).__name__} has no Tungsten primitive")
            return None
        d["transform"] = _matrix(m)
        if s.material is not None:
            mat = self.scene.materials.get(s.material)
            if mat is None:
                self.note("undefined-reference", f"{what}: material '{s.material}' is not defined; lambert used")
            else:
                d["bsdf"] = bsdf_name[s.material]
        if s.alpha is not None:
            # TransparencyBsdf.cpp: `alpha` is the opacity over a `base` bsdf
            d["bsdf"] = {"type": "transparency", "alpha": self.scalar(s.alpha, what),
                         **({"base": d["bsdf"]} if "bsdf" in d else {})}
        self.emission(s, d, True)
        if s.media is not None:
            # only media that were written: Tungsten refuses an unknown name
            # (mitsuba-data's heterogeneous media are dropped, see medium())
            written = getattr(self, "written_media", None)
            if s.media.inside and (written is None or s.media.inside in written):
                d["int_medium"] = s.media.inside
            if s.media.outside and (written is None or s.media.outside in written):
                d["ext_medium"] = s.media.outside
        return d

    def mesh(self, s: S.TriangleMesh) -> str:
        from ...assets.wo3 import write_wo3
        if id(s.mesh) in self.mesh_files:
            return self.mesh_files[id(s.mesh)][1]
        stem = os.path.splitext(os.path.basename(s.mesh.source_file or s.name or "mesh"))[0] or "mesh"
        rel = self.out.unique(os.path.join(self.asset_dir, "meshes", stem + ".wo3"))
        mesh = s.mesh
        if mesh.tangents is not None:
            self.note("dropped", f"mesh '{stem}': tangents dropped", "note")
        write_wo3(self.out.path(rel), mesh.positions, mesh.indices, mesh.normals, mesh.uvs)
        self.mesh_files[id(mesh)] = (mesh, os.path.relpath(rel, self.asset_dir or ".").replace(os.sep, "/"))
        return self.mesh_files[id(mesh)][1]

    def instances(self, bsdf_name: dict) -> list[dict]:
        """The scene's instances. Tungsten has an `instances` primitive
        (src/core/primitives/Instance.cpp): a list of master primitives, and
        per instance a uint8 master `id` and a `transform` of which only the
        translation and rotation are kept (extractTranslationVec, a quaternion
        of extractRotation); masters never emit (powerToRadianceFactor is 0).
        Each shape of a group becomes one master, each canonical instance one
        Tungsten instance per shape. Instances with scale, shear or mirror,
        emissive shapes and masters past 256 are expanded into primitives that
        share the masters' .wo3 files."""
        sc = self.scene
        masters: list[dict] = []
        master_of: dict[tuple[str, int], int | None] = {}
        placed: list[dict] = []
        expanded: list[dict] = []
        for inst in sc.instances:
            group = sc.groups.get(inst.group)
            if group is None:
                self.note("undefined-reference", f"instance of undefined group '{inst.group}' dropped")
                continue
            if inst.transform_end is not None:
                self.note("dropped", f"instance of '{inst.group}': motion blur dropped")
            rigid = _is_rigid(inst.transform)
            for i, shape in enumerate(group.shapes):
                key = (inst.group, i)
                if rigid and shape.emission is None and (key in master_of or len(masters) < 256):
                    if key not in master_of:
                        p = self.primitive(shape, bsdf_name)
                        master_of[key] = None if p is None else len(masters)
                        if p is not None:
                            masters.append(p)
                    if master_of[key] is not None:
                        placed.append({"id": master_of[key], "transform": _matrix(inst.transform)})
                    continue
                world = replace(shape, transform=np.asarray(inst.transform) @ np.asarray(shape.transform))
                p = self.primitive(world, bsdf_name)
                if p is not None:
                    expanded.append(p)
        if expanded:
            self.note("approximated", f"{len(expanded)} instanced shape(s) written as separate primitives "
                      "sharing their mesh files (Tungsten instances keep only rotation and translation, "
                      "do not emit, and take at most 256 masters)", "note")
        out = expanded
        if placed:
            out = [{"type": "instances", "masters": masters, "instances": placed}] + expanded
        return out

    def curves(self, s: S.Curves, what: str) -> str:
        """A .fiber file of uniform quadratic b-splines whose node widths are
        radii (Tungsten src/core/io/CurveIO.cpp saveFiber, Curves.cpp)."""
        offsets = curves_io.offsets_of(s.points, s.curve_offsets)
        pts, widths, offsets, exact = curves_io.to_quadratic_bspline(
            s.points, curves_io.point_widths(s), offsets, s.basis, s.degree)
        if not exact:
            self.note("approximated", f"{what}: {s.basis} curves of degree {s.degree} written as Tungsten's "
                      "quadratic b-splines through 8 points per segment")
        stem = os.path.splitext(os.path.basename(s.name or "curves"))[0] or "curves"
        rel = self.out.unique(os.path.join(self.asset_dir, "curves", stem + ".fiber"))
        curves_io.write_fiber(self.out.path(rel), pts, 0.5 * widths, offsets)
        return os.path.relpath(rel, self.asset_dir or ".").replace(os.sep, "/")

    def light(self, light: L.Light) -> dict | None:
        what = f"light '{light.name or type(light).__name__}'"
        d: dict = {"name": light.name} if light.name else {}
        if isinstance(light, L.PointLight):
            # Point.cpp: intensity = power / (4 pi)
            d["type"] = "point"
            d["transform"] = _matrix(np.asarray(light.transform))
            if light.power is not None:
                c = light.intensity if isinstance(light.intensity, RGB) else RGB(1.0, 1.0, 1.0)
                d["power"] = self.spectrum(c.scaled(light.power / (c.luminance() or 1.0)), what)
            else:
                val = self.spectrum(light.intensity, what)
                s = 4 * math.pi * light.scale
                d["power"] = [_num(x * s) for x in val] if isinstance(val, list) else _num(val * s)
            return d
        if isinstance(light, L.EnvironmentLight):
            if light.mapping != "equirect":
                self.note("approximated", f"{what}: an equal-area map referenced as equirect; convert it first")
            d["type"] = "infinite_sphere"
            rot = np.asarray(light.transform, dtype=np.float64) @ np.linalg.inv(X.ENV_FROM_CANONICAL)
            d["transform"] = _matrix(rot)
            if light.filename:
                d["emission"] = {"type": "bitmap", "file": self.asset(light.filename),
                                 "gamma_correct": light.encoding == "srgb"}
                if light.scale != 1.0 or light.radiance != 1.0:
                    sc = light.scale * (light.radiance if isinstance(light.radiance, (int, float)) else 1.0)
                    d["emission"]["scale"] = _num(sc)
                    if not isinstance(light.radiance, (int, float)):
                        self.note("approximated", f"{what}: colour tint of the map dropped")
            else:
                val = self.spectrum(light.radiance, what)
                d["emission"] = [_num(x * light.scale) for x in val] if isinstance(val, list) \
                    else _num(val * light.scale)
            if light.power is not None or light.illuminance is not None:
                self.note("approximated", f"{what}: power/illuminance of an environment not written")
            return d
        if isinstance(light, L.SkyLight):
            d["type"] = "skydome"
            up = np.asarray(light.direction, float)
            d["transform"] = {"up": [_num(v) for v in up]}
            d["turbidity"] = _num(light.turbidity)
            self.note("approximated", f"{what}: sky written as Tungsten's skydome (its own model and scale)")
            return d
        if isinstance(light, L.UnknownLight) and light.source_format == FORMAT:
            d["type"] = light.type
            d["transform"] = _matrix(np.asarray(light.transform))
            d.update(light.params)
            return d
        self.note("dropped", f"{what}: {type(light).__name__} has no Tungsten equivalent")
        return None

    def medium(self, name: str, md: MD.Medium) -> dict | None:
        d: dict = {"name": name}
        if isinstance(md, MD.HomogeneousMedium):
            if md.preset:
                self.note("approximated", f"medium '{name}': preset '{md.preset}' written with its coefficients")
            d["type"] = "homogeneous"
            d["sigma_a"] = self.spectrum(md.sigma_a, f"medium '{name}'")
            d["sigma_s"] = self.spectrum(md.sigma_s, f"medium '{name}'")
            if md.scale != 1.0:
                d["density"] = _num(md.scale)
            if md.emission not in (0, 0.0):
                self.note("dropped", f"medium '{name}': emission dropped")
        elif isinstance(md, MD.UnknownMedium) and md.source_format == FORMAT:
            d["type"] = md.type
            d.update(md.params)
        else:
            self.note("dropped", f"medium '{name}': {type(md).__name__} has no Tungsten medium")
            return None
        d["phase_function"] = {"type": "isotropic"} if md.g == 0 else {"type": "henyey_greenstein",
                                                                       "g": _num(md.g)}
        mb = self.scene.options.params.get(f"tungsten:medium.{name}.max_bounces")
        if mb is not None:
            d["max_bounces"] = mb
        return d

    # ------------------------------------------------------------ camera etc.
    def camera(self) -> dict:
        o = self.scene.options
        c = o.camera
        d: dict = {}
        tm = o.params.get("tungsten:camera.tonemap")
        if tm is not None:
            d["tonemap"] = tm
        d["resolution"] = [o.film.width, o.film.height]
        if o.film.kind not in ("rgb", "hdr", "ldr"):
            self.note("approximated", f"a '{o.film.kind}' film is written as an RGB image")
        f = o.filter
        # ReconstructionFilter.hpp: fixed widths and parameters per type
        if f.kind == "mitchell":
            filt = "catmull_rom" if (f.b, f.c) == (0.0, 0.5) else "mitchell_netravali"
        else:
            filt = {"triangle": "tent", "box": "box", "gaussian": "gaussian", "lanczos": "lanczos"}.get(f.kind)
        if filt is None:
            self.note("approximated", f"pixel filter '{f.kind}' written as tent")
            filt = "tent"
        expected = {"tent": 1.0, "box": 0.5}.get(filt, 2.0)
        if abs(f.radius[0] - expected) > 1e-6 or abs(f.radius[1] - expected) > 1e-6:
            self.note("approximated", f"pixel filter radius {f.radius} written as Tungsten's {filt} "
                      f"(radius {expected})", "note")
        d["reconstruction_filter"] = filt
        if o.film.crop is not None:
            self.note("dropped", "film crop window dropped")
        if o.film.exposure != 1.0:
            self.note("dropped", "film exposure dropped")
        m = np.asarray(c.transform, dtype=np.float64)
        right, up, fwd, pos = m[:3, 0], m[:3, 1], m[:3, 2], m[:3, 3]
        native = np.cross(fwd, up)  # Camera.cpp: image right is fwd x up after setRight(-right)
        orthonormal = np.allclose(m[:3, :3].T @ m[:3, :3], np.eye(3), atol=1e-9)
        if orthonormal and np.allclose(right, native, atol=1e-9):
            d["transform"] = {"position": [_num(v) for v in pos], "look_at": [_num(v) for v in pos + fwd],
                              "up": [_num(v) for v in up]}
        else:
            # Camera.cpp negates the right column after reading: pre-negate it
            tm_ = m.copy()
            tm_[:3, 0] = -tm_[:3, 0]
            d["transform"] = _matrix(tm_)
        if c.projection == "spherical":
            d["type"] = "equirectangular"
        else:
            d["type"] = "thinlens" if c.lens_radius > 0 else "pinhole"
            if c.projection != "perspective":
                self.note("approximated", f"{c.projection} camera written as a pinhole")
            w, h = o.film.width, o.film.height
            if c.screen_window is not None:
                self.note("dropped", "camera screen window dropped")
            d["fov"] = _num(c.fov_along("x", w, h))  # PinholeCamera.cpp: horizontal fov
            if c.lens_radius > 0:
                d["focus_distance"] = _num(c.focus_distance)
                d["aperture_size"] = _num(c.lens_radius)
        if c.medium and c.medium in getattr(self, "written_media", {c.medium}):
            d["medium"] = c.medium
        return d

    def integrator(self) -> dict:
        o = self.scene.options
        i = o.integrator
        itype = o.params.get("tungsten:integrator.type") or INTEGRATORS.get(i.kind)
        if itype is None:
            self.note("approximated", f"integrator '{i.kind}' written as path_tracer")
            itype = "path_tracer"
        d = {"type": itype}
        for k, v in o.params.items():
            if k.startswith("tungsten:integrator.") and k != "tungsten:integrator.type":
                d[k[len("tungsten:integrator."):]] = v
        # read.py: Tungsten counts path segments, one more than the canonical depth
        d["max_bounces"] = 1024 if i.max_depth < 0 else int(i.max_depth) + 1
        return d

    def renderer(self) -> dict:
        o = self.scene.options
        d: dict = {}
        for k, v in o.params.items():
            if k.startswith("tungsten:renderer."):
                d[k[len("tungsten:renderer."):]] = v
        if "output_file" not in d and "hdr_output_file" not in d and o.film.filename:
            stem = os.path.splitext(os.path.basename(o.film.filename))[0]
            d["output_file"], d["hdr_output_file"] = stem + ".png", stem + ".exr"
        d["spp"] = int(o.sampler.spp)
        # RendererSettings.hpp: `stratified_sampler` picks Sobol, else uniform random
        d["stratified_sampler"] = o.sampler.kind != "independent"
        if o.sampler.kind not in ("independent", "sobol"):
            self.note("approximated", f"sampler '{o.sampler.kind}' written as Tungsten's Sobol sampler", "note")
        return d

    def write(self) -> str:
        sc = self.scene
        doc: dict = {}
        media = [m for m in (self.medium(n, md) for n, md in sorted(sc.media.items())) if m is not None]
        self.written_media = {m.get("name") for m in media}
        doc["media"] = media
        bsdf_name = {name: name for name in sc.materials}
        # mixed bsdfs refer to others by name: list them after their parts
        order, seen = [], set()

        def visit(n):
            if n in seen or n not in sc.materials:
                return
            seen.add(n)
            m = sc.materials[n]
            if isinstance(m, M.Mix):
                for part in m.materials:
                    visit(part)
            order.append(n)
        for n in sc.materials:
            visit(n)
        used = {s.material for s in sc.all_shapes() if s.material}
        for n in list(order):
            m = sc.materials[n]
            if isinstance(m, M.Mix):
                used.update(m.materials)
        doc["bsdfs"] = [self.bsdf(n, sc.materials[n]) for n in order
                        if n in used or not isinstance(sc.materials[n], M.TwoSided)]
        prims = []
        for s in sc.shapes:
            p = self.primitive(s, bsdf_name)
            if p is not None:
                prims.append(p)
        prims += self.instances(bsdf_name)
        for light in sc.lights:
            p = self.light(light)
            if p is not None:
                prims.append(p)
        doc["primitives"] = prims
        doc["camera"] = self.camera()
        doc["integrator"] = self.integrator()
        doc["renderer"] = self.renderer()
        self.out.write_text(self.main_name, json.dumps(doc, indent=4) + "\n")
        return self.main_name


def _is_rigid(m) -> bool:
    """A rotation and translation only (what Tungsten's instances keep)."""
    m = np.asarray(m, dtype=np.float64)
    r = m[:3, :3]
    return (np.allclose(m[3], [0, 0, 0, 1]) and np.allclose(r.T @ r, np.eye(3), atol=1e-6)
            and np.linalg.det(r) > 0)


def write(scene: Scene, out: Output, diagnostics: Diagnostics, main_name: str = "scene.json") -> str:
    return _Writer(scene, out, diagnostics, main_name).write()
