"""LuxCore-only materials (and the laser light) approximated for other targets.

The LuxCore reader keeps `glossycoating`, `glossytranslucent`, `carpaint`,
`cloth` and `velvet` as `M.Unknown` in LuxCore's vocabulary (and `laser` as an
`L.UnknownLight`), so that LuxCore output writes them exactly as authored.
For any other target, `approximate_foreign` replaces each by the closest
canonical material (light), computed here and nowhere else, with an
`approximated` diagnostic that names what differs. Parameter names and
defaults are those of LuxCore src/slg/scene/parsematerials.cpp and
parselights.cpp.

LuxRender v1's versions of the same five (and its `shinymetal`, `scatter`
and `layered`) are kept by the .lxs reader in LuxRender's vocabulary. The
five are translated to LuxCore's parameters (formats/luxrender/
luxcore_materials.py, exact) and approximated by the same code; LuxCore and
LuxRender output keep the shared five (each writer translates them), so only
the other targets get approximations.
"""

from __future__ import annotations

import copy
import math

import numpy as np

from ..diagnostics import Diagnostics
from ..scene import lights as L
from ..scene import materials as M
from ..scene.scene import Scene
from ..scene.spectra import RGB
from ..scene.textures import TextureRef

SOURCE = "luxcore"
MATERIALS = ("glossycoating", "glossytranslucent", "carpaint", "cloth", "velvet")
LUXRENDER = "luxrender"
# lux materials/shinymetal.cpp, scattermaterial.cpp, layeredmaterial.cpp:
# LuxRender's own, approximated for every other target (LuxCore included).
LUXRENDER_ONLY = ("shinymetal", "scatter", "layered")

# slg/materials/carpaint.cpp CarPaintMaterial::data (Günther et al. 2005 fits):
# kd, ks1, ks2, ks3 (RGB), r1, r2, r3 (Schlick F0 of each lobe), m1, m2, m3
# (each lobe's roughness; carpaint.cpp passes m*m to its Schlick distribution,
# which is GGX of alpha = m, FORMAT-FACTS "Roughness").
CARPAINT_PRESETS = {
    "ford f8": ((0.0012, 0.0015, 0.0018), (0.0049, 0.0076, 0.0120), (0.0100, 0.0130, 0.0180),
                (0.0070, 0.0065, 0.0077), (0.1500, 0.0870, 0.9000), (0.3200, 0.1100, 0.0130)),
    "polaris silber": ((0.0550, 0.0630, 0.0710), (0.0650, 0.0820, 0.0880), (0.1100, 0.1100, 0.1300),
                       (0.0080, 0.0130, 0.0150), (1.0000, 0.9200, 0.9000), (0.3800, 0.1700, 0.0130)),
    "opel titan": ((0.0110, 0.0130, 0.0150), (0.0570, 0.0660, 0.0780), (0.1100, 0.1200, 0.1300),
                   (0.0095, 0.0140, 0.0160), (0.8500, 0.8600, 0.9000), (0.3800, 0.1700, 0.0140)),
    "bmw339": ((0.0120, 0.0150, 0.0160), (0.0620, 0.0760, 0.0800), (0.1100, 0.1200, 0.1200),
               (0.0083, 0.0150, 0.0160), (0.9200, 0.8700, 0.9000), (0.3900, 0.1700, 0.0130)),
    "2k acrylack": ((0.4200, 0.3200, 0.1000), (0.0000, 0.0000, 0.0000), (0.0280, 0.0260, 0.0060),
                    (0.0170, 0.0075, 0.0041), (1.0000, 0.9000, 0.1700), (0.8800, 0.8000, 0.0150)),
    "white": ((0.6100, 0.6300, 0.5500), (2.6e-06, 0.00031, 3.1e-08), (0.0130, 0.0110, 0.0083),
              (0.0490, 0.0420, 0.0370), (0.0490, 0.4500, 0.1700), (1.0000, 0.1500, 0.0150)),
    "blue": ((0.0079, 0.0230, 0.1000), (0.0011, 0.0015, 0.0019), (0.0250, 0.0300, 0.0430),
             (0.0590, 0.0740, 0.0820), (1.0000, 0.0940, 0.1700), (0.1500, 0.0430, 0.0200)),
    "blue matte": ((0.0099, 0.0360, 0.1200), (0.0032, 0.0045, 0.0059), (0.1800, 0.2300, 0.2800),
                   (0.0400, 0.0490, 0.0510), (1.0000, 0.0460, 0.1700), (0.1600, 0.0750, 0.0340)),
}

# The cosine-weighted hemispherical mean of Schlick's (1 - cos)^5 term:
# 2 * integral_0^1 (1 - u)^5 u du = 1/21.
_SCHLICK_MEAN = 1.0 / 21.0


def approximate_foreign(scene: Scene, target: str, diagnostics: Diagnostics) -> Scene:
    """For a target other than LuxCore: the scene (a shallow copy; the input
    is not changed) with LuxCore-only materials and laser lights replaced by
    canonical approximations. Materials the approximations add (the parts
    of a carpaint mix) are named ``<name>.<part>``."""
    todo = [n for n, m in scene.materials.items() if _foreign(m, target)]
    lasers = [light for light in scene.lights if isinstance(light, L.UnknownLight)
              and light.source_format == SOURCE and light.type == "laser" and target != SOURCE]
    if not todo and not lasers:
        return scene
    out = copy.copy(scene)
    out.materials = dict(scene.materials)
    conv = _Converter(out, target, diagnostics)
    for name in todo:
        conv.material(name)
    out.lights = [conv.laser(light) if light in lasers else light for light in scene.lights]
    return out


def approximate_material(scene: Scene, name: str, target: str, diagnostics: Diagnostics
                         ) -> tuple[M.Material, dict[str, M.Material]]:
    """One material of `scene` approximated for `target` (the scene is not
    changed): the material and the parts it adds (name -> material), for a
    writer that meets a foreign material the pass did not replace."""
    out = copy.copy(scene)
    out.materials = dict(scene.materials)
    new = _Converter(out, target, diagnostics).material(name, force=True)
    return new, {n: m for n, m in out.materials.items() if n not in scene.materials}


def _foreign(m: M.Material, target: str | None = None) -> bool:
    """Whether `m` is a material this pass replaces for `target`: LuxCore's
    five for any target but LuxCore and LuxRender (whose writers translate
    them), LuxRender's five for any but those two, LuxRender's own three for
    any but LuxRender."""
    from ..formats.luxrender.luxcore_materials import SHARED
    if not isinstance(m, M.Unknown):
        return False
    if m.source_format == SOURCE and m.type in MATERIALS:
        return target not in (SOURCE, LUXRENDER)
    if m.source_format == LUXRENDER and m.type in SHARED:
        return target not in (SOURCE, LUXRENDER)
    if m.source_format == LUXRENDER and m.type in LUXRENDER_ONLY:
        return target != LUXRENDER
    return False


class _Converter:
    def __init__(self, scene: Scene, target: str, diagnostics: Diagnostics):
        self.scene, self.target, self.diags = scene, target, diagnostics
        self.busy: set[str] = set()
        self.source = SOURCE  # the format of the material being converted

    def note(self, what: str, message: str, severity: str = "warning") -> None:
        self.diags.add("approximated", f"{what}: {message}", None, severity, (self.source, self.target))

    # ------------------------------------------------------------ values
    def value(self, params: dict, key: str, default):
        """A LuxCore value: 1 or 3 numbers, or a texture name."""
        raw = params.get(key)
        if raw is None:
            return default
        try:
            nums = [float(v) for v in raw]
        except ValueError:
            return TextureRef(raw[0])
        return nums[0] if len(nums) == 1 else RGB(*nums[:3])

    def number(self, params: dict, key: str, default: float) -> float | None:
        """A constant float, or None when it is a texture."""
        v = self.value(params, key, default)
        if isinstance(v, RGB):
            return (v.r + v.g + v.b) / 3
        return None if isinstance(v, TextureRef) else float(v)

    def roughness(self, params: dict, suffix: str = "") -> M.Roughness:
        u = self.value(params, "uroughness" + suffix, 0.1)
        v = self.value(params, "vroughness" + suffix, 0.1)
        # LuxCore u/v roughness is the GGX alpha (semantics.alpha_from_lux_roughness)
        return M.Roughness(u, v, "ggx")

    def coat(self, params: dict, what: str, suffix: str = "") -> tuple[object, object]:
        """(eta, specular scale) of a LuxCore Schlick coat: `index` > 0
        replaces `ks` by the Fresnel F0 of that index (glossy2.cpp,
        glossycoating.cpp), else ks is F0 (semantics.coat_from_ks)."""
        from ..formats.luxcore.semantics import coat_from_ks
        index = self.number(params, "index" + suffix, 0.0)
        if index is not None and index > 0:
            return index, 1.0
        ks = self.value(params, "ks" + suffix, RGB(0.5, 0.5, 0.5))
        if isinstance(ks, TextureRef):
            self.note(what, "a textured coat ks becomes a specular scale over eta 1.5")
            return 1.5, ks
        return coat_from_ks(ks)

    def absorption(self, params: dict, what: str) -> None:
        ka, d = self.value(params, "ka", 0.0), self.value(params, "d", 0.0)
        if d not in (0, 0.0) and ka not in (0, 0.0, RGB(0.0, 0.0, 0.0)):
            self.note(what, "the coat's absorption (ka, d) is dropped")

    # ------------------------------------------------------------ materials
    def material(self, name: str, force: bool = False) -> M.Material:
        """The canonical material for `name`, converted first if it is
        foreign (or, with `force`, foreign to any target)."""
        mat = self.scene.materials[name]
        if not _foreign(mat, None if force else self.target):
            return mat
        outer = self.source
        self.source = mat.source_format
        if name in self.busy:  # a glossycoating whose base chain comes back to it
            self.note(f"material '{name}'", "its base refers back to it; written as a grey diffuse")
            new = M.Diffuse()
        elif mat.source_format == LUXRENDER:
            self.busy.add(name)
            new = self.luxrender(name, mat)
            self.busy.discard(name)
        else:
            self.busy.add(name)
            new = getattr(self, mat.type)(name, mat.params, f"material '{name}' (LuxCore {mat.type})")
            self.busy.discard(name)
        self.source = outer
        new.name, new.bump, new.normal_map, new.one_sided = name, mat.bump, mat.normal_map, mat.one_sided
        self.scene.materials[name] = new
        return new

    def glossycoating(self, name: str, params: dict, what: str) -> M.Material:
        """slg/materials/glossycoating.cpp: a Schlick coat (ks or index,
        u/v roughness, absorption ka/d) over any `base` material. Over matte
        it is LuxCore's glossy2 (rendered with pyluxcore 2.11 under a uniform
        sky: within 0.1% of glossy2 with the same kd, ks, roughness), so it
        becomes the same canonical
        CoatedDiffuse the reader makes for glossy2; over a metal a
        CoatedConductor; over anything else the coat is dropped."""
        base_name = (params.get("base") or [""])[0]
        base = self.material(base_name) if base_name in self.scene.materials else None
        eta, specular = self.coat(params, what)
        rough = self.roughness(params)
        self.absorption(params, what)
        if params.get("multibounce", ["false"])[0].lower() in ("1", "true"):
            self.note(what, "multibounce is not kept")
        if isinstance(base, M.Diffuse):
            if base.sigma not in (0, 0.0):
                self.note(what, "the Oren-Nayar sigma of the base is dropped")
            self.note(what, "the coat over a matte base is LuxCore's glossy2, written as a coated diffuse", "note")
            return M.CoatedDiffuse(diffuse=base.reflectance, eta=eta, specular=specular, roughness=rough,
                                   model="ashikhmin-shirley", thickness=0.0)
        if isinstance(base, M.Conductor):
            if specular != 1.0:
                self.note(what, "a coloured coat ks is written as a grey coat of its largest channel")
            self.note(what, "a Schlick coat over a metal written as a coated conductor (a dielectric layer of "
                      f"eta {eta if isinstance(eta, (int, float)) else 1.5:.3g}: no Schlick-Fresnel coupling)")
            return M.CoatedConductor(conductor_eta=base.eta, conductor_k=base.k, reflectance=base.reflectance,
                                     conductor_roughness=base.roughness,
                                     interface_eta=eta if isinstance(eta, (int, float)) else 1.5,
                                     interface_roughness=rough)
        self.note(what, f"the coat over a {type(base).__name__ if base else 'missing'} base is dropped; "
                  f"the base '{base_name}' is written alone")
        return copy.copy(base) if base is not None else M.Diffuse()

    def glossytranslucent(self, name: str, params: dict, what: str) -> M.Material:
        """slg/materials/glossytranslucent.cpp: reflection is glossy2 (a
        Schlick coat over kd); transmission is diffuse,
        ``kt (1 - kd) sqrt((1 - S1)(1 - S2))`` with S1, S2 the Schlick terms
        of the front and back coats. Written as a mix: ``(1 - a)`` of the
        glossy2 coated diffuse with kd and the coat's F0 divided by ``1 - a``
        (so the reflection keeps its size) and ``a`` of a diffuse transmission
        of ``t / a``, t that transmittance with the Schlick terms at their
        hemispherical mean and ``a`` its largest channel. Differs: the
        coat's grazing Fresnel is scaled too, and the back coat (*_bf) only
        enters the transmission."""
        from ..formats.luxcore.semantics import coat_from_ks, energy_conserving_transmittance, ks_from_coat
        kd = self.value(params, "kd", RGB(0.5, 0.5, 0.5))
        kt = self.value(params, "kt", RGB(0.5, 0.5, 0.5))
        eta, specular = self.coat(params, what)
        t = energy_conserving_transmittance(kd, kt)
        if t is None or isinstance(specular, TextureRef):
            self.note(what, "textured parameters: written as a diffuse transmission of kd and kt (the coat and "
                      "LuxCore's kt (1 - kd) are dropped)")
            return M.DiffuseTransmission(reflectance=kd, transmittance=kt)
        loss = 1.0
        for suffix in ("", "_bf"):
            e, spec = self.coat(params, what, suffix)
            f0 = ((e - 1) / (e + 1)) ** 2 * _grey(spec) if isinstance(e, (int, float)) else 0.04
            loss *= 1.0 - (f0 + (1.0 - f0) * _SCHLICK_MEAN)
        t = _rgb(t) * math.sqrt(loss)
        a = float(t.max())
        if a <= 0:
            return M.CoatedDiffuse(diffuse=kd, eta=eta, specular=specular, roughness=self.roughness(params),
                                   model="ashikhmin-shirley", thickness=0.0)
        f0 = _rgb(ks_from_coat(eta, specular)) / (1 - a)
        coat_eta, coat_spec = coat_from_ks(RGB(*np.minimum(f0, 0.999)))
        if f0.max() >= 0.999:
            self.note(what, "its coat is too strong to keep beside the transmission; clamped")
        reflect = M.CoatedDiffuse(name=f"{name}.reflection", diffuse=RGB(*np.minimum(_rgb(kd) / (1 - a), 1.0)),
                                  eta=coat_eta, specular=coat_spec, roughness=self.roughness(params),
                                  model="ashikhmin-shirley", thickness=0.0)
        transmit = M.DiffuseTransmission(name=f"{name}.transmission", reflectance=0.0, transmittance=RGB(*(t / a)))
        self.note(what, f"written as a mix of its glossy reflection ({1 - a:.3f}) and a diffuse transmission "
                  f"({a:.3f}); the back coat only dims the transmission")
        return self.mix(reflect, transmit, a)

    def carpaint(self, name: str, params: dict, what: str) -> M.Material:
        """slg/materials/carpaint.cpp: Lambert kd plus three microfacet lobes
        ``ks_i * SchlickFresnel(r_i)`` of alpha m_i, all summed. Written as a
        mix of a diffuse and one rough conductor whose normal-incidence
        reflectance is the lobes' sum ``sum ks_i r_i`` and whose alpha is the
        lobes' reflectance-weighted mean; the mix weight ``a = g/(g + d)``
        (g, d the largest glossy and diffuse channels) lets both parts carry
        their sums exactly while staying at most 1. Differs: one lobe for three,
        and the conductor's Fresnel rises to 1 at grazing where carpaint's
        rises to ks_i."""
        preset = " ".join(params.get("preset", [""]))
        data = CARPAINT_PRESETS.get(preset)
        if data is None:
            if preset:
                self.note(what, f"unknown carpaint preset '{preset}': LuxCore then uses the explicit values")
            d0 = CARPAINT_PRESETS["ford f8"]  # parsematerials.cpp: data[0] gives the defaults
            vals = [self.value(params, k, RGB(*d)) for k, d in zip(("kd", "ks1", "ks2", "ks3"), d0[:4])]
            vals += [tuple(self.number(params, f"{k}{i + 1}", d0[j][i]) for i in range(3))
                     for j, k in ((4, "r"), (5, "m"))]
            if any(isinstance(v, TextureRef) for v in vals[:4]) or None in vals[4] + vals[5]:
                self.note(what, "textured carpaint parameters: the ford f8 values are used for them")
                vals = [RGB(*d) if isinstance(v, TextureRef) else v for v, d in zip(vals[:4], d0[:4])] + \
                       [tuple(d0[4]), tuple(d0[5])]
            kd, ks = _rgb(vals[0]), [_rgb(v) for v in vals[1:4]]
            r, m = vals[4], vals[5]
        else:
            kd, ks, r, m = np.array(data[0]), [np.array(c) for c in data[1:4]], data[4], data[5]
        self.absorption(params, what)
        glossy = sum(k * ri for k, ri in zip(ks, r))
        weights = [float(np.mean(k)) * ri for k, ri in zip(ks, r)]
        alpha = sum(w * mi for w, mi in zip(weights, m)) / sum(weights) if sum(weights) > 0 else m[0]
        g, d = float(glossy.max()), float(kd.max())
        a = g / (g + d) if g + d > 0 else 0.5
        if g + d > 1:
            self.note(what, "its diffuse and glossy parts add up to more than 1; clamped")
        diffuse = M.Diffuse(name=f"{name}.diffuse", reflectance=RGB(*np.minimum(kd / max(1 - a, 1e-9), 1.0)))
        metal = M.Conductor(name=f"{name}.gloss", reflectance=RGB(*np.minimum(glossy / max(a, 1e-9), 1.0)),
                            roughness=M.Roughness(alpha, alpha, "ggx"))
        self.note(what, f"approximated as a mix of a diffuse ({1 - a:.3f}) and one rough conductor ({a:.3f}, "
                  f"alpha {alpha:.3f}) for its three glossy lobes")
        return self.mix(diffuse, metal, a)

    def mix(self, first: M.Material, second: M.Material, amount: float) -> M.Mix:
        """A mix of two new named parts (added to the scene): amount weights `second`."""
        for part in (first, second):
            self.scene.materials[part.name] = part
        return M.Mix(materials=(first.name, second.name), amount=amount)

    def cloth(self, name: str, params: dict, what: str) -> M.Material:
        """slg/materials/cloth.cpp: the preset names a weave pattern; the
        colours are warp_kd / weft_kd (default 0.5). Rendered with pyluxcore
        2.11 under uniform light (warp red, weft blue, no ks; 16 px, 64 spp),
        each preset shows one yarn only, at albedo 1.00 of its kd
        (`CLOTH_VISIBLE_YARN`). Written as a diffuse of that yarn's kd; the
        weave's structure and the yarns' specular (warp_ks, weft_ks) are
        dropped."""
        preset = " ".join(params.get("preset", ["denim"]))
        if preset == "wool_garbardine":  # parsematerials.cpp: the old spelling
            preset = "wool_gabardine"
        yarn = CLOTH_VISIBLE_YARN.get(preset, "warp")  # an unknown preset is denim
        colour = self.value(params, f"{yarn}_kd", RGB(0.5, 0.5, 0.5))
        self.note(what, f"the '{preset}' weave and the yarns' specular are dropped; written as a diffuse of its "
                  f"{yarn} colour (the yarn LuxCore shows for this preset)")
        return M.Diffuse(reflectance=colour)

    def velvet(self, name: str, params: dict, what: str) -> M.Material:
        """slg/materials/velvet.cpp: ``f cos = kd clamp(P(cos v) d / (4 pi
        |cos o|), 0, 1)``, P a phase function of Legendre weights p1, p2, p3,
        v the angle between the light and the reversed view, d the thickness.
        Written as a diffuse of kd times that BRDF's albedo averaged over view
        directions (`velvet_albedo`); its view dependence (dark at normal
        view, bright at grazing: the sheen) is dropped."""
        nums = [self.number(params, k, dflt) for k, dflt in
                (("p1", -2.0), ("p2", 20.0), ("p3", 2.0), ("thickness", 0.1))]
        if None in nums:
            self.note(what, "textured velvet parameters: their defaults are used for the albedo")
            nums = [-2.0, 20.0, 2.0, 0.1]
        albedo = velvet_albedo(*nums)
        kd = self.value(params, "kd", RGB(0.5, 0.5, 0.5))
        if isinstance(kd, TextureRef):
            self.note(what, f"a textured kd: its velvet albedo {albedo:.3f} is not applied")
            value = kd
        else:
            value = _scale(kd, albedo)
        self.note(what, f"written as a diffuse of kd x {albedo:.3f} (its mean albedo): the velvet sheen is "
                  "dropped")
        return M.Diffuse(reflectance=value)

    # ------------------------------------------------------------ LuxRender v1
    def luxrender(self, name: str, mat: M.Unknown) -> M.Material:
        """A LuxRender material: the five LuxCore shares through LuxCore's
        parameters (an exact translation), the others here."""
        from ..formats.luxrender import luxcore_materials as shared
        what = f"material '{name}' (LuxRender {mat.type})"
        if mat.type in shared.SHARED:
            values, notes = shared.from_luxrender(mat.type, mat.params, self.scene.textures)
            for message in notes:
                self.note(what, message)
            return getattr(self, mat.type)(name, shared.luxcore_strings(values), what)
        given = {key.split(" ", 1)[1]: (key.split(" ", 1)[0], vals) for key, vals in mat.params.items()}

        def value(key: str, kind: str, default):
            return shared.lxs_value(given.pop(key, None), kind, default, self.scene.textures)
        new = getattr(self, "lxs_" + mat.type)(name, value, what)
        for key in given:
            self.note(what, f"parameter '{key}' is not a {mat.type} parameter; ignored")
        return new

    def lxs_shinymetal(self, name: str, value, what: str) -> M.Material:
        """lux materials/shinymetal.cpp: the sum of a microfacet reflection
        (Schlick distribution of u, v; a conductor Fresnel whose normal
        reflectance is Ks, FresnelApproxEta/K) and a mirror reflection of
        Fresnel reflectance Kr with an optional thin film. Written as a mix
        of a rough and a smooth conductor of those reflectances, weighted
        as carpaint's parts (a = r/(r + g), r and g their largest channels)
        so that each keeps its size while the sum stays at most 1."""
        ks, kr = value("Ks", "color", RGB(1.0, 1.0, 1.0)), value("Kr", "color", RGB(1.0, 1.0, 1.0))
        rough = M.Roughness(value("uroughness", "float", 0.1), value("vroughness", "float", 0.1), "ggx")
        if value("film", "float", 0.0) not in (0, 0.0):
            self.note(what, "its thin film (film, filmindex) is dropped")
        value("filmindex", "float", 1.5)
        if isinstance(ks, TextureRef) or isinstance(kr, TextureRef):
            a, gloss, mirror = 0.5, ks, kr
            self.note(what, "textured Ks or Kr: written as an even mix of its glossy and mirror parts (half as "
                      "bright as LuxRender's sum)")
        else:
            g, r = float(_rgb(ks).max()), float(_rgb(kr).max())
            a = r / (r + g) if r + g > 0 else 0.5
            if g + r > 1:
                self.note(what, "its glossy and mirror parts add up to more than 1; clamped")
            gloss = RGB(*np.minimum(_rgb(ks) / max(1 - a, 1e-9), 1.0))
            mirror = RGB(*np.minimum(_rgb(kr) / max(a, 1e-9), 1.0))
        self.note(what, f"written as a mix of a rough conductor ({1 - a:.3f}) and a mirror ({a:.3f})")
        return self.mix(M.Conductor(name=f"{name}.glossy", reflectance=gloss, roughness=rough),
                        M.Conductor(name=f"{name}.mirror", reflectance=mirror), a)

    def lxs_scatter(self, name: str, value, what: str) -> M.Material:
        """lux materials/scattermaterial.cpp: a surface that scatters like a
        Schlick phase function of albedo Kd and asymmetry g (used on the
        boundary of a medium). Written as a diffuse transmission that sends
        the share (1 + g)/2 forward and (1 - g)/2 back; the lobes' shape is
        not kept."""
        kd, g = value("Kd", "color", RGB(0.9, 0.9, 0.9)), value("g", "color", 0.0)
        if isinstance(g, TextureRef):
            self.note(what, "a textured asymmetry g is read as 0")
            g = 0.0
        g = float(np.clip(_grey(g), -1.0, 1.0))
        self.note(what, f"its phase-function scattering written as a diffuse transmission ({(1 + g) / 2:.3f} "
                  "of Kd forward)")
        if isinstance(kd, TextureRef):
            return M.DiffuseTransmission(reflectance=kd, transmittance=kd, scale=0.5)
        return M.DiffuseTransmission(reflectance=_scale(kd, (1 - g) / 2), transmittance=_scale(kd, (1 + g) / 2))

    def lxs_layered(self, name: str, value, what: str) -> M.Material:
        """lux materials/layeredmaterial.cpp: up to four materials, each with
        an opacity (1) that mixes it with a null transmission, stacked by a
        LayeredBSDF that walks between them. Written as nested mixes, the
        first layer on top: ``opacity`` of a layer, the rest of what lies
        below (nothing below the last: a null); the light bouncing between
        layers is dropped."""
        layers = []
        for i in range(1, 5):
            mname = value(f"namedmaterial{i}", "string", "")
            opacity = value(f"opacity{i}", "float", 1.0)
            if mname and mname in self.scene.materials:
                self.material(mname)
                layers.append((mname, opacity))
            elif mname:
                self.note(what, f"layer material '{mname}' is not defined; skipped")
        self.note(what, "written as a mix of its layers by their opacities; the light between layers is dropped")
        below = None
        for i, (mname, opacity) in reversed(list(enumerate(layers))):
            if isinstance(opacity, (int, float)) and opacity >= 1:
                below = mname
                continue
            if below is None:
                below = f"{name}.null"
                self.scene.materials[below] = M.Interface(name=below)
            mix = M.Mix(name=f"{name}.layer{i + 1}", materials=(below, mname), amount=opacity)
            self.scene.materials[mix.name] = mix
            below = mix.name
        if below is None:
            return M.Interface()
        top = copy.copy(self.scene.materials[below])
        if below.startswith(f"{name}.layer"):
            del self.scene.materials[below]  # the top mix is the material itself
        return top

    # ------------------------------------------------------------ lights
    def laser(self, light: L.UnknownLight) -> L.Light:
        """slg/lights/laserlight.cpp: a parallel beam of `radius` from
        `position` toward `target`; irradiance ``gain * color`` inside the
        beam (or power*efficiency/(Y(color) pi r^2)). Written as a spot light
        whose cone just covers the beam's radius at the target distance D,
        with the same total power: I = E pi r^2 / solid angle ~= E D^2, so the
        irradiance is right at the target distance and falls off as 1/d^2 away
        from it."""
        from ..formats.luxcore.semantics import emission_power
        p = light.params
        pos = np.array([float(v) for v in p.get("position", ["0", "0", "0"])])
        target = np.array([float(v) for v in p.get("target", ["0", "0", "1"])])
        radius = max(float(p.get("radius", ["0.01"])[0]), 1e-6)
        colour = self.value(p, "color", 1.0)
        gain = self.value(p, "gain", 1.0)
        e = _rgb(colour) * _rgb(gain)
        m = np.asarray(light.transform, dtype=np.float64)
        world_pos = (m @ np.append(pos, 1.0))[:3]
        axis = m[:3, :3] @ (target - pos)
        dist = float(np.linalg.norm(axis))
        if dist == 0:
            dist, axis = 1.0, np.array([0.0, 0.0, 1.0])
        half = math.atan(radius / dist)
        solid = 2 * math.pi * (1 - math.cos(half))
        intensity = e * (math.pi * radius ** 2) / solid
        power = emission_power(float(p.get("power", ["0"])[0]), float(p.get("efficiency", ["0"])[0]))
        from ..formats.luxcore.read import _look_along  # the reader's frame for spot lights
        spot = L.SpotLight(name=light.name, transform=_look_along(world_pos, world_pos + axis),
                           intensity=RGB(*intensity), cone_angle=math.degrees(half), cone_delta=0.0,
                           falloff="smoothstep", power=power, medium=light.medium)
        self.note(f"light '{light.name}' (LuxCore laser)", f"a beam of radius {radius:g} written as a spot light of "
                  f"half-angle {math.degrees(half):.3g} deg reaching that radius at the target distance {dist:g}; "
                  "its irradiance is right there only (1/d^2 instead of constant)")
        return spot


# Measured, see _Converter.cloth: which yarn's kd each cloth preset shows.
CLOTH_VISIBLE_YARN = {"denim": "warp", "silk_charmeuse": "warp", "silk_shantung": "weft",
                      "cotton_twill": "warp", "wool_gabardine": "weft", "polyester_lining_cloth": "warp"}


def velvet_albedo(p1: float, p2: float, p3: float, thickness: float, n: int = 48) -> float:
    """The directional albedo of LuxCore's velvet (per unit kd) averaged
    over view directions with cosine weight, by midpoint quadrature. At
    the defaults (-2, 20, 2, 0.1) its value at a view 37 degrees off the
    normal is 0.308, which LuxCore renders as 0.316 (tests)."""
    t = (np.arange(n) + 0.5) / n * (np.pi / 2)
    ph = (np.arange(2 * n) + 0.5) / (2 * n) * (2 * np.pi)
    th, phi = np.meshgrid(t, ph, indexing="ij")
    light = np.stack([np.sin(th) * np.cos(phi), np.sin(th) * np.sin(phi), np.cos(th)], -1).reshape(-1, 3)
    d_omega = (np.sin(th) * (np.pi / 2 / n) * (np.pi / n)).reshape(-1)
    total, weight = 0.0, 0.0
    for co in np.cos(t):
        eye = np.array([math.sqrt(1 - co * co), 0.0, co])
        c = -(light @ eye)
        phase = 1 + p1 * c + p2 * 0.5 * (3 * c * c - 1) + p3 * 0.5 * (5 * c ** 3 - 3 * c)
        rho = float((np.clip(phase / (4 * np.pi) * thickness / co, 0.0, 1.0) * d_omega).sum())
        total += rho * co * math.sqrt(1 - co * co)  # cos-weighted over the view hemisphere
        weight += co * math.sqrt(1 - co * co)
    return total / weight


def _grey(v) -> float:
    return (v.r + v.g + v.b) / 3 if isinstance(v, RGB) else float(v) if isinstance(v, (int, float)) else 1.0


def _rgb(v) -> np.ndarray:
    if isinstance(v, RGB):
        return np.array(v.as_tuple(), dtype=np.float64)
    if isinstance(v, np.ndarray):
        return v.astype(np.float64)
    return np.full(3, float(v))


def _scale(v, s: float):
    if isinstance(v, RGB):
        return RGB(v.r * s, v.g * s, v.b * s)
    return float(v) * s
