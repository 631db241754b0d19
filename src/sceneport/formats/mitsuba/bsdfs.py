"""Mitsuba bsdfs lowered to the canonical materials (a part of the reader,
read.py, kept apart because it is the largest family).

Sources: mitsuba3 src/bsdfs/<plugin>.cpp, 0.6 src/bsdfs/<plugin>.cpp.
"""

from __future__ import annotations

import math

from ...diagnostics import SceneError
from ...scene import materials as M
from ...scene import textures as T
from ...scene.spectra import RGB, NamedSpectrum, SampledSpectrum
from . import xml as X
from .presets import CONDUCTORS, IOR, conductor_names


def scaled(v, f):
    """`v` times `f`, or None when the model cannot form the product (a named or blackbody spectrum)."""
    if f == 1.0:
        return v
    if isinstance(v, (int, float)):
        return float(v) * f
    if isinstance(v, RGB):
        return v.scaled(f)
    if isinstance(v, SampledSpectrum):
        return SampledSpectrum(v.wavelengths, tuple(x * f for x in v.values))
    return None


class BsdfLowering:
    """Mixed into the reader: needs its `scene`, `value`, `texture`, `find`,
    `warn`, `visit`, `check_known`, `unknown`, `fresh`, `fmt`, `mask_alpha`
    and `mat_cache`."""

    def ior(self, p: X.Plugin, name: str, default: str):
        pr = p.get(name, ("float", "integer", "string"))
        if pr is None:
            return IOR[default]
        if pr.kind == "string":
            key = pr.value.strip().lower()
            if key not in IOR:
                raise SceneError(f"unknown index of refraction '{pr.value}' (known: {', '.join(sorted(IOR))})",
                                 pr.loc)
            return IOR[key]
        return float(pr.value)

    def roughness(self, p: X.Plugin, default_alpha=0.1, default_dist="beckmann") -> M.Roughness:
        # mitsuba3 roughconductor.cpp etc.: alpha is the microfacet alpha as is;
        # beckmann is the default distribution.
        dist = p.string("distribution", default_dist).lower()
        if dist in ("phong", "as"):
            self.warn("approximated", f"microfacet distribution '{dist}' (0.6) read as beckmann", p.props["distribution"].loc)
            dist = "beckmann"
        if dist not in ("beckmann", "ggx"):
            raise SceneError(f"unknown microfacet distribution '{dist}' (beckmann or ggx)", p.props["distribution"].loc)
        if p.has("alpha_u") or p.has("alpha_v"):
            au = self.value(p, "alpha_u", default_alpha, "float")
            av = self.value(p, "alpha_v", default_alpha, "float")
        else:
            au = av = self.value(p, "alpha", default_alpha, "float")
        if p.has("sample_visible"):
            p.get("sample_visible")  # a sampling technique, the expected image is the same
        return M.Roughness(au, av, dist)

    def material(self, b: X.Plugin) -> str:
        key = id(b)
        if key in self.mat_cache:
            return self.mat_cache[key]
        name = b.id or self.fresh(f"bsdf-{b.type}")
        while name in self.scene.materials:
            name = self.fresh(name)
        self.mat_cache[key] = name
        m = self.make_material(b, name)
        self.scene.materials[name] = m
        return name

    def inner_bsdfs(self, b: X.Plugin, n: int | None = None) -> list[X.Plugin]:
        kids = b.child_plugins("bsdf")
        kids += [pr.value for nm, pr in sorted(b.props.items()) if pr.kind == "plugin" and pr.value.tag == "bsdf"
                 and b.get(nm)]
        if n is not None and len(kids) != n:
            raise SceneError(f"bsdf '{b.type}' needs {n} nested bsdf(s), found {len(kids)}", b.loc)
        return kids

    def make_material(self, b: X.Plugin, name: str) -> M.Material:
        self.visit(b)
        self.check_known(b)
        t = b.type
        v = lambda n, d, k="spectrum": self.value(b, n, d, k, name)  # noqa: E731
        one = dict(name=name, one_sided=True)
        if t == "diffuse":
            refl = v("reflectance", 0.5) if b.has("reflectance") or not b.v06 else v("diffuse_reflectance", 0.5)
            return M.Diffuse(**one, reflectance=refl)
        if t == "roughdiffuse":
            # 0.6 roughdiffuse.cpp: Oren-Nayar with sigma = alpha / sqrt(2) (radians).
            alpha = v("alpha", 0.2, "float")
            b.bool("use_fast_approx", False)
            sigma = math.degrees(alpha / math.sqrt(2)) if isinstance(alpha, float) else alpha
            if not isinstance(alpha, float):
                self.warn("approximated", "a textured roughdiffuse alpha is used as the Oren-Nayar sigma as is", b.loc)
            return M.Diffuse(**one, reflectance=v("reflectance", 0.5), sigma=sigma)
        if t in ("dielectric", "thindielectric", "roughdielectric"):
            eta = self.ior(b, "int_ior", "bk7") / self.ior(b, "ext_ior", "air")
            rough = self.roughness(b) if t == "roughdielectric" else M.Roughness()
            return M.Dielectric(name=name, eta=eta, roughness=rough, thin=t == "thindielectric",
                                reflectance=v("specular_reflectance", 1.0),
                                transmittance=v("specular_transmittance", 1.0))
        if t in ("conductor", "roughconductor"):
            return self.conductor(b, name, t == "roughconductor")
        if t in ("plastic", "roughplastic", "pplastic"):
            eta = self.ior(b, "int_ior", "polypropylene") / self.ior(b, "ext_ior", "air")
            rough = self.roughness(b) if t != "plastic" else M.Roughness()
            if t == "pplastic":
                # mitsuba3 src/bsdfs/pplastic.cpp: a polarized rough plastic (Baek
                # et al.'s pBRDF); unpolarized, a rough plastic with the same alpha
                self.warn("approximated", "bsdf 'pplastic' (polarized) read as roughplastic", b.loc)
            if b.bool("nonlinear", False):
                self.warn("approximated", "plastic 'nonlinear' (internal scattering colour shift) is not kept",
                          b.props["nonlinear"].loc)
            return M.CoatedDiffuse(**one, diffuse=v("diffuse_reflectance", 0.5), specular=v("specular_reflectance", 1.0),
                                   eta=eta, roughness=rough, model="mitsuba-plastic")
        if t in ("coating", "roughcoating"):
            return self.coating(b, name, t == "roughcoating")
        if t in ("bumpmap", "normalmap"):
            inner, = self.inner_bsdfs(b, 1)
            base = self.make_material(inner, name)
            if t == "bumpmap":
                # mitsuba3 src/bsdfs/bumpmap.cpp takes its one texture child
                # whatever its name (mitsuba-data docs name it)
                tex = b.child_plugins("texture")
                tex += [pr.value for nm, pr in sorted(b.props.items())
                        if pr.kind == "plugin" and pr.value.tag == "texture" and b.get(nm)]
                if len(tex) != 1:
                    raise SceneError(f"bsdf 'bumpmap' needs one nested texture, found {len(tex)}", b.loc)
                base.bump = T.TextureRef(self.texture(tex[0], "float", name + ".bump"))
                if b.float("scale", 1.0) != 1.0:
                    base.bump = T.TextureRef(self._scale_tex(name + ".bumpscale", base.bump, b.float("scale")))
            else:
                pr = b.get("normalmap", ("plugin",))
                if pr is None or pr.value.tag != "texture" or pr.value.type != "bitmap":
                    raise SceneError("bsdf 'normalmap' needs a bitmap texture named 'normalmap'", b.loc)
                self.visit(pr.value)
                fn = pr.value.string("filename")
                full = self.find(fn, pr.value.props["filename"].loc) if fn else None
                base.normal_map = full or fn
                for k in list(pr.value.props):
                    pr.value.get(k)
            for opt in ("flip_invalid_normals", "use_shadowing_function"):
                if b.has(opt):
                    b.get(opt)
            return base
        if t == "blendbsdf":
            a, c = self.inner_bsdfs(b, 2)
            plastic = self.pbrt_v3_plastic(b, a, c, name)
            if plastic is not None:
                return plastic
            # mitsuba3 blendbsdf.cpp: weight 1 selects the second bsdf = canonical amount.
            return M.Mix(name=name, materials=(self.material(a), self.material(c)), amount=v("weight", 0.5, "float"))
        if t == "mixturebsdf":
            return self.mixture(b, name)
        if t == "mask":
            inner, = self.inner_bsdfs(b, 1)
            base = self.make_material(inner, name)
            self.mask_alpha[name] = v("opacity", 0.5, "float")
            return base
        if t == "twosided":
            kids = self.inner_bsdfs(b)
            if len(kids) not in (1, 2):
                raise SceneError(f"bsdf 'twosided' needs 1 or 2 nested bsdfs, found {len(kids)}", b.loc)
            if b.has("allow_transmission"):
                b.get("allow_transmission")
            if len(kids) == 2:
                return M.TwoSided(name=name, front=self.material(kids[0]), back=self.material(kids[1]))
            base = self.make_material(kids[0], name)
            if isinstance(base, M.Mix):  # the parts are one-sided: wrap instead
                return M.TwoSided(name=name, front=self.material(kids[0]))
            base.one_sided = False
            return base
        if t == "difftrans":
            # 0.6 difftrans.cpp: transmission only, no reflection.
            name_t = "transmittance" if b.has("transmittance") or not b.has("diffuse_transmittance") else "diffuse_transmittance"
            return M.DiffuseTransmission(**one, reflectance=0.0, transmittance=v(name_t, 0.5))
        if t == "principled" or t == "principledthin":
            kw = dict(base_color=v("base_color", 0.5), metallic=v("metallic", 0.0, "float"),
                      roughness=v("roughness", 0.5, "float"), specular_tint=v("spec_tint", 0.0, "float"),
                      anisotropic=v("anisotropic", 0.0, "float"), sheen=v("sheen", 0.0, "float"),
                      sheen_tint=v("sheen_tint", 0.0, "float"), clearcoat=v("clearcoat", 0.0, "float"),
                      clearcoat_gloss=v("clearcoat_gloss", 0.0, "float"), spec_trans=v("spec_trans", 0.0, "float"),
                      flatness=v("flatness", 0.0, "float"), thin=t == "principledthin")
            if b.has("eta"):
                kw["eta"] = b.float("eta")
            else:
                # mitsuba3 principled.cpp: specular s sets eta = 2/(1 - sqrt(0.08 s)) - 1.
                s = b.float("specular", 0.5)
                kw["specular"] = s
                kw["eta"] = 2 / (1 - math.sqrt(0.08 * s)) - 1
            if t == "principledthin":
                kw["diff_trans"] = v("diff_trans", 0.0, "float")
            return M.Principled(**one, **kw)
        if t == "null":
            return M.Interface(name=name)
        if t == "phong":
            # 0.6 phong.cpp: a modified Phong lobe; Beckmann alpha = sqrt(2 / (n + 2)).
            n = b.float("exponent", 30.0)
            alpha = math.sqrt(2.0 / (n + 2.0))
            self.warn("approximated", f"phong (exponent {n:g}) read as a plastic-like coated diffuse with Beckmann "
                      f"alpha {alpha:.3f}", b.loc)
            return M.CoatedDiffuse(**one, diffuse=v("diffuse_reflectance", 0.5), specular=v("specular_reflectance", 0.2),
                                   roughness=M.Roughness(alpha, alpha, "beckmann"), model="mitsuba-plastic")
        if t == "ward":
            au = v("alpha_u", 0.1, "float")
            av = v("alpha_v", 0.1, "float")
            if b.has("variant"):
                b.get("variant")
            self.warn("approximated", "ward read as a plastic-like coated diffuse with Beckmann roughness", b.loc)
            return M.CoatedDiffuse(**one, diffuse=v("diffuse_reflectance", 0.5), specular=v("specular_reflectance", 0.2),
                                   roughness=M.Roughness(au, av, "beckmann"), model="mitsuba-plastic")
        if t == "hair" and not b.v06:
            return self.hair(b, name)
        if t == "measured":
            fn = b.string("filename", "")
            return M.Measured(**one, filename=(self.find(fn, b.props["filename"].loc) or fn) if fn else fn)
        return M.Unknown(**one, type=t, source_format=self.fmt, params=self.unknown(b, "material"))

    def hair(self, b: X.Plugin, name: str) -> M.Hair:
        """mitsuba3 src/bsdfs/hair.cpp: pbrt's model with other names and
        defaults: eumelanin 1.3, pheomelanin 0.2 (pbrt: 0), sigma_a times
        `scale` (both per unit radius, as pbrt's), eta = int_ior (amber,
        1.55) / ext_ior (air), longitudinal/azimuthal_roughness (beta_m/n),
        scale_tilt in degrees (alpha)."""
        h = M.Hair(name=name, one_sided=False,  # hair.cpp: the fibre shades from any side
                   eta=self.ior(b, "int_ior", "amber") / self.ior(b, "ext_ior", "air"),
                   beta_m=b.float("longitudinal_roughness", 0.3), beta_n=b.float("azimuthal_roughness", 0.3),
                   alpha=b.float("scale_tilt", 2.0))
        scale = b.float("scale", 1.0)
        if b.has("sigma_a"):
            sa = self.value(b, "sigma_a", 0.0, "spectrum", name)
            if scale != 1.0:
                sa = (sa.scaled(scale) if isinstance(sa, RGB) else sa * scale if isinstance(sa, (int, float))
                      else T.TextureRef(self._scale_tex(name + ".sigma_a", sa, scale)))
            h.sigma_a = sa
        else:
            h.eumelanin, h.pheomelanin = b.float("eumelanin", 1.3), b.float("pheomelanin", 0.2)
        return h

    def pbrt_v3_plastic(self, b: X.Plugin, a: X.Plugin, c: X.Plugin, name: str) -> M.CoatedDiffuse | None:
        """A blend of a diffuse and a k-0 conductor of constant weight is
        pbrt-v3 plastic (conductor eta 1/1.5) or uber (any other eta): the
        Mitsuba writer's form of them (passes/coated.py pbrt_v3_blend),
        read back as that material. None for any other blend."""
        from ...passes.coated import pbrt_v3_from_blend
        w = b.props.get("weight")
        eta, k = c.props.get("eta"), c.props.get("k")
        if not (a.type == "diffuse" and c.type in ("conductor", "roughconductor") and w is not None
                and w.kind == "float" and eta is not None and eta.kind == "float" and float(eta.value) > 0
                and k is not None and k.kind == "float" and float(k.value) == 0.0
                and not (c.has("material") or c.has("ext_eta"))):
            return None
        for p in (a, c):
            self.visit(p)
            self.check_known(p)
            if p.has("ensure_energy_conservation"):
                p.get("ensure_energy_conservation")  # 0.6: the writer's reflectances above 1 kept
        weight = b.float("weight")
        model, coat_eta, kd_factor, ks_factor = pbrt_v3_from_blend(weight, c.float("eta"))
        c.float("k")
        kd = self.value(a, "reflectance" if a.has("reflectance") or not a.v06 else "diffuse_reflectance", 0.5,
                        "spectrum", name)
        ks = self.value(c, "specular_reflectance", 1.0, "spectrum", name)
        rough = self.roughness(c) if c.type == "roughconductor" else M.Roughness()

        def part(v, f, what):
            if isinstance(v, T.TextureRef):
                tex_name = f"{name}.{what}"
                while tex_name in self.scene.textures:
                    tex_name = self.fresh(f"{name}.{what}")
                self.scene.textures[tex_name] = T.ScaleTexture(tex_name, "spectrum", tex=v, scale=f)
                return T.TextureRef(tex_name)
            product = scaled(v, f)
            if product is None:
                self.warn("approximated", f"blendbsdf read as pbrt-v3 {model[8:]}: its {what} (a named or "
                          f"blackbody spectrum) is kept without the blend's factor {f:g}", b.loc)
                return v
            return product

        return M.CoatedDiffuse(name=name, one_sided=True, diffuse=part(kd, kd_factor, "Kd"),
                               specular=part(ks, ks_factor, "Ks"), eta=coat_eta, roughness=rough, thickness=0.0,
                               model=model)

    def _scale_tex(self, name, tex, s):
        self.scene.textures[name] = T.ScaleTexture(name, "float", tex=tex, scale=s)
        return name

    def conductor(self, b: X.Plugin, name: str, rough: bool) -> M.Material:
        # mitsuba3 conductor.cpp: material defaults to "none" (eta 0, k 1: a
        # perfect mirror); 0.6 conductor.cpp: to "Cu". 3 rejects material with eta.
        default = "Cu" if b.v06 else "none"
        mat_p = b.get("material", ("string",))
        mat = mat_p.value if mat_p else default
        spec = self.value(b, "specular_reflectance", 1.0, "spectrum", name)
        rough_v = self.roughness(b) if rough else M.Roughness()
        ext = b.float("ext_eta", 1.0) if b.has("ext_eta") else 1.0
        if b.has("eta") or b.has("k"):
            if mat_p is not None and not b.v06:
                raise SceneError("conductor: 'material' and 'eta'/'k' cannot be given together", mat_p.loc)
            eta = self.value(b, "eta", 0.0, "spectrum", name)
            k = self.value(b, "k", 1.0, "spectrum", name)
            m = M.Conductor(name=name, one_sided=True, eta=scaled(eta, 1 / ext) or eta, k=scaled(k, 1 / ext) or k,
                            roughness=rough_v)
            self._conductor_scale(m, spec, b)
            return m
        if mat == "none":
            return M.Conductor(name=name, one_sided=True, reflectance=spec, roughness=rough_v)
        if mat not in CONDUCTORS:
            raise SceneError(f"unknown conductor material '{mat}'", mat_p.loc if mat_p else b.loc)
        e, k = conductor_names(mat)
        if ext != 1.0:
            self.warn("approximated", f"conductor ext_eta {ext:g} is not applied to the named metal '{mat}'",
                      b.props["ext_eta"].loc)
        m = M.Conductor(name=name, one_sided=True, eta=NamedSpectrum(e), k=NamedSpectrum(k), roughness=rough_v)
        self._conductor_scale(m, spec, b)
        return m

    def _conductor_scale(self, m, spec, b):
        if not (spec == 1.0 or spec == RGB(1.0, 1.0, 1.0)):
            self.warn("approximated", "a conductor's specular_reflectance scale with eta/k is not kept by the model",
                      b.props["specular_reflectance"].loc)

    def coating(self, b: X.Plugin, name: str, rough: bool) -> M.Material:
        # 0.6 coating.cpp: a dielectric layer (int_ior bk7, thickness 1, sigma_a 0) over a nested bsdf.
        inner, = self.inner_bsdfs(b, 1)
        eta = self.ior(b, "int_ior", "bk7") / self.ior(b, "ext_ior", "air")
        r = self.roughness(b) if rough else M.Roughness()
        thickness = b.float("thickness", 1.0)
        sa = self.value(b, "sigma_a", 0.0)
        b.get("specular_reflectance")
        base = self.make_material(inner, name + ".base")
        self.warn("approximated", "coating read as a pbrt-v4 style layered material (0.6 coating uses an "
                  "adding-equation approximation)", b.loc)
        if sa not in (0, 0.0):
            self.warn("approximated", "coating sigma_a (absorption in the layer) is not kept", b.props["sigma_a"].loc)
        if isinstance(base, M.Diffuse):
            return M.CoatedDiffuse(name=name, one_sided=True, diffuse=base.reflectance, eta=eta, roughness=r,
                                   thickness=thickness)
        if isinstance(base, M.Conductor):
            return M.CoatedConductor(name=name, one_sided=True, conductor_eta=base.eta, conductor_k=base.k,
                                     reflectance=base.reflectance, conductor_roughness=base.roughness,
                                     interface_eta=eta, interface_roughness=r, thickness=thickness)
        self.warn("dropped", f"the coating over '{inner.type}' is dropped; the inner bsdf is used", b.loc)
        base.name = name
        return base

    def mixture(self, b: X.Plugin, name: str) -> M.Material:
        # 0.6 mixturebsdf.cpp: weights w_i of N bsdfs, sum_i w_i f_i.
        kids = self.inner_bsdfs(b)
        wp = b.get("weights", ("string",))
        if wp is None:
            raise SceneError("bsdf 'mixturebsdf' needs <string name=\"weights\">", b.loc)
        w = X._floats(wp.value, X.Element("string", {}, wp.loc), "weights")
        if len(w) != len(kids) or len(kids) < 2:
            raise SceneError(f"mixturebsdf: {len(w)} weights for {len(kids)} bsdfs", wp.loc)
        if b.has("ensure_energy_conservation"):
            b.get("ensure_energy_conservation")
        total = sum(w)
        if abs(total - 1.0) > 1e-6:
            self.warn("approximated", f"mixturebsdf weights sum to {total:g}; normalised to 1", wp.loc)
        # A chain of two-way mixes: mix_k = (1 - a) * mix_{k-1} + a * f_k, a = w_k / (w_1 + .. + w_k).
        names = [self.material(k) for k in kids]
        cur, acc = names[0], w[0]
        for i in range(1, len(kids)):
            acc += w[i]
            nm = name if i == len(kids) - 1 else f"{name}.mix{i}"
            mix = M.Mix(name=nm, materials=(cur, names[i]), amount=w[i] / acc if acc > 0 else 0.5)
            if i < len(kids) - 1:
                self.scene.materials[nm] = mix
            cur = nm
        return mix
