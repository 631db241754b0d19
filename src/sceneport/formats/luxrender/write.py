"""LuxRender v1 `.lxs` writer: the canonical Scene -> one `.lxs` file (plus
PLY meshes, images and nk files in the output folder).

It writes what LuxRender v1 reads, with its semantics (see read.py for each
convention), and keeps to what LuxCore's `ParseLXS` reads the same way:
- the camera is a bare `LookAt` plus an explicit `screenwindow` (ParseLXS
  ignores the transforms before LookAt and takes its field of view along the
  longer axis unless a window is given); a camera whose handedness differs
  from LuxRender's LookAt gets a window mirrored in x;
- lights and shapes carry their own `Transform` inside an attribute block;
- area lights always say `power` (0 when the model has none), since
  LuxRender's default is power 100, efficacy 17.
"""

from __future__ import annotations

import os

import numpy as np

from ...assets import sky as SKY
from ...diagnostics import Diagnostics, SceneError
from ...output import Output
from ...scene import lights as L
from ...scene import materials as M
from ...scene import media as MD
from ...scene import shapes as S
from ...scene import textures as T
from ...scene.scene import Scene
from ...scene.spectra import RGB, Blackbody, NamedSpectrum, SampledSpectrum, blackbody_peak_over_luminance
from ..asset_copy import copy_asset
from ..pbrt.write import (INLINE_LIMIT, _scalar_eta, fmt, fmt_array, fmt_list, named_to_rgb,
                          primitive_mesh)
from . import luxcore_materials as shared
from .read import FORMAT, METAL_NAMES, linear_tonemap_factor, rgb_luminance

FILTER_NAMES = {"point": "nearest", "bilinear": "bilinear", "trilinear": "mipmap_trilinear", "ewa": "mipmap_ewa"}


def matrix(m) -> str:
    """`Transform` lists the matrix column by column, like pbrt."""
    return fmt_list(np.asarray(m, dtype=np.float64).T.reshape(-1))


class _Writer:
    def __init__(self, scene: Scene, out: Output, diags: Diagnostics, main_name: str):
        self.scene = scene
        self.out = out
        self.diags = diags
        self.main_name = main_name
        self.lines: list[str] = []
        self.assets: dict[str, str] = {}
        self.mesh_files: dict[int, str] = {}
        self.meshes_seen: dict[int, object] = {}
        self.mesh_count = 0
        self.noted: set[str] = set()
        self.extra_textures = 0
        self.written_textures: set[str] = set()
        # LuxRender keeps volumes and materials apart, but ParseLXS puts both
        # into LuxCore's one namespace and fails on a volume named like a
        # material ("You can not replace a material with the volume";
        # LuxBlend names a glass's volume after it): such a volume is renamed.
        self.volume_names: dict[str, str] = {}
        taken = set(scene.materials) | set(scene.media)
        for name in sorted(scene.media):
            written = name
            if name in scene.materials:
                written, k = f"{name}_volume", 2
                while written in taken:
                    written, k = f"{name}_volume{k}", k + 1
                taken.add(written)
                self.note("approximated", f"volume '{name}' written as '{written}' (LuxCore's ParseLXS keeps "
                          "volumes and materials in one namespace)", "note")
            self.volume_names[name] = written

    def note(self, code: str, message: str, severity: str = "warning"):
        if message in self.noted:
            return
        self.noted.add(message)
        self.diags.add(code, message, None, severity, (FORMAT,))

    def emit(self, line: str = ""):
        self.lines.append(line)

    def directive(self, head: str, params: list[str], indent: str = ""):
        self.emit(indent + head + ("" if not params else " " + params[0]))
        for p in params[1:]:
            self.emit(indent + "    " + p)

    # ----------------------------------------------------------------- values

    def colour(self, v, what: str, kind: str = "reflectance") -> tuple[float, float, float]:
        """`kind` says what a sampled spectrum stands for (assets/spectra.py
        `spectrum_to_rgb`); a light's ("emission") is taken at luminance 1,
        the model's rule for non-RGB light spectra (scene/lights.py)."""
        if isinstance(v, (int, float)):
            return (float(v),) * 3
        if isinstance(v, RGB):
            return v.as_tuple()
        if isinstance(v, NamedSpectrum):
            rgb = named_to_rgb(v.name)
            self.note("approximated", f"{what}: spectrum '{v.name}' written as RGB")
            return tuple(rgb) if rgb else (1.0, 1.0, 1.0)
        if isinstance(v, SampledSpectrum):
            from ...assets.spectra import spectrum_to_rgb
            self.note("approximated", f"{what}: a sampled spectrum written as RGB")
            rgb = tuple(max(float(c), 0.0) for c in spectrum_to_rgb(v.wavelengths, v.values, kind))
            y = rgb_luminance(RGB(*rgb))
            return tuple(c / y for c in rgb) if kind == "emission" and y > 0 else rgb
        if isinstance(v, Blackbody):
            from ...scene.spectra import blackbody_rgb
            self.note("approximated", f"{what}: a blackbody written as RGB")
            return blackbody_rgb(v.kelvin).as_tuple()
        return (0.5, 0.5, 0.5)

    def param(self, name: str, v, kind: str = "spectrum", what: str = "") -> str:
        if isinstance(v, T.TextureRef):
            return f'"texture {name}" ["{self.texture_ref(v.name, kind)}"]'
        if kind == "float":
            if not isinstance(v, (int, float)):
                self.note("approximated", f"{what} \"{name}\": a colour where LuxRender takes a float; its mean used")
                v = float(np.mean(self.colour(v, what)))
            return f'"float {name}" [{fmt(float(v))}]'
        return f'"color {name}" [{fmt_list(self.colour(v, what or name))}]'

    def asset(self, filename: str) -> str:
        return copy_asset(self.out, self.scene.base_dir, filename, self.assets, self.note)

    # ------------------------------------------------------------- the header

    def camera(self):
        o = self.scene.options
        c, f = o.camera, o.film
        w, h = f.width, f.height
        m = np.asarray(c.transform, dtype=np.float64)
        r3 = m[:3, :3]
        if not np.allclose(r3.T @ r3, np.eye(3), atol=1e-6):
            self.note("approximated", "camera transform with scale or shear: written as its rotation and position")
        eye, up, fwd = m[:3, 3], m[:3, 1], m[:3, 2]
        if c.screen_window is not None:
            x0, x1, y0, y1 = c.screen_window
            fov = c.fov
            if c.fov_axis != "smaller":
                self.note("approximated", "screen window with a field of view along another axis than the smaller")
        else:
            frame = (c.frame_aspect_ratio or (w / h))
            x0, x1, y0, y1 = (-frame, frame, -1.0, 1.0) if frame > 1 else (-1.0, 1.0, -1 / frame, 1 / frame)
            fov = c.fov_along("smaller", w, h) if c.fov_axis != "smaller" else c.fov
        # LuxRender's LookAt makes a camera of determinant -1 (x = cross(dir, up));
        # the other handedness is a window mirrored in x.
        if np.linalg.det(r3) > 0:
            x0, x1 = -x0, -x1
        target = eye + fwd / (np.linalg.norm(fwd) or 1.0)
        self.emit(f"LookAt {fmt_list(eye)}\n       {fmt_list(target)}\n       {fmt_list(up / (np.linalg.norm(up) or 1.0))}")
        ps = []
        if c.projection == "perspective":
            ctype = "perspective"
            ps.append(f'"float fov" [{fmt(fov)}]')
        elif c.projection == "orthographic":
            ctype = "orthographic"
        elif c.projection == "spherical":
            ctype = "environment"
            if c.params.get("mapping", "equirect") != "equirect":
                self.note("approximated", "spherical camera: written as LuxRender's equirect environment camera")
        else:
            ctype = "perspective"
            ps.append(f'"float fov" [{fmt(fov)}]')
            self.note("approximated", f"camera \"{c.projection}\" written as perspective")
        ps.append(f'"float screenwindow" [{fmt_list((x0, x1, y0, y1))}]')
        if c.lens_radius > 0 and ctype != "environment":
            ps.append(f'"float lensradius" [{fmt(c.lens_radius)}]')
        if c.lens_radius > 0 and ctype != "environment" and c.focus_distance >= 1e6:
            # Focus at infinity: LuxRender's default 1e30 is fine in LuxRender
            # (cameras/perspective.cpp divides by it), but ParseLXS hands it to
            # LuxCore, whose thin lens overflows (black image, measured).
            from ...scene.camera import FOCUS_AT_INFINITY
            ps.append(f'"float focaldistance" [{fmt(min(c.focus_distance, FOCUS_AT_INFINITY))}]')
        elif c.focus_distance not in (1e6, 1e30) and ctype != "environment":
            ps.append(f'"float focaldistance" [{fmt(c.focus_distance)}]')
        if (c.shutter_open, c.shutter_close) != (0.0, 1.0):
            ps += [f'"float shutteropen" [{fmt(c.shutter_open)}]', f'"float shutterclose" [{fmt(c.shutter_close)}]']
        if c.near_clip is not None:
            ps.append(f'"float hither" [{fmt(c.near_clip)}]')
        if c.far_clip is not None:
            ps.append(f'"float yon" [{fmt(c.far_clip)}]')
        if c.transform_end is not None:
            self.note("dropped", "camera motion is not written")
        self.directive(f'Camera "{ctype}"', ps)
        self.emit()

    def film(self):
        o = self.scene.options
        f = o.film
        if f.kind not in ("rgb", "hdr", "ldr"):
            self.note("approximated", f"a '{f.kind}' film is written as an RGB fleximage film")
        ps = [f'"integer xresolution" [{f.width}]', f'"integer yresolution" [{f.height}]',
              f'"string filename" ["{os.path.splitext(os.path.basename(f.filename or "luxout"))[0]}"]',
              f'"integer haltspp" [{o.sampler.spp}]']
        if f.crop is not None:
            ps.append(f'"float cropwindow" [{fmt_list(f.crop)}]')
        kept = {k[len("luxrender:"):]: v for k, v in sorted(f.params.items()) if k.startswith("luxrender:")}
        for k, v in kept.items():
            if isinstance(v, str):
                ps.append(f'"string {k}" ["{v}"]')
            elif isinstance(v, list):
                ps.append(f'"float {k}" [{fmt_list(v)}]')
            else:
                ps.append(f'"float {k}" [{fmt(float(v))}]')
        if not kept:
            # A linear tone map whose scale is the film's exposure (read.py
            # linear_tonemap_factor, solved for linear_exposure).
            unit = linear_tonemap_factor({"linear_exposure": 1.0, "linear_fstop": 1.0})
            ps += ['"string tonemapkernel" ["linear"]', '"float linear_sensitivity" [100]',
                   f'"float linear_exposure" [{fmt(f.exposure / unit)}]', '"float linear_fstop" [1]',
                   '"float gamma" [2.2]']
        elif kept.get("tonemapkernel") == "linear" and abs(linear_tonemap_factor(kept) - f.exposure) > 1e-6 * f.exposure:
            self.note("approximated", "film exposure differs from the kept LuxRender linear tone map; the tone map "
                      "is written")
        self.directive('Film "fleximage"', ps)

        pf = o.filter
        kind = {"lanczos": "sinc"}.get(pf.kind, pf.kind)
        if kind not in ("box", "gaussian", "mitchell", "sinc", "triangle"):
            self.note("approximated", f"pixel filter \"{pf.kind}\" written as gaussian")
            kind = "gaussian"
        fps = [f'"float xwidth" [{fmt(pf.radius[0])}]', f'"float ywidth" [{fmt(pf.radius[1])}]']
        if kind == "gaussian":
            fps.append(f'"float alpha" [{fmt(1.0 / (2.0 * pf.sigma ** 2))}]')
        elif kind == "mitchell":
            fps += [f'"float B" [{fmt(pf.b)}]', f'"float C" [{fmt(pf.c)}]']
            if o.params.get("luxrender:mitchell_supersample"):
                fps.append('"bool supersample" ["true"]')
        elif kind == "sinc":
            fps.append(f'"float tau" [{fmt(pf.tau)}]')
        self.directive(f'PixelFilter "{kind}"', fps)

        s = o.sampler
        lux_kind = s.params.get("luxrender:sampler")
        if lux_kind:
            sps = [_raw(k[len("luxrender:"):], v) for k, v in sorted(s.params.items())
                   if k.startswith("luxrender:") and k != "luxrender:sampler"]
            self.directive(f'Sampler "{lux_kind}"', sps)
        else:
            name = "random" if s.kind == "independent" else "lowdiscrepancy"
            self.directive(f'Sampler "{name}"', [f'"integer pixelsamples" [{s.spp}]'])

        i = o.integrator
        depth = max(i.max_depth, 1) if i.max_depth >= 0 else 1024
        lux_int = i.params.get("luxrender:surfaceintegrator")
        if lux_int:
            ips = [_raw(k[len("luxrender:"):], v) for k, v in sorted(i.params.items())
                   if k.startswith("luxrender:") and " " in k[len("luxrender:"):]]
            self.directive(f'SurfaceIntegrator "{lux_int}"', ips)
        elif i.kind == "bdpt":
            self.directive('SurfaceIntegrator "bidirectional"', [f'"integer eyedepth" [{depth}]',
                                                                 f'"integer lightdepth" [{depth}]'])
        elif i.kind == "direct":
            self.directive('SurfaceIntegrator "directlighting"', [f'"integer maxdepth" [{depth}]'])
        else:
            if i.kind not in ("path", "volpath"):
                self.note("approximated", f"integrator \"{i.kind}\" written as path")
            self.directive('SurfaceIntegrator "path"', [f'"integer maxdepth" [{depth}]'])
        vol = i.params.get("luxrender:volumeintegrator") or ("multi" if self.scene.media else None)
        if vol:
            vps = []
            st = i.params.get("luxrender:volumeintegrator_stepsize")
            if st is not None:
                vps.append(f'"float stepsize" [{fmt(st)}]')
            self.directive(f'VolumeIntegrator "{vol}"', vps)
        self.emit()

    # ------------------------------------------------------------------ world

    def volumes(self):
        for name, med in self.scene.media.items():
            if isinstance(med, MD.UnknownMedium) and med.source_format == FORMAT:
                self.directive(f'MakeNamedVolume "{self.volume_names[name]}" "{med.type}"',
                               [_raw(k, v) for k, v in med.params.items()])
                continue
            if isinstance(med, MD.GridMedium) and self.grid_volume(name, med):
                continue
            if not isinstance(med, MD.HomogeneousMedium):
                self.note("approximated", f"medium \"{name}\" ({type(med).__name__}) written as homogeneous")
            if med.preset:
                self.note("approximated", f"medium \"{name}\" preset \"{med.preset}\" is not written")
            sa = tuple(x * med.scale for x in self.colour(med.sigma_a, f"medium {name}"))
            ss = tuple(x * med.scale for x in self.colour(med.sigma_s, f"medium {name}"))
            ps = [f'"color sigma_a" [{fmt_list(sa)}]', f'"color sigma_s" [{fmt_list(ss)}]',
                  f'"color g" [{fmt_list((med.g,) * 3)}]']
            self.directive(f'MakeNamedVolume "{self.volume_names[name]}" "homogeneous"', ps)
            # luxcore/luxparser/luxparse.y DefineVolume knows only the misspelt
            # "homogenous" (which LuxCore then rejects): measured, a clear volume
            self.note("unsupported", f"medium \"{name}\": pyluxcore's ParseLXS reads a homogeneous volume as "
                      "clear (no scattering, no absorption); LuxRender v1 does not", "note")
        if self.scene.media:
            self.emit()

    def grid_volume(self, name: str, med: MD.GridMedium) -> bool:
        """A grid medium as LuxRender v1 holds it: a "densitygrid" float
        texture (textures/densitygrid.h), "mix" colour textures from 0 to the
        coefficients with it as the amount (textures/mix.h), and a "heterogeneous" volume
        (volumes/heterogeneous.cpp). The 3D mapping's WorldToTexture is the
        CTM of the Texture statement (core/texture.cpp; see read.py
        _densitygrid), so the CTM written is world-to-texture. False when the
        grid cannot be had."""
        from ...assets.volgrid import writable_density
        from ..luxcore import densitygrid as dg
        density = writable_density(med, self.scene, f"medium \"{name}\"", self.note, to_pbrt=False)
        if density is None:
            return False
        if med.preset:
            self.note("approximated", f"medium \"{name}\" preset \"{med.preset}\" is not written")
        self.note("unsupported", f"medium \"{name}\": pyluxcore's ParseLXS reads no densitygrid texture; "
                  "LuxRender v1 does", "note")
        nz, ny, nx = density.shape
        w2t = dg.world_to_texture(med.transform, med.p0, med.p1, density.shape)
        grid = f"{name}_density"
        self.emit("TransformBegin")
        self.emit(f"    Transform [{matrix(w2t)}]")
        self.directive(f'    Texture "{grid}" "float" "densitygrid"',
                       [f'"integer nx" [{nx}]', f'"integer ny" [{ny}]', f'"integer nz" [{nz}]',
                        f'"float density" [{fmt_array(np.asarray(density, dtype=np.float64))}]',
                        '"string wrap" ["clamp"]', '"string coordinates" ["global"]'])
        self.emit("TransformEnd")
        ps = []
        for key, coeff in (("sigma_a", med.sigma_a), ("sigma_s", med.sigma_s)):
            tex = f"{name}_{key}"
            value = tuple(x * med.scale for x in self.colour(coeff, f"medium {name}"))
            # textures/mix.h: Lerp(amount, 0, value) = density * value, not clamped
            # (a colour "scale" of a float texture does not work: textures/scale.h)
            self.directive(f'Texture "{tex}" "color" "mix"',
                           [f'"texture amount" ["{grid}"]', '"color tex1" [0 0 0]', f'"color tex2" [{fmt_list(value)}]'])
            ps.append(f'"texture {key}" ["{tex}"]')
        size, _ = dg.step_size(med.transform, med.p0, med.p1, density.shape)
        ps += [f'"color g" [{fmt_list((med.g,) * 3)}]', f'"float stepsize" [{fmt(size)}]']
        self.directive(f'MakeNamedVolume "{self.volume_names[name]}" "heterogeneous"', ps)
        return True

    def textures(self):
        for key, tex in self.scene.textures.items():
            self.texture_ref(key, "float" if tex.kind == "float" else "spectrum")

    def texture_ref(self, name: str, kind: str) -> str:
        """The name of texture `name` as LuxRender needs it in a `kind`
        ("float" or "spectrum") slot, written first if it is not yet.
        LuxRender keeps float and colour textures apart; a texture used in
        the other kind (LuxCore's colour bump maps) is written again as that
        kind under "name:float" / "name:color"."""
        tex = self.scene.textures.get(name)
        if tex is None:
            return name
        native = "float" if tex.kind == "float" else "spectrum"
        key = name if kind == native else f"{name}:{'float' if kind == 'float' else 'color'}"
        if key not in self.written_textures:
            self.written_textures.add(key)
            if kind != native:
                self.note("approximated", f"texture \"{name}\": a {tex.kind} texture used as {kind}; written again "
                          f"as \"{key}\"", "note")
            self.texture(key, tex, kind)
        return key

    def texture(self, key: str, tex: T.Texture, as_kind: str):
        kind = "float" if as_kind == "float" else "color"
        pk = as_kind
        head = f'Texture "{key}" "{kind}"'
        what = f"texture \"{key}\""
        if isinstance(tex, T.ImageTexture):
            # file type and encoding made exact for LuxRender (passes/textures.py):
            # an sRGB 8-bit file arrives decoded to linear float
            from ...passes.textures import image_texture_for_target
            tex = image_texture_for_target(tex, "luxrender", self.out, self.diags, self.scene.base_dir, self.assets)
            enc = tex.encoding
            gamma = 1.0
            if enc.startswith("gamma "):
                gamma = float(enc.split()[1])
            elif enc == "srgb":
                gamma = 2.2
                self.note("approximated", f"{what}: sRGB encoding written as gamma 2.2 (LuxRender's is a power curve)")
            ps = [f'"string filename" ["{tex.filename}"]', f'"float gamma" [{fmt(gamma)}]']
            if tex.scale != 1.0:
                ps.append(f'"float gain" [{fmt(tex.scale)}]')
            if tex.invert:
                self.note("dropped", f"{what}: \"invert\" is not written")
            ps.append(f'"string filtertype" ["{FILTER_NAMES.get(tex.filter, "bilinear")}"]')
            if tex.max_anisotropy != 8.0:
                ps.append(f'"float maxanisotropy" [{fmt(tex.max_anisotropy)}]')
            ps.append(f'"string wrap" ["{tex.wrap}"]')
            ps += self.mapping(tex.mapping, flip_v=True)
            self.directive(head + ' "imagemap"', ps)
        elif isinstance(tex, T.ConstantTexture):
            if isinstance(tex.value, Blackbody):
                if tex.value.normalization != "peak":
                    self.note("approximated", f"{what}: blackbody written with LuxRender's normalisation")
                self.directive(head + ' "blackbody"', [f'"float temperature" [{fmt(tex.value.kelvin)}]'])
            else:
                self.directive(head + ' "constant"', [self.param("value", tex.value, pk, what)])
        elif isinstance(tex, T.ScaleTexture):
            # textures/scale.cpp: tex1 * tex2, both of the texture's own kind.
            self.directive(head + ' "scale"', [self.param("tex1", tex.tex, pk, what),
                                               self.param("tex2", tex.scale, pk, what)])
        elif isinstance(tex, T.MixTexture):
            self.directive(head + ' "mix"', [self.param("tex1", tex.tex1, pk, what),
                                             self.param("tex2", tex.tex2, pk, what),
                                             self.param("amount", tex.amount, "float", what)])
        elif isinstance(tex, T.CheckerboardTexture):
            ps = [f'"integer dimension" [{tex.dimension}]', self.param("tex1", tex.tex1, pk, what),
                  self.param("tex2", tex.tex2, pk, what)] + self.mapping(tex.mapping, flip_v=False)
            self.directive(head + ' "checkerboard"', ps)
        elif isinstance(tex, T.ProceduralTexture):
            self.procedural(key, tex, head, pk, what)
        else:
            self.note("dropped", f"{what}: {type(tex).__name__} is not written; a constant 0.5 is")
            self.directive(head + ' "constant"', [self.param("value", 0.5, pk, what)])

    def procedural(self, key: str, tex: T.ProceduralTexture, head: str, pk: str, what: str):
        """A procedural texture through passes/procedural.py."""
        from ...passes import procedural as proc
        tr = proc.translate(tex, FORMAT)
        if tr is None:
            fb = proc.fallback(tex, FORMAT)
            if fb is not None:
                self.note(fb[1], f"{what}: {fb[2]}")
                self.texture(key, fb[0], pk)
                return
            self.note("dropped", f"{what}: procedural \"{tex.type}\" of {tex.source_format} has no LuxRender "
                      "equivalent; a constant 0.5 is written")
            self.directive(head + ' "constant"', [self.param("value", 0.5, pk, what)])
            return
        cls, params, mapping = tr
        spec = proc.spec_of(FORMAT, cls)
        kinds = {proc.param_name(p, FORMAT): p.kind for p in spec.params} if spec is not None else {}
        ps = []
        for name, val in params.items():
            if " " in name or spec is None:  # kept verbatim: "type name"
                ps.append(_raw(name, val))
            elif kinds.get(name) == "int":
                ps.append(f'"integer {name}" [{int(val)}]')
            elif kinds.get(name) == "float":
                ps.append(f'"float {name}" [{fmt(float(val))}]')
            else:
                ps.append(self.param(name, val, pk, what))
        if spec is None or not spec.solid:
            if spec is not None:
                ps += self.mapping(mapping, flip_v=False)
            self.directive(head + f' "{cls}"', ps)
            return
        # core/texture.cpp: "global" looks up W @ p with W the CTM at the Texture
        coords = {"3d": "global", "local3d": "local", "uv3d": "uv"}.get(mapping.kind)
        if coords is None:
            self.note("approximated", f"{what}: a {mapping.kind} mapping of a solid texture written as global")
            coords = "global"
        ps.append(f'"string coordinates" ["{coords}"]')
        w2t = proc.solid_w2t(mapping)
        if np.allclose(w2t, np.eye(4)):
            self.directive(head + f' "{cls}"', ps)
            return
        # TransformBegin keeps the texture, which AttributeEnd would forget
        self.emit("TransformBegin")
        self.emit(f"    Transform [{matrix(w2t)}]")
        self.directive(head + f' "{cls}"', ps, "    ")
        self.emit("TransformEnd")

    def mapping(self, m: T.UVMapping, flip_v: bool) -> list[str]:
        ps = []
        if m.kind != "uv":
            ps.append(f'"string mapping" ["{m.kind}"]')
            if m.kind == "planar":
                ps += [f'"vector v1" [{fmt_list(m.v1)}]', f'"vector v2" [{fmt_list(m.v2)}]']
            if m.transform is not None and not np.allclose(m.transform, np.eye(4)):
                self.note("approximated", "a 3D texture mapping with its own transform is written in world space")
            return ps
        su, sv, du, dv = m.su, m.sv, m.du, m.dv
        if flip_v:  # the model's v = 0 is the bottom row, LuxRender's the top row
            sv, dv = -sv, 1.0 - dv
        if su != 1.0:
            ps.append(f'"float uscale" [{fmt(su)}]')
        if sv != 1.0:
            ps.append(f'"float vscale" [{fmt(sv)}]')
        if du != 0.0:
            ps.append(f'"float udelta" [{fmt(du)}]')
        if dv != 0.0:
            ps.append(f'"float vdelta" [{fmt(dv)}]')
        return ps

    # -------------------------------------------------------------- materials

    def materials(self):
        for name in shared.definition_order(self.scene.materials):
            self.material(name, self.scene.materials[name])

    def roughness(self, r: M.Roughness, what: str) -> list[str]:
        if r.remap is not None:
            self.note("approximated", f"{what}: a remapped roughness texture is written as alpha")
        if r.distribution != "ggx" and not r.is_smooth:
            self.note("approximated", f"{what}: {r.distribution} roughness written for LuxRender's Schlick (GGX-like) "
                      "distribution with the same alpha")
        return [self.param("uroughness", r.alpha_u, "float", what), self.param("vroughness", r.alpha_v, "float", what)]

    def material(self, name: str, m: M.Material):
        what = f"material \"{name}\""
        ps: list[str] = []
        if m.bump is not None:
            if isinstance(m.bump, T.TextureRef):
                ps.append(f'"texture bumpmap" ["{self.texture_ref(m.bump.name, "float")}"]')
        if m.normal_map:
            self.note("dropped", f"{what}: normal map is not written")
        if isinstance(m, M.Hair):
            # no hair bsdf: a diffuse of the fibre's colour (formats/hair.py)
            from ..hair import as_diffuse
            m = as_diffuse(m)
            self.note("approximated", f"{what}: no hair material; written as a diffuse of the fibre's colour "
                      f"{tuple(round(c, 4) for c in m.reflectance.as_tuple())}")
        if isinstance(m, M.Diffuse):
            mtype = "matte"
            ps += [self.param("Kd", m.reflectance, what=what)]
            if m.sigma != 0.0:
                ps.append(self.param("sigma", m.sigma, "float", what))
        elif isinstance(m, M.CoatedDiffuse):
            mtype = "glossy"
            if m.model != "ashikhmin-shirley":
                self.note("approximated", f"{what}: a {m.model} coated diffuse written as LuxRender's glossy "
                          "(Ashikhmin-Shirley coating)")
            # LuxRender glossy is glossy2's model (kd (1 - Schlick)): the Kd that
            # gives the source model's diffuse albedo (passes/coated.py)
            from ...passes import coated
            kd, why = coated.written_diffuse(m, "ashikhmin-shirley")
            if why:
                self.note("approximated", f"{what}: {why}")
            ps.append(self.param("Kd", kd, what=what))
            eta = _scalar_eta(m.eta) if not isinstance(m.eta, T.TextureRef) else 1.5
            if m.model == "ashikhmin-shirley" and not (isinstance(m.specular, (int, float)) and m.specular == 1.0):
                # Ks is the coat's R0 (glossy2.cpp): the eta's, times the specular ratio
                from ..luxcore.semantics import ks_from_coat
                ks = ks_from_coat(eta, m.specular) if isinstance(m.specular, (int, float, RGB)) else m.specular
                ps.append(self.param("Ks", ks, what=what))
            else:
                # A physical coat: LuxRender's Fresnel term of the index
                # replaces Ks (glossy2.cpp: index > 0).
                if not (isinstance(m.specular, (int, float)) and m.specular == 1.0):
                    self.note("approximated", f"{what}: coat reflection scale (Ks) dropped; the coat's index is written")
                ps.append(f'"float index" [{fmt(eta)}]')
            ps += self.roughness(m.roughness, what)
        elif isinstance(m, M.Dielectric):
            if m.roughness.is_smooth:
                mtype = "glass"
            else:
                mtype = "roughglass"
            ps += [self.param("Kr", m.reflectance, what=what), self.param("Kt", m.transmittance, what=what)]
            if isinstance(m.eta, T.TextureRef):
                ps.append(self.param("index", m.eta, "float", what))
            else:
                eta = _scalar_eta(m.eta)
                if not isinstance(m.eta, (int, float)):
                    self.note("approximated", f"{what}: a spectral index written as {eta:g}")
                ps.append(f'"float index" [{fmt(eta)}]')
            if mtype == "roughglass":
                ps += self.roughness(m.roughness, what)
            if m.thin:
                if mtype == "roughglass":
                    self.note("approximated", f"{what}: a thin rough dielectric written as architectural smooth glass")
                    mtype = "glass"
                    ps = [p for p in ps if "roughness" not in p]
                ps.append('"bool architectural" ["true"]')
        elif isinstance(m, M.Conductor):
            mtype, cps = self.conductor(name, m, what)
            ps += cps
        elif isinstance(m, M.DiffuseTransmission):
            mtype = "mattetranslucent"
            if m.scale != 1.0:
                self.note("approximated", f"{what}: diffuse transmission scale folded into Kr/Kt where they are values")
            s = m.scale if isinstance(m.scale, (int, float)) else 1.0
            ps += [self.param("Kr", _scaled(m.reflectance, s), what=what),
                   self.param("Kt", _scaled(m.transmittance, s), what=what)]
        elif isinstance(m, M.Mix):
            mtype = "mix"
            ps += [f'"string namedmaterial1" ["{m.materials[0]}"]', f'"string namedmaterial2" ["{m.materials[1]}"]',
                   self.param("amount", m.amount, "float", what)]
        elif isinstance(m, M.TwoSided):
            mtype = "doubleside"
            ps += [f'"string frontnamedmaterial" ["{m.front}"]', f'"string backnamedmaterial" ["{m.back or m.front}"]']
        elif isinstance(m, M.Interface):
            mtype = "null"
        elif isinstance(m, M.Unknown) and m.source_format == FORMAT:
            mtype = m.type
            ps += [self.kept_param(m.type, k, v) for k, v in m.params.items()]
        elif isinstance(m, M.Unknown) and m.source_format == "luxcore" and m.type in shared.SHARED:
            mtype = m.type
            ps += self.luxcore_material(m, what)
        else:
            self.note("approximated", f"{what}: {type(m).__name__}"
                      f"{' ' + m.type if isinstance(m, M.Unknown) else ''} has no LuxRender v1 equivalent here; "
                      "written as matte 0.5")
            mtype = "matte"
            ps.append('"color Kd" [0.5 0.5 0.5]')
        self.directive(f'MakeNamedMaterial "{name}"', [f'"string type" ["{mtype}"]'] + ps)

    def kept_param(self, mtype: str, key: str, values) -> str:
        """A parameter of a material kept in LuxRender's vocabulary; a texture
        it names is written under the name this writer gave it (a float and
        a colour texture of one name get two names here)."""
        ptype, name = key.split(" ", 1)
        if ptype == "texture" and values:
            kind = shared.texture_kind(mtype, name)
            tex_key = shared.texture_key(values[0], kind, self.scene.textures)
            tex = self.scene.textures.get(tex_key)
            if tex is not None:
                native = "float" if tex.kind == "float" else "spectrum"
                return f'"texture {name}" ["{self.texture_ref(tex_key, kind or native)}"]'
        return _raw(key, values)

    def luxcore_material(self, m: M.Unknown, what: str) -> list[str]:
        """The parameters of a LuxCore material LuxRender v1 shares
        (glossycoating, glossytranslucent, carpaint, cloth, velvet), translated
        exactly (luxcore_materials.py), every one explicit."""
        rows, notes = shared.from_luxcore(m.type, m.params)
        for message in notes:
            self.note("dropped", f"{what} (LuxCore {m.type}): {message}")
        ps = []
        for kind, name, v in ((k, n, v) for n, k, v in rows):
            if kind == "string":
                if v:
                    ps.append(f'"string {name}" ["{v}"]')
            elif kind == "bool":
                ps.append(f'"bool {name}" ["{"true" if v else "false"}"]')
            else:
                ps.append(self.param(name, v, "float" if kind == "float" else "spectrum", what))
        return ps

    def conductor(self, name: str, m: M.Conductor, what: str):
        rough = self.roughness(m.roughness, what)
        if m.reflectance is not None:
            if m.roughness.is_smooth:
                return "mirror", [self.param("Kr", m.reflectance, what=what)]
            fr = self.fresnel_texture(name, m.reflectance, what)
            return "metal2", [f'"texture fresnel" ["{fr}"]'] + rough
        eta, k = m.eta, m.k
        if eta is None and k is None:  # the model's default conductor is pbrt-v4's: copper
            eta, k = NamedSpectrum("metal-Cu-eta"), NamedSpectrum("metal-Cu-k")
        if isinstance(eta, NamedSpectrum) and isinstance(k, NamedSpectrum) and eta.name.startswith("metal-"):
            el = eta.name.split("-")[1]
            if el in METAL_NAMES and k.name == f"metal-{el}-k":
                return "metal", [f'"string name" ["{METAL_NAMES[el]}"]'] + rough
        if isinstance(eta, SampledSpectrum) and isinstance(k, SampledSpectrum) and eta.wavelengths == k.wavelengths:
            rel = self.out.unique(f"spectra/{name}.nk")
            rows = "\n".join(f"{fmt(w)} {fmt(n)} {fmt(kk)}" for w, n, kk in zip(eta.wavelengths, eta.values, k.values))
            self.out.write_text(rel, f"# wavelength(nm) n k, for LuxRender's metal\n{rows}\n")
            # metal.cpp tries "name" as a file first; ParseLXS requires "name".
            return "metal", [f'"string name" ["{rel}"]'] + rough
        # Otherwise: LuxRender v1 has no n/k per RGB channel; the normal-incidence
        # reflectance of each channel goes into a fresnelcolor texture.
        n3, k3 = self.colour(eta if eta is not None else 1.0, what), self.colour(k if k is not None else 0.0, what)
        r = RGB(*(((n - 1) ** 2 + kk ** 2) / ((n + 1) ** 2 + kk ** 2) for n, kk in zip(n3, k3)))
        self.note("approximated", f"{what}: eta/k written as the fresnelcolor of their normal-incidence reflectance")
        fr = self.fresnel_texture(name, r, what)
        return "metal2", [f'"texture fresnel" ["{fr}"]'] + rough

    def fresnel_texture(self, name: str, kr, what: str) -> str:
        key = f"{name}:fresnel"
        self.directive(f'Texture "{key}" "fresnel" "fresnelcolor"', [self.param("Kr", kr, what=what)])
        return key

    # ----------------------------------------------------------------- lights

    def lights(self):
        for light in self.scene.lights:
            self.light(light)

    def light(self, light: L.Light):
        what = f"light {type(light).__name__}"
        body: list[str] = []
        head = None
        if isinstance(light, (L.PointLight, L.SpotLight)):
            head = "point" if isinstance(light, L.PointLight) else "spot"
            # A blackbody becomes a texture "L", exact for LuxRender v1; ParseLXS
            # refuses it ("Wrong number of values in property: L") although it
            # ignores point and spot lights anyway.
            body = self.emitted(light.intensity, light.scale, light.power, what)
            if isinstance(light, L.SpotLight):
                if light.falloff != "quartic":
                    self.note("approximated", f"spot light {light.falloff} falloff written as LuxRender's (quartic)")
                body += ['"point from" [0 0 0]', '"point to" [0 0 1]', f'"float coneangle" [{fmt(light.cone_angle)}]',
                         f'"float conedeltaangle" [{fmt(light.cone_delta)}]']
        elif isinstance(light, L.DistantLight):
            head = "distant"
            scale = light.scale
            if light.power is not None:
                from ...passes.power import distant_illuminance_scale
                scale *= distant_illuminance_scale(light)
                self.note("approximated", "distant light illuminance resolved into its gain")
            body = [f'"color L" [{fmt_list(self.colour(light.irradiance, what))}]', f'"float gain" [{fmt(scale)}]',
                    '"point from" [0 0 0]', '"point to" [0 0 1]']
        elif isinstance(light, L.EnvironmentLight):
            head = "infinite"
            body = [f'"color L" [{fmt_list(self.colour(light.radiance, what))}]', f'"float gain" [{fmt(light.scale)}]']
            if light.filename:
                gamma = 1.0
                if light.encoding.startswith("gamma "):
                    gamma = float(light.encoding.split()[1])
                elif light.encoding == "srgb":
                    gamma = 2.2
                    self.note("approximated", "environment map sRGB encoding written as gamma 2.2")
                fn = light.filename
                if light.mapping != "equirect":
                    fn = self.equirect(light)
                else:
                    fn = self.asset(fn)
                body += [f'"string mapname" ["{fn}"]', f'"float gamma" [{fmt(gamma)}]']
            elif light.image is not None:  # a baked sky (passes/sky.py): linear, in the canonical frame
                from ...assets.envmap import equal_area_to_equirect
                from ...assets.images import write_image
                img = np.asarray(light.image, dtype=np.float32)
                if light.mapping != "equirect":
                    img = equal_area_to_equirect(img)
                rel = self.out.unique(f"assets/{light.image_name or 'sky'}.exr")
                write_image(self.out.path(rel), img)
                body += [f'"string mapname" ["{rel}"]', '"float gamma" [1]']
            if light.illuminance is not None or light.power is not None:
                self.note("dropped", "environment light illuminance/power normalisation is not written")
        elif isinstance(light, L.SunLight):
            head = "sun"
            if light.model != "preetham":
                self.note("approximated", f"sun of model {light.model} written as LuxRender's sun")
            body = [f'"vector sundir" [{fmt_list(light.direction)}]', f'"float turbidity" [{fmt(light.turbidity)}]',
                    f'"float relsize" [{fmt(light.size)}]',
                    f'"float gain" [{fmt(light.scale / SKY.PREETHAM_NITS_PER_UNIT)}]']  # read.py _sun_sky: units
            self.emit("Identity")  # sundir is transformed by the CTM
            self.directive(f'LightSource "{head}"', body)
            return
        elif isinstance(light, L.SkyLight):
            head = "sky2" if light.model == "hosek-wilkie" else "sky"
            if light.model not in ("hosek-wilkie", "preetham"):
                self.note("approximated", f"sky of model {light.model} written as sky2")
            unit = SKY.LUXCORE_SKY2_SCALE if head == "sky2" else SKY.PREETHAM_NITS_PER_UNIT  # read.py _sun_sky
            body = [f'"vector sundir" [{fmt_list(light.direction)}]', f'"float turbidity" [{fmt(light.turbidity)}]',
                    f'"float gain" [{fmt(light.scale / unit)}]']
            body += [f'"float {k[len("luxrender:"):]}" [{fmt(v)}]' for k, v in sorted(light.params.items())
                     if k.startswith("luxrender:") and head == "sky"]
            if not np.allclose(light.up, (0, 0, 1)):
                self.note("approximated", "sky with an up vector other than +z: LuxRender's sky is about +z")
            self.emit("Identity")
            self.directive(f'LightSource "{head}"', body)
            return
        elif isinstance(light, L.UnknownLight) and light.source_format == FORMAT:
            head = light.type
            body = [_raw(k, v) for k, v in light.params.items()]
        else:
            self.note("dropped", f"{what} ({getattr(light, 'type', '')}) has no LuxRender v1 equivalent; not written")
            return
        self.emit(f"Transform [{matrix(light.transform)}]")
        self.directive(f'LightSource "{head}"', body)

    def emitted(self, colour, scale, power, what) -> list[str]:
        """L, gain and power of a LuxRender light, so that it gives
        ``colour * scale * power / k`` (the model's rule) where LuxRender
        computes ``L * gain * P * eff / (k * Y(L))``: P*eff = power * Y."""
        tex = None
        if isinstance(colour, Blackbody):
            key = f"light-blackbody-{self.extra_textures}"
            self.extra_textures += 1
            self.directive(f'Texture "{key}" "color" "blackbody"', [f'"float temperature" [{fmt(colour.kelvin)}]'])
            tex = key
            y = 1.0 / blackbody_peak_over_luminance(colour.kelvin) if colour.normalization != "peak" else 1.0
            scale = scale * (y if power is None else 1.0)
            # With power, LuxRender divides by Y of the texture and read.py takes
            # P*eff as the power: nothing to convert.
            lum = 1.0
        else:
            rgb = self.colour(colour, what, kind="emission")
            lum = rgb_luminance(RGB(*rgb))
        ps = [f'"texture L" ["{tex}"]' if tex else f'"color L" [{fmt_list(rgb)}]', f'"float gain" [{fmt(scale)}]']
        # ParseLXS reads the efficacy from a misspelt "efficency" (default 17,
        # LuxCore luxparse.y), so the efficacy written is always 17.
        if power is None or lum <= 0:
            ps += ['"float power" [0]', '"float efficacy" [17]']
        else:
            ps += [f'"float power" [{fmt(power * lum / 17.0)}]', '"float efficacy" [17]']
        return ps

    def equirect(self, light: L.EnvironmentLight) -> str:
        from ...assets.envmap import equal_area_to_equirect
        from ...assets.images import read_image, write_image
        src = light.filename if os.path.isabs(light.filename) else os.path.join(self.scene.base_dir, light.filename)
        img = equal_area_to_equirect(read_image(src))
        rel = self.out.unique("assets/" + os.path.splitext(os.path.basename(light.filename))[0] + "-latlong.exr")
        write_image(self.out.path(rel), img)
        self.note("asset", f"environment map '{light.filename}' resampled to equirect '{rel}'", "note")
        return rel

    # ----------------------------------------------------------------- shapes

    def shapes(self):
        """Shapes without attribute blocks: ParseLXS (pyluxcore 2.11) fails
        with "Undefined property ... type" on any AttributeBegin after a
        NamedMaterial. So each shape sets its whole state (Transform,
        NamedMaterial, media, orientation), and the emitting shapes come last,
        each after its own AreaLightSource, which LuxRender keeps in the state."""
        self.state = {"material": None, "inside": None, "outside": None}
        for gname, g in self.scene.groups.items():
            self.emit(f'ObjectBegin "{gname}"')
            for s in g.shapes:
                if s.emission is not None:
                    self.note("dropped", "an area light inside an instanced object is not written")
                self.shape(s, emit_light=False)
            self.emit("ObjectEnd")
            self.emit()
            # LuxRender restores the graphics state at ObjectEnd (read.py).
            self.state = {"material": None, "inside": None, "outside": None}
        plain = [s for s in self.scene.shapes if s.emission is None]
        # Shapes with media after those without: fewer vacuum resets.
        plain.sort(key=lambda s: s.media is not None)
        for s in plain:
            self.shape(s)
        for inst in self.scene.instances:
            self.transform(inst.transform, inst.transform_end)
            self.emit(f'ObjectInstance "{inst.group}"')
        for s in self.scene.shapes:
            if s.emission is not None:
                self.shape(s)

    def transform(self, m0, m1):
        if m1 is None:
            self.emit(f"Transform [{matrix(m0)}]")
            return
        t0, t1 = self.scene.options.transform_times
        self.emit("Identity")
        self.emit(f"MotionBegin [{fmt(t0)} {fmt(t1)}]")
        self.emit(f"    Transform [{matrix(m0)}]")
        self.emit(f"    Transform [{matrix(m1)}]")
        self.emit("MotionEnd")

    def shape(self, s: S.Shape, emit_light: bool = True):
        head, ps = self.geometry(s)
        if head is None:
            return
        self.transform(s.transform, s.transform_end)
        mat = s.material or self.default_material()
        if self.state["material"] != mat:
            self.emit(f'NamedMaterial "{mat}"')
            self.state["material"] = mat
        inside = s.media.inside if s.media else None
        outside = s.media.outside if s.media else None
        for key, name, directive in (("inside", inside, "Interior"), ("outside", outside, "Exterior")):
            if name != self.state[key]:
                # Interior/Exterior stay in the graphics state; "" would unset
                # them in LuxRender (lux core/context.cpp) but ParseLXS rejects it.
                self.emit(f'{directive} "{self.volume_names.get(name, name) if name else self.vacuum()}"')
                self.state[key] = name
        if s.emission is not None and emit_light:
            em = s.emission
            if em.two_sided:
                self.note("approximated", "two-sided area light written one-sided (LuxRender's area light)")
            if em.filename:
                self.note("dropped", "an image-textured area light is written with its constant radiance")
            self.directive('AreaLightSource "area"', self.emitted(em.radiance, em.scale, em.power, "area light"))
        if s.alpha is not None:
            self.note("dropped", "shape alpha (cut-out) is not written")
        if s.reverse_orientation:
            self.emit("ReverseOrientation")
        self.directive(f'Shape "{head}"', ps)
        if s.reverse_orientation:
            self.emit("ReverseOrientation")

    def vacuum(self) -> str:
        """A volume that is no volume, to reset Interior/Exterior: "clear"
        with no absorption and index 1 (lux volumes/clearvolume.cpp: fresnel
        defaults to 1.5)."""
        name = "sceneport-vacuum"
        if name not in self.noted:
            self.noted.add(name)
            self.pre_world.append(f'MakeNamedVolume "{name}" "clear" "color absorption" [0 0 0] "float fresnel" [1]')
        return name

    def default_material(self) -> str:
        name = "sceneport-default"
        if name not in self.scene.materials and name not in self.noted:
            self.noted.add(name)
            # The model's shapes without a material take pbrt's default (diffuse 0.5).
            self.pre_world.append(f'MakeNamedMaterial "{name}" "string type" ["matte"] "color Kd" [0.5 0.5 0.5]')
            self.note("approximated", "shapes without a material get pbrt's default, matte 0.5", "note")
        return name

    def geometry(self, s: S.Shape):
        if isinstance(s, (S.Rectangle, S.Cube)):
            return "trianglemesh", self.mesh(primitive_mesh(s))
        if isinstance(s, S.TriangleMesh):
            return self.mesh_shape(s.mesh)
        if isinstance(s, (S.Sphere, S.Disk, S.Cylinder)):
            # luxcore/luxparser/luxparse.y reads only trianglemesh, mesh and
            # plymesh ("LuxCore doesn't support the shape type"), then fails on
            # the object left without a shape ("Missing shape in object definition")
            self.note("unsupported", f"pyluxcore's ParseLXS cannot read LuxRender's {type(s).__name__.lower()} "
                      "shape and refuses the file; LuxRender v1 reads it", "note")
        if isinstance(s, S.Sphere):
            ps = [f'"float radius" [{fmt(s.radius)}]']
            if s.z_min is not None:
                ps.append(f'"float zmin" [{fmt(s.z_min)}]')
            if s.z_max is not None:
                ps.append(f'"float zmax" [{fmt(s.z_max)}]')
            if s.phi_max != 360.0:
                ps.append(f'"float phimax" [{fmt(s.phi_max)}]')
            return "sphere", ps
        if isinstance(s, S.Disk):
            ps = [f'"float radius" [{fmt(s.radius)}]']
            if s.inner_radius:
                ps.append(f'"float innerradius" [{fmt(s.inner_radius)}]')
            if s.height:
                ps.append(f'"float height" [{fmt(s.height)}]')
            if s.phi_max != 360.0:
                ps.append(f'"float phimax" [{fmt(s.phi_max)}]')
            return "disk", ps
        if isinstance(s, S.Cylinder):
            return "cylinder", [f'"float radius" [{fmt(s.radius)}]', f'"float zmin" [{fmt(s.z_min)}]',
                                f'"float zmax" [{fmt(s.z_max)}]', f'"float phimax" [{fmt(s.phi_max)}]']
        if isinstance(s, S.SubdivisionSurface):
            return "loopsubdiv", [f'"integer nlevels" [{s.levels}]', f'"integer indices" [{fmt_array(s.mesh.indices)}]',
                                  f'"point P" [{fmt_array(s.mesh.positions)}]']
        if isinstance(s, S.Curves):
            return "hairfile", self.hairfile(s)
        if isinstance(s, S.UnknownShape) and s.source_format == FORMAT:
            return s.type, [_raw(k, v) for k, v in s.params.items()]
        self.note("dropped", f"shape {type(s).__name__}{' ' + s.type if isinstance(s, S.UnknownShape) else ''} "
                  "has no LuxRender v1 equivalent; not written")
        return None, None

    def hairfile(self, c: S.Curves) -> list[str]:
        """A `hairfile` shape and its .hair file (formats/luxrender/hairfile.py):
        thickness = the full width; tubes ("solid", 12 sides) for cylinder
        curves, otherwise ribbons turned towards the camera position."""
        from ...assets.curves import write_cyhair
        from ..luxcore.write import _safe  # a name safe as a file stem
        from .hairfile import hair_of_curves
        what = f"shape '{c.name or 'curves'}'"
        pts, widths, off, tess, exact = hair_of_curves(c)
        if not exact:
            self.note("approximated", f"{what}: curves written as a LuxRender hairfile: 8 straight pieces per curve "
                      "segment")
        rel = self.out.unique(f"curves/{_safe(c.name or 'curves')}.hair")
        write_cyhair(self.out.path(rel), pts, widths, off)
        ps = [f'"string filename" ["{rel}"]', f'"string tesseltype" ["{tess}"]']
        if tess == "solid":
            ps.append('"integer solid_sidecount" [12]')
        else:
            eye = np.asarray(self.scene.options.camera.transform, np.float64)[:3, 3]
            ps.append(f'"point camerapos" [{fmt_list(eye)}]')
            self.note("approximated", f"{what}: {c.curve_type} curves written as LuxRender ribbons (strips facing "
                      "the camera position from each strand's start)", "note")
        return ps

    def mesh_shape(self, mesh: S.MeshData):
        key = id(mesh)
        self.meshes_seen.setdefault(id(mesh), mesh)  # alive while keyed by id: ids are reused
        if key in self.mesh_files:
            return "plymesh", [f'"string filename" ["{self.mesh_files[key]}"]']
        # A mesh read from a PLY file is copied as it is (passes that change a
        # mesh make a new MeshData without `source_file`).
        if mesh.source_file and mesh.source_format == "ply":
            rel = self.asset(mesh.source_file)
            self.mesh_files[key] = rel
            return "plymesh", [f'"string filename" ["{rel}"]']
        mesh.load()
        if len(mesh.positions) > INLINE_LIMIT:
            from ...assets.ply import write_ply
            self.mesh_count += 1
            rel = self.out.unique(f"meshes/mesh-{self.mesh_count:04d}.ply")
            # LuxCore reads PLY uvs only from properties named s and t (FORMAT-FACTS).
            write_ply(self.out.path(rel), mesh.positions, mesh.indices, normals=mesh.normals, uvs=mesh.uvs,
                      uv_names=("s", "t"))
            self.mesh_files[key] = rel
            return "plymesh", [f'"string filename" ["{rel}"]']
        return "trianglemesh", self.mesh(mesh)

    def mesh(self, mesh: S.MeshData) -> list[str]:
        ps = [f'"integer indices" [{fmt_array(mesh.indices)}]', f'"point P" [{fmt_array(mesh.positions)}]']
        if mesh.normals is not None:
            ps.append(f'"normal N" [{fmt_array(mesh.normals)}]')
        if mesh.uvs is not None:
            ps.append(f'"float uv" [{fmt_array(mesh.uvs)}]')
        return ps

    # ------------------------------------------------------------------- file

    def run(self) -> str:
        # Volumes get no "fresnel" index: the writer writes glass, not glass2,
        # and the model's dielectrics carry their own index.
        self.pre_world: list[str] = []
        self.emit("# LuxRender v1 scene written by sceneport")
        self.camera()
        self.film()
        self.emit("WorldBegin")
        self.emit()
        world_start = len(self.lines)
        # volumes, textures and Exterior only count inside the world block
        # (lux core/context.cpp VERIFY_WORLD)
        self.volumes()
        self.textures()
        self.materials()
        self.lights()
        self.shapes()
        self.lines[world_start:world_start] = self.pre_world
        medium = self.scene.options.camera.medium
        if medium or self.state.get("outside"):
            # ParseEnd: the camera's volume is the exterior in effect at WorldEnd
            # (lux core/context.cpp; ParseLXS: the last Exterior), not a shape's
            self.emit()
            self.emit(f'Exterior "{self.volume_names.get(medium, medium) if medium else self.vacuum()}"')
        self.emit()
        self.emit("WorldEnd")
        self.out.write_text(self.main_name, "\n".join(self.lines) + "\n")
        return self.main_name


def _scaled(v, s):
    if s == 1.0:
        return v
    if isinstance(v, RGB):
        return v.scaled(s)
    if isinstance(v, (int, float)):
        return v * s
    return v


def _raw(key: str, values) -> str:
    """A parameter kept in LuxRender's vocabulary ("type name" -> values)."""
    ptype = key.split(" ", 1)[0]
    vals = values if isinstance(values, list) else [values]
    if ptype in ("string", "texture", "bool"):
        parts = []
        for v in vals:
            if isinstance(v, bool):
                v = "true" if v else "false"
            parts.append(f'"{v}"')
        return f'"{key}" [{" ".join(parts)}]'
    if ptype == "integer":
        return f'"{key}" [{" ".join(str(int(v)) for v in vals)}]'
    return f'"{key}" [{fmt_list(vals)}]'


def write(scene: Scene, out: Output, diagnostics: Diagnostics, main_name: str = "scene.lxs") -> str:
    if not main_name.endswith(".lxs"):
        raise SceneError(f"a LuxRender scene file must end in .lxs, not '{main_name}'")
    # LuxRender's sun and sky take the sun's elevation from world +z (lux
    # lights/sun.cpp, sky.cpp: SphericalTheta of the world direction): about
    # another up axis the sun is black; baked, as for LuxCore (luxcore/write.py)
    tilted = [x for x in scene.lights if isinstance(x, (L.SunLight, L.SkyLight))
              and not np.allclose(np.asarray(x.up, dtype=float), (0.0, 0.0, 1.0))]
    if tilted:
        from ...passes.sky import bake_sky_lights
        diagnostics.add("approximated", f"sun/sky about up {tuple(tilted[0].up)}: LuxRender's sun and sky "
                        "are about +z; baked into an environment map and a distant light", None, "warning",
                        (scene.source_format, FORMAT))
        scene = bake_sky_lights(scene, diagnostics, target=FORMAT)
    return _Writer(scene, out, diagnostics, main_name).run()
