"""Materials as typed families.

Conventions:
- Roughness is the microfacet alpha itself (`Roughness`), never a renderer's
  remapped "roughness" number. Readers undo remaps; writers apply them.
- Every material shades both sides unless a wrapper or `one_sided` says so
  (pbrt's rule). Mitsuba's one-sided bsdfs are read with ``one_sided=True``
  unless wrapped in ``twosided``.
- Parameters hold a value of `spectra` or a `TextureRef`.
- Index of refraction is relative: interior over exterior.
"""

from __future__ import annotations

from dataclasses import field
from typing import Any

from .modelclass import dataclass  # dataclasses.dataclass, cheaper to create (see modelclass.py)
from .textures import Value


@dataclass
class Roughness:
    """Microfacet roughness as alpha along u and v (isotropic when equal).

    `distribution`: ``"ggx"`` (Trowbridge-Reitz) or ``"beckmann"``.
    When an alpha is a texture whose values the source remaps (pbrt
    ``remaproughness``), the texture holds the source number and `remap` names
    the mapping (``"pbrt-v3"`` polynomial, ``"pbrt-v4"`` sqrt); otherwise
    `remap` is None and the values are alphas.
    """

    alpha_u: Value = 0.0
    alpha_v: Value = 0.0
    distribution: str = "ggx"
    remap: str | None = None

    @property
    def is_smooth(self) -> bool:
        return (isinstance(self.alpha_u, (int, float)) and isinstance(self.alpha_v, (int, float))
                and self.alpha_u == 0 and self.alpha_v == 0)


@dataclass
class Material:
    """Base: `name` is the id the scene uses for it; `bump` an optional float
    texture (displacement along the normal, pbrt ``displacement``) and
    `normal_map` an image file name, both applied on top of the material."""

    name: str = ""
    bump: Value | None = None
    normal_map: str | None = None
    one_sided: bool = False


@dataclass
class Diffuse(Material):
    """Lambertian, or Oren-Nayar when `sigma` (degrees) is above 0."""

    reflectance: Value = 0.5
    sigma: Value = 0.0


@dataclass
class Dielectric(Material):
    """Glass-like interface; `thin` for a thin sheet (no refraction offset).

    `reflectance`/`transmittance` are scales on the two lobes (pbrt-v3 Kr/Kt;
    1 for a physical dielectric). `eta` may be a float or a spectrum (named
    glass or sampled) for dispersion."""

    eta: Value = 1.5
    roughness: Roughness = field(default_factory=Roughness)
    thin: bool = False
    reflectance: Value = 1.0
    transmittance: Value = 1.0


@dataclass
class Conductor(Material):
    """Metal with complex IOR (`eta`, `k`), or, when `reflectance` is set,
    a metal given by its normal-incidence reflectance colour (pbrt-v4
    ``reflectance``; a v3 ``mirror`` is reflectance Kr with roughness 0).
    A named metal keeps its named spectra so that writers can use presets."""

    eta: Value | None = None
    k: Value | None = None
    reflectance: Value | None = None
    roughness: Roughness = field(default_factory=Roughness)


@dataclass
class CoatedDiffuse(Material):
    """A diffuse base under a dielectric coat (pbrt plastic/uber/substrate,
    pbrt-v4 coateddiffuse, Mitsuba plastic, LuxCore glossy).

    `specular` scales the coat's reflection (pbrt-v3 ``Ks``; 1 for a
    physical coat). `model` records the source's lobe model, which writers use
    to choose the closest target (``"layered"``: pbrt-v4 stochastic layering;
    ``"pbrt-v3-plastic"``: diffuse + Fresnel-weighted microfacet, no
    coupling; ``"pbrt-v3-uber"``: the same with the coat's own Fresnel and
    eta; ``"ashikhmin-shirley"``: pbrt-v3 substrate, LuxCore glossy;
    ``"mitsuba-plastic"``)."""

    diffuse: Value = 0.5
    specular: Value = 1.0
    eta: Value = 1.5
    roughness: Roughness = field(default_factory=Roughness)
    thickness: Value = 0.01
    albedo: Value = 0.0  # of the medium between the layers (pbrt-v4)
    g: Value = 0.0
    model: str = "layered"
    max_depth: int = 10
    n_samples: int = 1


@dataclass
class CoatedConductor(Material):
    """A conductor under a dielectric coat (pbrt-v4 coatedconductor)."""

    conductor_eta: Value | None = None
    conductor_k: Value | None = None
    reflectance: Value | None = None
    conductor_roughness: Roughness = field(default_factory=Roughness)
    interface_eta: Value = 1.5
    interface_roughness: Roughness = field(default_factory=Roughness)
    thickness: Value = 0.01
    albedo: Value = 0.0
    g: Value = 0.0
    max_depth: int = 10
    n_samples: int = 1


@dataclass
class DiffuseTransmission(Material):
    """Lambertian reflection plus Lambertian transmission (pbrt translucent,
    diffusetransmission, Mitsuba difftrans, LuxCore mattetranslucent).
    `scale` multiplies both (pbrt-v4)."""

    reflectance: Value = 0.25
    transmittance: Value = 0.25
    scale: Value = 1.0


@dataclass
class Mix(Material):
    """Two materials mixed by `amount`, which weights `materials[1]`:
    ``(1 - amount) * materials[0] + amount * materials[1]``.

    `stochastic` is True when the source picks one material per hit with that
    probability (pbrt-v4) rather than blending the lobes; the expected result
    is the same. Entries are material names of `Scene.materials`."""

    materials: tuple[str, str] = ("", "")
    amount: Value = 0.5
    stochastic: bool = False


@dataclass
class TwoSided(Material):
    """Shades both sides with `front` (and `back` when set, Mitsuba)."""

    front: str = ""
    back: str | None = None


@dataclass
class Interface(Material):
    """No surface: marks a boundary between media (pbrt interface/""/none,
    Mitsuba null, LuxCore null)."""


@dataclass
class Principled(Material):
    """The Disney/principled BSDF (pbrt-v3 disney, Mitsuba principled,
    LuxCore disney). Parameter names follow Burley 2015."""

    base_color: Value = 0.5
    metallic: Value = 0.0
    roughness: Value = 0.5  # Burley's perceptual roughness, alpha = r^2
    specular: Value = 0.5
    specular_tint: Value = 0.0
    anisotropic: Value = 0.0
    sheen: Value = 0.0
    sheen_tint: Value = 0.5
    clearcoat: Value = 0.0
    clearcoat_gloss: Value = 1.0
    eta: Value = 1.5
    spec_trans: Value = 0.0
    diff_trans: Value = 0.0
    flatness: Value = 0.0
    thin: bool = False
    scatter_distance: Value = 0.0
    # Which BRDF the numbers mean: "disney" (Burley 2015, as Mitsuba 3's
    # principled evaluates it), or "gltf" (glTF 2.0 Appendix B: Lambert
    # diffuse weighted by 1 - Schlick F, GGX specular with F0 0.04; metals
    # Schlick of the base colour). Writers choose the closest target BSDF.
    model: str = "disney"


@dataclass
class Subsurface(Material):
    """Subsurface scattering under a dielectric boundary (pbrt subsurface,
    kdsubsurface). Coefficients per unit length times `scale`; or a named
    measured medium (`preset`), or a diffuse `reflectance` with mean free path
    (pbrt-v3 kdsubsurface, pbrt-v4 ``reflectance``)."""

    eta: Value = 1.33
    sigma_a: Value | None = None
    sigma_s: Value | None = None
    reflectance: Value | None = None
    mfp: Value | None = None
    preset: str | None = None
    scale: Value = 1.0
    g: Value = 0.0
    roughness: Roughness = field(default_factory=Roughness)


@dataclass
class Hair(Material):
    """A hair fibre: Chiang et al. 2016 with d'Eon's azimuthal terms, in
    pbrt's parametrisation (pbrt-v3 src/materials/hair.cpp, pbrt-v4 HairBxDF;
    Mitsuba 3 hair is the same model). Formulas: `formats/hair.py`.

    Absorption is the first set of: `sigma_a` (per unit hair radius),
    `reflectance` (pbrt ``color``/``reflectance``, turned into sigma_a with
    `beta_n`), melanin concentrations `eumelanin`/`pheomelanin` (the
    defaults are pbrt's "brown-ish" 1.3 and 0). `eta` is the fibre's index,
    `beta_m`/`beta_n` the longitudinal/azimuthal roughness in [0, 1], `alpha`
    the scale tilt in degrees. pbrt takes the offset across the fibre from
    the curve's v (h = 2v - 1); Mitsuba 3 computes it from the geometry."""

    sigma_a: Value | None = None
    reflectance: Value | None = None
    eumelanin: Value = 1.3
    pheomelanin: Value = 0.0
    eta: Value = 1.55
    beta_m: Value = 0.3
    beta_n: Value = 0.3
    alpha: Value = 2.0


@dataclass
class Measured(Material):
    """A measured BSDF file (pbrt-v4 measured, Mitsuba measured)."""

    filename: str = ""


@dataclass
class Unknown(Material):
    """A material the model has no family for: the source type and parameters
    in the source's vocabulary, so the same-format writer can keep it and
    other writers can say what they lose."""

    type: str = ""
    source_format: str = ""
    params: dict[str, Any] = field(default_factory=dict)


def dependency_order(materials: dict[str, Material], names=None) -> list[str]:
    """The names of `materials` (taken in the order of `names`, default the
    dict's) with every mix and two-sided material after the materials it
    refers to, as writers that resolve references in document order need.
    A material that refers to itself through mixes is an error."""
    from ..diagnostics import SceneError
    order: list[str] = []
    seen: set[str] = set()

    def visit(name: str, stack: tuple = ()) -> None:
        if name in seen or name not in materials:
            return
        if name in stack:
            raise SceneError(f"material '{name}' refers to itself through mix/twosided")
        m = materials[name]
        for dep in (m.materials if isinstance(m, Mix) else (m.front, m.back) if isinstance(m, TwoSided) else ()):
            if dep:
                visit(dep, stack + (name,))
        seen.add(name)
        order.append(name)

    for name in (materials if names is None else names):
        visit(name)
    return order
