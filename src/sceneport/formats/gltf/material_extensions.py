"""The KHR_materials_* extensions beyond ior/transmission/emissive_strength,
lowered onto the canonical `Principled` material (Burley 2012/2015 as
Mitsuba 3 implements it: mitsuba3 src/bsdfs/principled.cpp) or, for unlit,
onto an emitting black diffuse.

Each extension's parameters are those of its Khronos README; what the
principled model cannot hold is reported `approximated` or `dropped`.
"""

from __future__ import annotations

import math

from ...scene import materials as M
from ...scene import media as MD
from ...scene.spectra import RGB

FORMAT = "gltf"
READ = {"KHR_materials_clearcoat", "KHR_materials_sheen", "KHR_materials_specular", "KHR_materials_volume",
        "KHR_materials_unlit", "KHR_materials_anisotropy", "KHR_materials_iridescence", "KHR_materials_dispersion",
        "KHR_materials_diffuse_transmission"}


def lower(r, ext: dict, p: M.Principled, index: int, m, base_factor) -> M.Material:
    """The material of glTF material `index` (object `m`), from its principled
    reading `p`, its baseColorFactor and the extension objects `ext` (`r`:
    the reader, for values and notes)."""
    name = p.name
    # Burley's specular is F0 / 0.08 (mitsuba3 principled.cpp: eta = 2 / (1 - sqrt(0.08 specular)) - 1);
    # keep it consistent with the eta of KHR_materials_ior for writers that take specular.
    if isinstance(p.eta, (int, float)):
        p.specular = round(_f0(p.eta) / 0.08, 12)
    if "KHR_materials_specular" in ext:
        _specular(r, ext["KHR_materials_specular"], p, name)
    if "KHR_materials_clearcoat" in ext:
        _clearcoat(r, ext["KHR_materials_clearcoat"], p, name)
    if "KHR_materials_sheen" in ext:
        _sheen(r, ext["KHR_materials_sheen"], p, name)
    if "KHR_materials_anisotropy" in ext:
        _anisotropy(r, ext["KHR_materials_anisotropy"], p, name)
    if "KHR_materials_iridescence" in ext:
        _iridescence(r, ext["KHR_materials_iridescence"], name)
    if "KHR_materials_dispersion" in ext:
        _dispersion(r, ext["KHR_materials_dispersion"], p, name)
    if "KHR_materials_diffuse_transmission" in ext:
        _diffuse_transmission(r, ext["KHR_materials_diffuse_transmission"], p, name, base_factor,
                              "KHR_materials_volume" in ext)
    if "KHR_materials_volume" in ext:
        _volume(r, ext["KHR_materials_volume"], p, name, index)
    elif not _is_zero(p.spec_trans):
        # KHR_materials_volume README: without the extension a material is
        # thin-walled (light crosses it unrefracted)
        p.thin = True
        _note(r, "approximated", f"material '{name}': transmission without KHR_materials_volume is a thin wall",
              r.loc(m), "note")
    if "KHR_materials_unlit" in ext:
        return _unlit(r, ext["KHR_materials_unlit"], p, name, index, m, base_factor)
    return p


def _f0(eta: float) -> float:
    return ((eta - 1.0) / (eta + 1.0)) ** 2


def _note(r, code: str, message: str, where, severity: str | None = None) -> None:
    kw = {"severity": severity} if severity else {}
    r.diags.add(code, message, where, formats=(FORMAT,), **kw)


def _drop_textures(r, o, what: str, keys) -> None:
    for k in keys:
        if k in o:
            o.take(k)
            _note(r, "approximated", f"{what}: {k} dropped; its factor is used", r.loc(o, k))


def _specular(r, o, p: M.Principled, name: str) -> None:
    """KHR_materials_specular: dielectric F0 = min(F0(ior) * specularColor, 1)
    * specularFactor. Principled has a scalar specular (F0 = 0.08 specular)
    whose tint is the base colour's hue, not a free colour."""
    what = f"material '{name}' KHR_materials_specular"
    factor = r.number(o, "specularFactor", 1.0)
    colour = r.floats(o, "specularColorFactor", 3, [1.0, 1.0, 1.0])
    _drop_textures(r, o, what, ("specularTexture", "specularColorTexture"))
    eta = p.eta if isinstance(p.eta, (int, float)) else 1.5
    level = sum(colour) / 3.0
    if max(colour) - min(colour) > 1e-6:
        _note(r, "approximated", f"{what}: specularColorFactor {colour} taken as its mean {level:g} (principled "
              "tints the specular only toward the base colour)", r.loc(o, "specularColorFactor"))
    f0 = min(_f0(eta) * level, 1.0) * factor
    p.specular = round(f0 / 0.08, 12)
    if not _is_zero(p.spec_trans):
        # the ior also bends the transmitted light: it stays; writers that take eta reflect F0(ior)
        _note(r, "approximated", f"{what}: with transmission the ior {eta:g} is kept for refraction; the "
              f"specular level ({p.specular:g}) reaches only targets that take principled specular", r.loc(o))
    else:
        # the eta whose Fresnel F0 is f0, so that eta- and specular-taking writers agree
        s = math.sqrt(min(f0, 0.999))
        p.eta = (1.0 + s) / (1.0 - s)
        if factor != 1.0:
            _note(r, "approximated", f"{what}: specularFactor {factor:g} also scales F90 in glTF; principled "
                  "reflects fully at grazing angles", r.loc(o, "specularFactor"), "note")


def _clearcoat(r, o, p: M.Principled, name: str) -> None:
    """KHR_materials_clearcoat: a GGX coat of ior 1.5 and alpha = r^2 over the
    material, weighted by clearcoatFactor. Principled's clearcoat is a GTR1
    lobe of weight 0.25 clearcoat and alpha lerp(0.1, 0.001, gloss)
    (mitsuba3 principled.cpp), so gloss = (0.1 - r^2) / 0.099 clamped."""
    what = f"material '{name}' KHR_materials_clearcoat"
    factor = r.number(o, "clearcoatFactor", 0.0)
    rough = r.number(o, "clearcoatRoughnessFactor", 0.0)
    _drop_textures(r, o, what, ("clearcoatTexture", "clearcoatRoughnessTexture"))
    if "clearcoatNormalTexture" in o:
        o.take("clearcoatNormalTexture")
        _note(r, "dropped", f"{what}: clearcoatNormalTexture dropped (the coat uses the surface's normal)",
              r.loc(o, "clearcoatNormalTexture"))
    p.clearcoat = factor
    p.clearcoat_gloss = min(max((0.1 - rough * rough) / 0.099, 0.0), 1.0)
    if factor:
        _note(r, "approximated", f"{what}: a principled clearcoat {factor:g} with gloss {p.clearcoat_gloss:.3g} "
              f"(Burley's GTR1 coat at a quarter weight, alpha 0.1 to 0.001; glTF's is a full GGX coat of "
              f"alpha {rough * rough:.3g})", r.loc(o))


def _sheen(r, o, p: M.Principled, name: str) -> None:
    """KHR_materials_sheen: a Charlie sheen lobe of colour sheenColorFactor
    and its own roughness. Principled's sheen is a Schlick-weighted lobe of
    weight `sheen`, white mixed toward the base colour's hue by `sheen_tint`:
    sheen = the colour's maximum; tint 0 for a grey colour, else 1."""
    what = f"material '{name}' KHR_materials_sheen"
    colour = r.floats(o, "sheenColorFactor", 3, [0.0, 0.0, 0.0])
    rough = r.number(o, "sheenRoughnessFactor", 0.0)
    _drop_textures(r, o, what, ("sheenColorTexture", "sheenRoughnessTexture"))
    p.sheen = max(colour)
    grey = max(colour) - min(colour) <= 1e-6
    p.sheen_tint = 0.0 if grey else 1.0
    if p.sheen:
        _note(r, "approximated", f"{what}: a principled sheen {p.sheen:g}, "
              + ("untinted" if grey else "tinted by the base colour's hue, not sheenColorFactor's")
              + f"; sheenRoughnessFactor {rough:g} has no principled counterpart", r.loc(o))


def _anisotropy(r, o, p: M.Principled, name: str) -> None:
    """KHR_materials_anisotropy: GGX alphas alpha_t = mix(a, 1, strength^2)
    along the (rotated) tangent and alpha_b = a across it, a = roughness^2.
    Principled's are a / aspect and a * aspect with aspect =
    sqrt(1 - 0.9 anisotropic) (mitsuba3 src/bsdfs/principledhelpers.h
    calc_dist_params), so anisotropic = (1 - alpha_b / alpha_t) / 0.9 and the
    roughness becomes that of the alphas' geometric mean."""
    what = f"material '{name}' KHR_materials_anisotropy"
    strength = r.number(o, "anisotropyStrength", 0.0)
    rotation = r.number(o, "anisotropyRotation", 0.0)
    if "anisotropyTexture" in o:
        o.take("anisotropyTexture")
        _note(r, "dropped", f"{what}: anisotropyTexture (direction and strength per texel) dropped; "
              "anisotropyStrength is used along the tangent", r.loc(o, "anisotropyTexture"))
    if strength == 0.0:
        return
    if not isinstance(p.roughness, (int, float)):
        _note(r, "dropped", f"{what}: strength {strength:g} dropped: the roughness is a texture", r.loc(o))
        return
    alpha = p.roughness ** 2
    alpha_t = alpha + (1.0 - alpha) * strength ** 2
    if alpha_t <= 0.0:
        return
    ratio = alpha / alpha_t
    p.anisotropic = min(max((1.0 - ratio) / 0.9, 0.0), 1.0)
    p.roughness = math.sqrt(math.sqrt(alpha_t * alpha))
    clamped = " (clamped: principled's alphas differ by 10x at most)" if ratio < 0.1 else ""
    _note(r, "approximated", f"{what}: alphas ({alpha_t:.3g}, {alpha:.3g}) as principled anisotropic "
          f"{p.anisotropic:.3g} and roughness {p.roughness:.3g}{clamped}, along the mesh's tangent"
          + (f"; anisotropyRotation {rotation:g} dropped" if rotation else ""), r.loc(o))


def _iridescence(r, o, name: str) -> None:
    """KHR_materials_iridescence: a thin-film interference layer; no material
    of the model (nor principled in pbrt, Mitsuba or LuxCore) has one."""
    what = f"material '{name}' KHR_materials_iridescence"
    factor = r.number(o, "iridescenceFactor", 0.0)
    ior = r.number(o, "iridescenceIor", 1.3)
    lo = r.number(o, "iridescenceThicknessMinimum", 100.0)
    hi = r.number(o, "iridescenceThicknessMaximum", 400.0)
    for k in ("iridescenceTexture", "iridescenceThicknessTexture"):
        o.take(k)
    if factor:
        _note(r, "dropped", f"{what}: the thin film (factor {factor:g}, ior {ior:g}, {lo:g}-{hi:g} nm) is dropped: "
              "the canonical materials have no thin-film interference", r.loc(o))


def _dispersion(r, o, p: M.Principled, name: str) -> None:
    """KHR_materials_dispersion: dispersion = 20 / Abbe number of the
    transmitted light; the principled eta is one number."""
    dispersion = r.number(o, "dispersion", 0.0)
    if dispersion:
        _note(r, "dropped", f"material '{name}' KHR_materials_dispersion: dispersion {dispersion:g} (Abbe number "
              f"{20.0 / dispersion:.3g}) dropped: the principled material has one ior, {p.eta}", r.loc(o))


def _diffuse_transmission(r, o, p: M.Principled, name: str, base_factor, has_volume: bool) -> None:
    """KHR_materials_diffuse_transmission: the diffuse lobe split into
    (1 - factor) Lambertian reflection and `factor` Lambertian transmission
    tinted by diffuseTransmissionColorFactor. Burley's thin principled has
    the same split with diff_trans in [0, 2], diff_trans / 2 transmitted
    (pbrt-v3 src/materials/disney.cpp: dt = diffTrans / 2; Mitsuba 3
    principledthin), tinted by the base colour."""
    what = f"material '{name}' KHR_materials_diffuse_transmission"
    factor = r.number(o, "diffuseTransmissionFactor", 0.0)
    colour = r.floats(o, "diffuseTransmissionColorFactor", 3, [1.0, 1.0, 1.0])
    _drop_textures(r, o, what, ("diffuseTransmissionTexture", "diffuseTransmissionColorTexture"))
    if not factor:
        return
    p.diff_trans = 2.0 * factor
    if not has_volume:
        p.thin = True  # KHR_materials_volume README: without a volume the surface is a thin wall
    tint = "" if colour == list(base_factor[:3]) else \
        f"; the transmitted light is tinted by the base colour, not diffuseTransmissionColorFactor {colour}"
    _note(r, "approximated", f"{what}: a principled diff_trans {p.diff_trans:g} ({factor:g} of the diffuse light "
          "transmitted" + (", thin-walled" if p.thin else ", into the volume") + f"){tint}", r.loc(o))


def _volume(r, o, p: M.Principled, name: str, index: int) -> None:
    """KHR_materials_volume: the mesh encloses an absorbing medium; light
    keeps attenuationColor after attenuationDistance, so sigma_a =
    -ln(colour) / distance (Beer-Lambert), no scattering. thicknessFactor
    (default 0) is a rasteriser's stand-in for the geometry; 0 says the
    material is thin-walled (no volume)."""
    what = f"material '{name}' KHR_materials_volume"
    thickness = r.number(o, "thicknessFactor", 0.0)
    distance = r.number(o, "attenuationDistance", math.inf)
    colour = r.floats(o, "attenuationColor", 3, [1.0, 1.0, 1.0])
    if "thicknessTexture" in o:
        o.take("thicknessTexture")
        _note(r, "dropped", f"{what}: thicknessTexture dropped (a path tracer traces the mesh's real thickness)",
              r.loc(o, "thicknessTexture"), "note")
    if thickness == 0.0:
        p.thin = True
        _note(r, "approximated", f"{what}: thicknessFactor 0 is a thin-walled material; no medium", r.loc(o), "note")
        return
    if _is_zero(p.spec_trans) and _is_zero(p.diff_trans):
        _note(r, "dropped", f"{what}: the material transmits no light, so its volume is not seen; no medium",
              r.loc(o))
        return
    if math.isinf(distance) or distance <= 0.0 or colour == [1.0, 1.0, 1.0]:
        return  # a clear volume: glass with nothing inside
    if min(colour) <= 0.0:
        _note(r, "approximated", f"{what}: attenuationColor {colour} has a zero channel (infinite absorption); "
              "clamped to 1e-6", r.loc(o, "attenuationColor"))
    sigma_a = RGB(*(-math.log(max(c, 1e-6)) / distance for c in colour))
    medium_name = f"{name}-volume"
    r.scene.media[medium_name] = MD.HomogeneousMedium(name=medium_name, sigma_a=sigma_a, sigma_s=0.0)
    r.material_medium[index] = medium_name
    _note(r, "approximated", f"{what}: thicknessFactor {thickness:g} dropped; the medium fills the mesh "
          "(a closed surface is assumed)", r.loc(o, "thicknessFactor"), "note")


def _unlit(r, o, p: M.Principled, name: str, index: int, m, base_factor) -> M.Material:
    """KHR_materials_unlit: the surface shows its base colour whatever the
    lighting. A renderer gets that from emission of the base colour on a
    black diffuse; it then also lights its surroundings."""
    colour = p.base_color
    if not isinstance(colour, RGB):
        colour = RGB(*base_factor[:3])
        _note(r, "approximated", f"material '{name}' KHR_materials_unlit: the base colour texture is not an "
              f"emission in the model; the emission is baseColorFactor {base_factor[:3]}", r.loc(o))
    r.material_emission[index] = colour
    r.two_sided_emission.add(index)  # the colour shows on both sides, as the material shades both
    _note(r, "approximated", f"material '{name}' KHR_materials_unlit: an emission of the base colour on a black "
          "diffuse (the shape also lights the scene)", r.loc(m), "warning")
    return M.Diffuse(name=name, reflectance=0.0)


def _is_zero(v) -> bool:
    return isinstance(v, (int, float)) and v == 0
