"""pbrt-v4-scenes/caustic-glass converted to Mitsuba 3 matches pbrt-v4's reference.

The scene is a spot light (a delta light), a smooth glass (dielectric, eta
1.25) and a coated diffuse floor; pbrt-v4 rendered the reference with bdpt.
Mitsuba 3 has no bdpt, and each of its two unbiased integrators misses part
of this image:

- `path` (camera paths with next-event estimation) never finds a path whose
  light end is delta light -> specular vertex: the caustic the glass throws
  on the floor (mitsuba3 src/integrators/path.cpp samples emitters only at
  BSDFs with a smooth lobe, and a delta light cannot be hit).
- `ptracer` (light paths connected to the camera) never finds a path whose
  camera vertex is specular: the glass as the camera sees it
  (src/integrators/ptracer.cpp connects each vertex to the camera through
  the BSDF's eval, which is 0 for a delta BSDF).

So each pixel is judged by the render that is complete there, decided from
Mitsuba itself: a render in which the glass is the only emitter (radiance 1,
only directly visible emission) gives each pixel's filter-weighted share of
camera samples whose first hit is the glass. Where that share is 0 (floor or
background), the ptracer render holds every path pbrt-v4's bdpt finds (its
light-tracing strategy, t = 1, is the same technique). Where it is 1, the
path render holds every path of the reference except caustics seen through
the glass, and bdpt misses those too: its connections need two non-specular
vertices (pbrt-v4 src/pbrt/cpu/integrators.cpp ConnectBDPT, IsConnectible),
and the floor is a plane, which cannot see itself, so a through-glass caustic
has one diffuse vertex between specular ones (L-S-S-D-S-S-E) and no strategy
of either renderer samples it. The pixels in between (the glass's antialiased
outline) are judged by a bracket: each integrator's estimate is a lower bound
of the complete image there, and their sum an upper bound.

The converter keeps writing `path`: it is Mitsuba's general-purpose
integrator, renders media and directly visible emitters and is what the
source's integrator is closest to in scenes without a delta light behind a
specular surface; the test swaps the integrator at render time
(render_mitsuba's `integrator`). The sampler is `independent` for both: the
converter's `multijitter` (for pbrt's sobol) is a per-pixel stratification,
and Mitsuba's light tracer draws all its paths from one sequence per work
block, so a stratified pattern repeats across the image (measured: a floor
in square blotches, the median pixel 1% of the path render's).

Measured (90x128, the reference's size, 64 spp, scalar_rgb, in [0, 1]; the
reference is pbrt-v4 at 1024 spp):
- pixels: 9464 floor or background (69% of the reference's light), 1554
  glass (21%), 502 mixed, only bracketed (10%);
- floor, ptracer: mean abs diff 0.79x the seed-to-seed floor, mean 0.97x;
  the path render there is 0.72x: the caustic is 28% of the floor's light;
  ptracer on the glass pixels: 2e-5 of the reference (the mask is right);
- glass, path: 1.05x the floor, mean 0.96x; path with max_depth 7 or
  unlimited instead of 6: within the 1% seed-to-seed change of the mean;
- the 3-4% left are the conversion's approximations, the same on both sides:
  pbrt-v4's layered coateddiffuse written as Mitsuba's roughplastic with the
  albedo calibrated (passes/coated.py): the directly lit floor 0.975-0.985x,
  the caustic on it 0.956x. The smoothstep spot falloff is exact (a profile
  texture, passes/spot_profile.py); with Mitsuba's linear ramp instead it
  was 0.82x and 1.09x the floor, means 0.966x and 0.958x.
"""

from __future__ import annotations

import copy
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

import sceneport
from conftest import CORPUS, corpus_entries, entry_path
from renderers import mean_abs_diff, mean_rgb

mi = pytest.importorskip("mitsuba", reason="Mitsuba 3 not installed: pip install mitsuba")
from sceneport.assets.images import read_image  # noqa: E402
from sceneport.scene.lights import AreaEmission, SpotLight  # noqa: E402
from sceneport.scene.materials import CoatedDiffuse, Dielectric  # noqa: E402
from sceneport.verify.mitsuba import render_mitsuba  # noqa: E402

pytestmark = pytest.mark.render

SCENE = "pbrt-v4-scenes/caustic-glass"
# 64 spp: at 16 the light tracer's caustic fireflies move the floor's mean
# by 7% from seed to seed (measured 0.92x vs 0.98x); at 64 by under 1%.
SPP = 64
MASK_SPP = 64  # only directly visible emission: cheap, and edge noise only moves pixels into "mixed"
PURE = 1e-3  # a pixel is pure when less than this share of its filter weight is the other kind


def clip(a: np.ndarray) -> np.ndarray:
    """The displayable range: the caustic (up to 6 in the reference) and the
    light tracer's fireflies would otherwise decide every mean abs diff."""
    return np.clip(a, 0.0, 1.0)


def _row() -> dict:
    rows = [r for r in corpus_entries("pbrt-v4") if r["path"] == SCENE]
    ref = CORPUS / SCENE / "reference" / "pbrt-v4.exr"
    if not rows or not ref.exists():
        pytest.skip(f"{SCENE} or its reference/pbrt-v4.exr not found in the corpus at {CORPUS}")
    return rows[0]


def _at_reference_size(scene, width: int, height: int):
    """A copy of `scene` with the reference's film size, SPP and an
    independent sampler (why: the module docstring)."""
    s = copy.copy(scene)
    s.options = copy.deepcopy(scene.options)
    f = s.options.film
    f.width, f.height, f.crop = width, height, None
    s.options.sampler.spp = SPP
    s.options.sampler.kind = "independent"
    return s


def _is_glass(scene, shape) -> bool:
    m = scene.materials.get(shape.material)
    return isinstance(m, Dielectric) and m.roughness.alpha_u == 0 and m.roughness.alpha_v == 0


def _glass_share(scene, outdir: Path) -> np.ndarray:
    """Each pixel's share of camera samples (weighted by Mitsuba's pixel
    filter) whose first hit is the glass: the scene with the glass as the
    only emitter, radiance 1, rendered with only directly visible emission."""
    m = copy.copy(scene)
    m.options = copy.deepcopy(scene.options)
    m.options.film.exposure = 1.0  # the writer folds exposure into emitters
    m.lights = []
    m.shapes = [copy.copy(s) for s in scene.shapes]
    for s in m.shapes:
        s.emission = AreaEmission(radiance=1.0, two_sided=True) if _is_glass(scene, s) else None
    path = sceneport.write(m, outdir, "mitsuba-3").main_file
    share = render_mitsuba(path, None, MASK_SPP, seed=7, integrator={"type": "path", "max_depth": 1}).image
    return share[..., 0].astype(np.float64)


def _max_depth(xml_path) -> int:
    """The written integrator's max_depth, kept by the swapped-in ptracer
    (both count path segments: mitsuba3 src/integrators/ptracer.cpp, path.cpp)."""
    el = ET.parse(xml_path).getroot().find("integrator/integer[@name='max_depth']")
    return int(el.get("value")) if el is not None else -1


def _render(xml_path, kind: str, seed: int, depth: int) -> np.ndarray:
    img = render_mitsuba(xml_path, None, SPP, seed=seed, integrator={"type": kind, "max_depth": depth}).image
    return img.astype(np.float64)


@pytest.fixture(scope="module")
def caustic_glass(tmp_path_factory):
    row = _row()
    ref = read_image(str(CORPUS / SCENE / "reference" / "pbrt-v4.exr"))[..., :3].astype(np.float64)
    height, width = ref.shape[:2]
    scene = _at_reference_size(sceneport.read(entry_path(row)), width, height)
    out = tmp_path_factory.mktemp("caustic-glass")
    xml_path = sceneport.write(scene, out / "m3", "mitsuba-3").main_file
    depth = _max_depth(xml_path)
    share = _glass_share(scene, out / "mask")
    renders = {(k, seed): _render(xml_path, k, seed, depth) for k in ("path", "ptracer") for seed in (1, 2)}
    return dict(scene=scene, ref=ref, share=share, renders=renders, depth=depth, out=out,
                diffuse=share < PURE, glass=share > 1 - PURE)


def compare(img, ref, mask, img2=None):
    """(mean abs diff in [0, 1], seed-to-seed floor or None, mean ratio) over `mask`."""
    err = mean_abs_diff(clip(img[mask]), clip(ref[mask]))
    floor = None if img2 is None else mean_abs_diff(clip(img[mask]), clip(img2[mask]))
    ratio = mean_rgb(img[mask][None]) / np.maximum(mean_rgb(ref[mask][None]), 1e-9)
    return err, floor, ratio


def line(what, err, floor, ratio) -> str:
    s = f"{what}: mean abs diff {err:.4f}, floor {floor:.4f} ({err / floor:.2f}x), mean ratio {np.round(ratio, 3)}"
    print(s)
    return s


# One render's error against a converged image is about the seed-to-seed
# floor / sqrt(2) (measured 0.79x on the floor, 1.0x on the glass, with the
# reference's own noise and the approximations above); 1.5x is the bound the
# other reference tests use. The image means of a region move by under 1%
# from seed to seed at 64 spp (measured); the approximations take 3-4%, so a
# mean within 6% is right and the wrong conversions below (10-50%) are not.
ERR_BOUND = 1.5
MEAN_BOUND = 0.06


def test_caustic_glass_in_mitsuba3_matches_pbrt_v4(caustic_glass):
    cg = caustic_glass
    ref, R, diffuse, glass = cg["ref"], cg["renders"], cg["diffuse"], cg["glass"]
    mixed = ~diffuse & ~glass
    total = ref.sum()
    print(f"pixels: {diffuse.sum()} floor/background ({ref[diffuse].sum() / total:.1%} of the light), "
          f"{glass.sum()} glass ({ref[glass].sum() / total:.1%}), {mixed.sum()} mixed "
          f"({ref[mixed].sum() / total:.1%}, bracketed only); max_depth {cg['depth']}")
    # Inside the glass the share is 1 (not the film's exposure 1.5, which the writer folds into emitters).
    assert abs(cg["share"].max() - 1) < 1e-3
    assert glass.sum() > 1000 and diffuse.sum() > 5000, "the glass mask does not look like the scene"

    # The mask is right: the light tracer has nothing where the camera sees the glass first.
    assert R["ptracer", 1][glass].mean() < 0.01 * ref[glass].mean()
    # ... and the path render misses the caustic on the floor (what the light tracer is for).
    path_floor = compare(R["path", 1], ref, diffuse)[2]
    print(f"path render on the floor: mean ratio {np.round(path_floor, 3)} (the caustic is missing)")

    failures, means = [], {}
    for what, kind, mask in (("floor/background, ptracer", "ptracer", diffuse), ("glass, path", "path", glass)):
        err, floor, ratio = compare(R[kind, 1], ref, mask, R[kind, 2])
        means[kind] = ratio
        s = line(what, err, floor, ratio) + f"; seed 2: mean ratio {np.round(compare(R[kind, 2], ref, mask)[2], 3)}"
        if err > ERR_BOUND * floor or np.abs(ratio - 1).max() > MEAN_BOUND:
            failures.append(s)
    # A caustic seen through the glass, were it in the reference, would be
    # missing from the path render on the glass only: the glass's mean ratio
    # would fall below the floor's (complete) one. Measured 0.1-0.8% lower,
    # within the 1% seed-to-seed change: bdpt has none either (docstring).
    print(f"glass mean ratio minus floor mean ratio: {np.round(means['path'] - means['ptracer'], 3)}")

    # The mixed outline: each integrator a lower bound, their sum an upper one,
    # within each render's own seed-to-seed change of that sum.
    m = mixed
    lo = max(R["path", 1][m].sum(), R["ptracer", 1][m].sum())
    hi = R["path", 1][m].sum() + R["ptracer", 1][m].sum()
    slack = sum(abs(R[k, 1][m].sum() - R[k, 2][m].sum()) for k in ("path", "ptracer"))
    print(f"mixed: reference {ref[m].sum():.1f} in [{lo:.1f}, {hi:.1f}] +- {slack:.1f}")
    if not lo - slack <= ref[m].sum() <= hi + slack:
        failures.append(f"mixed pixels outside the bracket: {ref[m].sum():.1f} not in [{lo:.1f}, {hi:.1f}]")
    assert np.abs(path_floor - 1).max() > 3 * MEAN_BOUND, "path found the caustic: rethink the split"
    assert not failures, "\n".join(failures)


# Realistic conversion errors, each caught by the same bounds: the cone's
# full-intensity angle taken as its cutoff (pbrt's coneangle minus
# conedeltaangle), the coat's albedo calibration skipped (pbrt-v4's base
# reflectance written as Mitsuba's diffuse_reflectance: 0.64 for 0.416), and
# the glass's eta lost (pbrt-v4's default 1.5 for 1.25).
def _narrow_cone(scene):
    for light in scene.lights:
        if isinstance(light, SpotLight):
            light.cone_angle -= light.cone_delta


def _uncalibrated_floor(scene):
    for m in scene.materials.values():
        if isinstance(m, CoatedDiffuse):
            m.model = "mitsuba-plastic"  # the target's own model: written as is


def _default_eta(scene):
    for m in scene.materials.values():
        if isinstance(m, Dielectric):
            m.eta = 1.5


WRONG = {"spot cone 25 for 30": (_narrow_cone, "ptracer"),
         "floor albedo uncalibrated": (_uncalibrated_floor, "ptracer"),
         "glass eta 1.5 for 1.25": (_default_eta, "path")}


@pytest.mark.parametrize("name", sorted(WRONG))
def test_a_wrong_conversion_is_caught(caustic_glass, name):
    cg = caustic_glass
    mutate, kind = WRONG[name]
    wrong = copy.deepcopy(cg["scene"])
    mutate(wrong)
    xml_path = sceneport.write(wrong, cg["out"] / name.replace(" ", "-"), "mitsuba-3").main_file
    img = _render(xml_path, kind, 1, cg["depth"])
    mask = cg["diffuse"] if kind == "ptracer" else cg["glass"]
    right = cg["renders"][kind, 1], cg["renders"][kind, 2]
    floor = mean_abs_diff(clip(right[0][mask]), clip(right[1][mask]))
    err, _, ratio = compare(img, cg["ref"], mask)
    line(f"{name} ({kind})", err, floor, ratio)
    assert err > ERR_BOUND * floor or np.abs(ratio - 1).max() > MEAN_BOUND


# ---------------------------------------------------------------- without the corpus

CAUSTIC_XML = """<scene version="3.0.0">
    <integrator type="path"><integer name="max_depth" value="6"/></integrator>
    <sensor type="perspective">
        <float name="fov" value="40"/>
        <transform name="to_world"><lookat origin="0, 4, 4" target="0, 0, 0" up="0, 1, 0"/></transform>
        <sampler type="independent"><integer name="sample_count" value="16"/></sampler>
        <film type="hdrfilm"><integer name="width" value="32"/><integer name="height" value="32"/></film>
    </sensor>
    <emitter type="spot">
        <float name="cutoff_angle" value="20"/>
        <rgb name="intensity" value="20, 20, 20"/>
        <transform name="to_world"><lookat origin="0, 5, 0" target="0, 0, 0" up="0, 0, 1"/></transform>
    </emitter>
    <shape type="sphere">
        <point name="center" x="0" y="1.2" z="0"/><float name="radius" value="0.6"/>
        <bsdf type="dielectric"/>
    </shape>
    <shape type="rectangle">
        <transform name="to_world"><scale value="3"/><rotate x="1" angle="-90"/></transform>
        <bsdf type="diffuse"/>
    </shape>
</scene>
"""


def test_render_mitsuba_integrator_override(tmp_path):
    """`integrator` replaces the file's: the same integrator gives the file's
    image, and the light tracer finds the caustic under a glass ball that
    the path tracer cannot (a delta light behind a specular surface)."""
    path = tmp_path / "caustic.xml"
    path.write_text(CAUSTIC_XML)
    as_written = render_mitsuba(path, None, 16, seed=3).image
    same = render_mitsuba(path, None, 16, seed=3, integrator={"type": "path", "max_depth": 6}).image
    traced = render_mitsuba(path, None, 16, seed=3, integrator={"type": "ptracer", "max_depth": 6}).image
    assert np.array_equal(as_written, same)
    # The middle of the ball's shadow on the floor, where the ball focuses the spot.
    centre = (slice(14, 18), slice(14, 18))
    print(f"under the ball: path {as_written[centre].mean():.3f}, ptracer {traced[centre].mean():.3f}")
    assert traced[centre].mean() > 5 * as_written[centre].mean() + 0.05
