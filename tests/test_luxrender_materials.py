"""LuxRender v1's own materials (glossycoating, glossytranslucent, carpaint,
cloth, velvet, shinymetal, scatter, layered): read and kept in LuxRender's
vocabulary, written back exactly, translated exactly to and from LuxCore's
versions of the five they share (formats/luxrender/luxcore_materials.py),
approximated for the other targets (passes/foreign_materials.py).

Renders use LuxCore (in a child process: pyluxcore is never imported here),
LuxRender v1 files through ParseLXS (tests/test_luxrender_parselxs.py), and
Mitsuba 3, on a plane under a uniform white sky seen 37 degrees off its
normal (16 x 16 px, 64 spp), so that the image mean is the material's albedo
for that view.
"""

from __future__ import annotations

import re

import numpy as np
import pytest

import sceneport
from sceneport.diagnostics import SceneError
from sceneport.scene import materials as M
from test_luxcore_foreign import MATERIALS as LUXCORE_MATERIALS, PLANE_UNDER_SKY, _mitsuba_mean
from test_luxcore_helpers import require_pyluxcore

LXS_HEAD = """LookAt 0 -3 4  0 0 0  0 0 1
Camera "perspective" "float fov" [20]
Film "fleximage" "integer xresolution" [16] "integer yresolution" [16]
WorldBegin
LightSource "infinite" "color L" [1 1 1]
"""
LXS_PLANE = """NamedMaterial "test"
Shape "trianglemesh" "integer indices" [0 1 2 0 2 3] "point P" [-50 -50 0 50 -50 0 50 50 0 -50 50 0]
"""
# As test_luxcore_foreign's: a black floor hides the lower sky from a translucent plane.
LXS_FLOOR = """MakeNamedMaterial "black" "string type" ["matte"] "color Kd" [0 0 0]
NamedMaterial "black"
Shape "trianglemesh" "integer indices" [0 1 2 0 2 3] "point P" [-50 -50 -0.5 50 -50 -0.5 50 50 -0.5 -50 50 -0.5]
"""

# Each material with every parameter that ParseLXS would otherwise fill with
# LuxCore's defaults given explicitly (its faults, luxparse.y: velvet drops
# "thickness" and uses p1 2 / p3 -2; cloth asks for "weft_kd" where LuxRender
# writes "weft_Kd", and takes warp from weft). The cloth case has equal yarns.
LXS_MATERIALS = {
    "glossycoating": 'MakeNamedMaterial "base" "string type" ["matte"] "color Kd" [0.5 0.3 0.2]\n'
                     'MakeNamedMaterial "test" "string type" ["glossycoating"] "string basematerial" ["base"] '
                     '"color Ks" [0.05 0.05 0.05] "float uroughness" [0.1] "float vroughness" [0.1]\n',
    "glossytranslucent": 'MakeNamedMaterial "test" "string type" ["glossytranslucent"] "color Kd" [0.4 0.4 0.2] '
                         '"color Kt" [0.5 0.6 0.5] "color Ks" [0.5 0.5 0.5]\n' + LXS_FLOOR,
    "carpaint": 'MakeNamedMaterial "test" "string type" ["carpaint"] "string name" ["2k acrylack"]\n',
    "cloth": 'MakeNamedMaterial "test" "string type" ["cloth"] "string presetname" ["denim"] '
             '"color warp_Kd" [0.2 0.3 0.6] "color weft_Kd" [0.2 0.3 0.6] "color warp_Ks" [0.1 0.1 0.1] '
             '"color weft_Ks" [0.1 0.1 0.1]\n',
    "velvet": 'MakeNamedMaterial "test" "string type" ["velvet"] "color Kd" [0.6 0.5 0.4] "float p1" [-2] '
              '"float p2" [20] "float p3" [2]\n',
    "shinymetal": 'MakeNamedMaterial "test" "string type" ["shinymetal"] "color Ks" [0.2 0.2 0.2] '
                  '"color Kr" [0.5 0.4 0.3] "float uroughness" [0.1] "float vroughness" [0.1]\n',
    "scatter": 'MakeNamedMaterial "test" "string type" ["scatter"] "color Kd" [0.8 0.8 0.8] "color g" [0 0 0]\n'
               + LXS_FLOOR,
    "layered": 'MakeNamedMaterial "top" "string type" ["matte"] "color Kd" [0.8 0.8 0.8]\n'
               'MakeNamedMaterial "bottom" "string type" ["matte"] "color Kd" [0.2 0.2 0.2]\n'
               'MakeNamedMaterial "test" "string type" ["layered"] "string namedmaterial1" ["top"] '
               '"float opacity1" [0.5] "string namedmaterial2" ["bottom"]\n',
}
SHARED = ("glossycoating", "glossytranslucent", "carpaint", "cloth", "velvet")


def lxs(tmp_path, body: str, name: str = "t") -> str:
    path = tmp_path / f"{name}.lxs"
    path.write_text(LXS_HEAD + body + LXS_PLANE + "WorldEnd\n")
    return str(path)


def scn(tmp_path, body: str, name: str = "t") -> str:
    (tmp_path / f"{name}.scn").write_text(PLANE_UNDER_SKY + body)
    cfg = tmp_path / f"{name}.cfg"
    cfg.write_text(f"scene.file = {name}.scn\nfilm.width = 16\nfilm.height = 16\n")
    return str(cfg)


def scn_text(out) -> str:
    return open(out.main_file.replace(".cfg", ".scn")).read()


def props(text: str, material: str = "test") -> dict[str, str]:
    pre = f"scene.materials.{material}."
    return {ln.split(" = ")[0][len(pre):]: ln.split(" = ", 1)[1].strip('"') for ln in text.splitlines()
            if ln.startswith(pre)}


def floats(text: str) -> list[float]:
    return [float(x) for x in text.split()]


# ------------------------------------------------------------------ reading

@pytest.mark.parametrize("case", sorted(LXS_MATERIALS))
def test_each_material_is_read_and_kept_in_luxrender_vocabulary(case, tmp_path):
    scene = sceneport.read(lxs(tmp_path, LXS_MATERIALS[case]))
    test = scene.materials["test"]
    assert isinstance(test, M.Unknown) and test.type == case and test.source_format == "luxrender"
    line = next(ln for ln in LXS_MATERIALS[case].splitlines() if '"test"' in ln)
    for decl in re.findall(r'"(\w+ \w+)" \[', line):
        if decl != "string type":
            assert decl in test.params, (decl, test.params)
    assert not scene.diagnostics.by_code("unused-parameter")


def test_a_parameter_luxrender_does_not_read_is_named_with_its_location(tmp_path):
    # shinymetal.cpp reads uroughness/vroughness only: "roughness" is ignored by LuxRender
    body = 'MakeNamedMaterial "test" "string type" ["shinymetal"] "float roughness" [0.2]\n'
    scene = sceneport.read(lxs(tmp_path, body))
    unused = scene.diagnostics.by_code("unused-parameter")
    assert len(unused) == 1 and "roughness" in unused[0].message
    assert (unused[0].loc.line, unused[0].loc.col) == (6, 55)
    assert "float roughness" not in scene.materials["test"].params


def test_a_coating_without_its_base_is_an_error_with_location(tmp_path):
    body = 'MakeNamedMaterial "test" "string type" ["glossycoating"] "string basematerial" ["nowhere"]\n'
    with pytest.raises(SceneError) as e:
        sceneport.read(lxs(tmp_path, body))
    assert "nowhere" in str(e.value) and re.search(r"t\.lxs:6:\d+", str(e.value)), str(e.value)


# ------------------------------------------------------------------ LuxRender -> LuxRender

@pytest.mark.parametrize("case", sorted(LXS_MATERIALS))
def test_lxs_round_trip_keeps_the_material_exactly(case, tmp_path):
    a = sceneport.read(lxs(tmp_path, LXS_MATERIALS[case]))
    out = sceneport.write(a, tmp_path / "out", "luxrender")
    b = sceneport.read(out.main_file)
    assert isinstance(b.materials["test"], M.Unknown) and b.materials["test"].type == case
    assert b.materials["test"].params == a.materials["test"].params
    assert not [d for d in out.diagnostics if d.code in ("approximated", "dropped") and "test" in d.message]


def test_a_coating_is_written_after_its_base(tmp_path):
    # LuxRender (core/context.cpp) and ParseLXS resolve "basematerial" when they read it
    body = ('MakeNamedMaterial "zbase" "string type" ["matte"]\n'
            'MakeNamedMaterial "test" "string type" ["glossycoating"] "string basematerial" ["zbase"]\n')
    out = sceneport.write(sceneport.read(lxs(tmp_path, body)), tmp_path / "out", "luxrender")
    text = open(out.main_file).read()
    assert text.index('MakeNamedMaterial "zbase"') < text.index('MakeNamedMaterial "test"')


# ------------------------------------------------------------------ LuxRender <-> LuxCore, the text

def test_luxrender_defaults_are_written_for_luxcore_explicitly(tmp_path):
    """Where LuxRender's default differs from LuxCore's, the LuxCore output
    carries LuxRender's (lux materials/*.cpp against parsematerials.cpp)."""
    body = ('MakeNamedMaterial "b" "string type" ["matte"]\n'
            'MakeNamedMaterial "coat" "string type" ["glossycoating"] "string basematerial" ["b"]\n'
            'MakeNamedMaterial "gt" "string type" ["glossytranslucent"] "float uroughness" [0.3]\n'
            'MakeNamedMaterial "gt2" "string type" ["glossytranslucent"] "bool onesided" ["false"]\n'
            'MakeNamedMaterial "cl" "string type" ["cloth"] "string presetname" ["wool_gabardine"]\n'
            'MakeNamedMaterial "ve" "string type" ["velvet"]\n'
            'MakeNamedMaterial "cp" "string type" ["carpaint"] "string name" ["no such paint"]\n'
            'MakeNamedMaterial "test" "string type" ["matte"]\n')
    out = sceneport.write(sceneport.read(lxs(tmp_path, body)), tmp_path / "out", "luxcore")
    text = scn_text(out)
    coat, gt, gt2, cl, ve, cp = (props(text, n) for n in ("coat", "gt", "gt2", "cl", "ve", "cp"))
    assert coat["type"] == "glossycoating" and coat["base"] == "b"
    assert floats(coat["ks"]) == [1, 1, 1]  # glossy2.cpp GlossyCoating: Ks 1 (LuxCore 0.5)
    assert floats(gt["kd"]) == [1, 1, 1] and floats(gt["kt"]) == [1, 1, 1] and floats(gt["ks"]) == [1, 1, 1]
    # onesided (default): the back coat is the front coat
    assert floats(gt["uroughness_bf"]) == [0.3] and floats(gt["ks_bf"]) == [1, 1, 1]
    # onesided false: backface_* with their own defaults, 0 (glossytranslucent.cpp)
    assert floats(gt2["ks_bf"]) == [0, 0, 0] and floats(gt2["uroughness_bf"]) == [0]
    assert cl["preset"] == "wool_gabardine" and floats(cl["warp_kd"]) == [0, 0, 0]  # cloth.cpp: yarns 0
    assert floats(ve["kd"]) == [0.3, 0.3, 0.3] and floats(ve["thickness"]) == [0.1]  # velvet.cpp: Kd 0.3
    # carpaint.cpp DataFromName: an unknown name is the first preset
    assert cp["preset"] == "ford f8" and "kd" not in cp
    assert any("no such paint" in d.message for d in out.diagnostics)


def test_luxcore_defaults_are_written_for_luxrender_explicitly(tmp_path):
    body = """scene.materials.ve.type = velvet
scene.materials.cl.type = cloth
scene.materials.cl.preset = wool_garbardine
scene.materials.gt.type = glossytranslucent
scene.materials.gt.ks_bf = 0.2 0.2 0.2
scene.materials.coat.type = glossycoating
scene.materials.coat.base = ve
scene.materials.test.type = matte
"""
    scene = sceneport.read(scn(tmp_path, body))
    out = sceneport.write(scene, tmp_path / "out", "luxrender")
    text = open(out.main_file).read()

    def decl(name):
        return re.search(rf'MakeNamedMaterial "{name}".*?(?=MakeNamedMaterial|\Z)', text, re.S).group(0)
    assert '"string type" ["velvet"]' in decl("ve") and '"color Kd" [0.5 0.5 0.5]' in decl("ve")
    # LuxCore's old spelling, which LuxRender does not know (it would fall back to denim)
    assert '"string presetname" ["wool_gabardine"]' in decl("cl") and '"color warp_Kd" [0.5 0.5 0.5]' in decl("cl")
    # a back coat unlike the front one: LuxRender's onesided false with backface_*
    gt = decl("gt")
    assert '"bool onesided" ["false"]' in gt and '"color backface_Ks" [0.2 0.2 0.2]' in gt
    assert '"float backface_uroughness" [0.1]' in gt and '"color Ks" [0.5 0.5 0.5]' in gt
    assert '"string basematerial" ["ve"]' in decl("coat") and '"color Ks" [0.5 0.5 0.5]' in decl("coat")
    assert text.index('MakeNamedMaterial "ve"') < text.index('MakeNamedMaterial "coat"')
    # and back: LuxCore gets the values it started from
    back = props(scn_text(sceneport.write(sceneport.read(out.main_file), tmp_path / "back", "luxcore")), "gt")
    assert floats(back["ks_bf"]) == [0.2, 0.2, 0.2] and floats(back["ks"]) == [0.5, 0.5, 0.5]
    assert floats(back["uroughness_bf"]) == [0.1]


# ------------------------------------------------------------------ LuxRender <-> LuxCore, rendered

# Measured noise: one LuxCore scene at seeds 1 and 2 differs by up to 0.6% in a
# channel mean at 16 px, 64 spp (cloth, whose weave aliases at 16 px, 1.5%).
# An exact conversion stays within 3%; a wrong default (velvet Kd 0.3 vs 0.5,
# Ks 1 vs 0.5) moves the mean by 20% and more.
EXACT = 0.03


def _mean(lux, cfg: str, seed: int = 1, **kw) -> np.ndarray:
    return lux.render(cfg, spp=64, seed=seed, **kw).image.reshape(-1, 3).mean(0)


# The gold base of glossycoating-metal converts with a difference of its own
# (LuxCore's metal2 "gold" preset read as the named gold spectra, which
# LuxRender's metal writes as its own "gold": measured 0.95x after the round
# trip), which is not the coating's: the test divides it out.
BASE_ALONE = {"glossycoating-metal": "scene.materials.test.type = metal2\nscene.materials.test.preset = gold\n"
              "scene.materials.test.uroughness = 0.2\n"}
LUXCORE_CASES = dict(LUXCORE_MATERIALS, velvet="scene.materials.test.type = velvet\n"
                     "scene.materials.test.kd = 0.6 0.5 0.4\n")


@pytest.mark.render
@pytest.mark.parametrize("case", sorted(LUXCORE_CASES))
def test_luxcore_material_converted_to_lxs_renders_alike(case, tmp_path):
    """LuxCore original vs its .lxs through ParseLXS (cloth: ParseLXS reads
    warp_kd from weft_Kd, so the .lxs is read back by sceneport and rendered
    as LuxCore instead), and vs .lxs -> LuxCore (the way back)."""
    lux = require_pyluxcore()
    cfg = scn(tmp_path, LUXCORE_CASES[case])
    original = _mean(lux, cfg)
    out = sceneport.write(sceneport.read(cfg), tmp_path / "lxs", "luxrender")
    back = sceneport.write(sceneport.read(out.main_file), tmp_path / "back", "luxcore")
    results = {"back to LuxCore": _mean(lux, back.main_file)}
    if not case.startswith("cloth"):
        results["ParseLXS"] = _mean(lux, out.main_file, lxs=True)
    if case in BASE_ALONE:  # the base's own conversion is divided out
        base_cfg = scn(tmp_path, BASE_ALONE[case], "base")
        base_lxs = sceneport.write(sceneport.read(base_cfg), tmp_path / "base_lxs", "luxrender")
        base_back = sceneport.write(sceneport.read(base_lxs.main_file), tmp_path / "base_back", "luxcore")
        base = _mean(lux, base_cfg)
        relative = {"back to LuxCore": _mean(lux, base_back.main_file) / base,
                    "ParseLXS": _mean(lux, base_lxs.main_file, lxs=True) / base}
        print(f"{case}: the base alone converted: {({k: np.round(v, 4) for k, v in relative.items()})}")
    ratios = {what: mean / original / (relative[what] if case in BASE_ALONE else 1.0)
              for what, mean in results.items()}
    for what, ratio in ratios.items():
        print(f"{case}: LuxCore {np.round(original, 4)}, {what} {np.round(results[what], 4)}, "
              f"ratio {np.round(ratio, 4)}")
    for what, ratio in ratios.items():
        assert np.all(np.abs(ratio - 1) <= EXACT), (what, ratio)


@pytest.mark.render
@pytest.mark.parametrize("case", SHARED)
def test_lxs_material_converted_to_luxcore_renders_like_parselxs_of_the_original(case, tmp_path, request):
    if case == "cloth":
        # luxparse.y asks for "weft_kd"/"weft_ks" (lower case; and for warp_kd too) where LuxRender's
        # cloth.cpp reads "warp_Kd", "weft_Kd": ParseLXS never sees the yarn colours (measured: a 0.5 grey
        # cloth; ours 0.2 0.3 0.6 as given). The .lxs names are checked in the text tests above.
        request.applymarker(pytest.mark.xfail(reason="ParseLXS misreads LuxRender's cloth colours", strict=True))
    lux = require_pyluxcore()
    src = lxs(tmp_path, LXS_MATERIALS[case])
    parsed = _mean(lux, src, lxs=True)
    out = sceneport.write(sceneport.read(src), tmp_path / "lux", "luxcore")
    ours = _mean(lux, out.main_file)
    ratio = ours / parsed
    print(f"{case}: ParseLXS {np.round(parsed, 4)}, ours {np.round(ours, 4)}, ratio {np.round(ratio, 4)}")
    assert np.all(np.abs(ratio - 1) <= EXACT), ratio


# ------------------------------------------------------------------ other targets

@pytest.mark.parametrize("target", ["pbrt-v4", "mitsuba-3"])
@pytest.mark.parametrize("case", sorted(LXS_MATERIALS))
def test_other_targets_get_an_approximation_with_a_diagnostic(case, target, tmp_path):
    from sceneport.diagnostics import Diagnostics
    from sceneport.passes.foreign_materials import approximate_foreign
    scene = sceneport.read(lxs(tmp_path, LXS_MATERIALS[case]))
    diags = Diagnostics()
    approx = approximate_foreign(scene, target, diags)
    assert not isinstance(approx.materials["test"], M.Unknown)
    assert any(d.code == "approximated" and f"LuxRender {case}" in d.message for d in diags), list(diags)
    assert isinstance(scene.materials["test"], M.Unknown)  # the input is not changed
    assert approximate_foreign(scene, "luxrender", Diagnostics()) is scene


def test_api_write_approximates_luxrender_materials(tmp_path):
    scene = sceneport.read(lxs(tmp_path, LXS_MATERIALS["velvet"]))
    out = sceneport.write(scene, tmp_path / "v4", "pbrt-v4")
    assert any("LuxRender velvet" in d.message for d in out.diagnostics)


# Measured (Mitsuba 3 / LuxCore, per channel) and why the bound is what it is.
# For the five, LuxCore renders LuxRender's material exactly (the tests above)
# and the approximation is the LuxCore one, whose bounds test_luxcore_foreign
# justifies; the cases here match those (glossytranslucent relative to the
# writer's glossy2 gap there: here the bound is that gap plus its own 10%).
# - glossycoating (over matte): 0.91-0.94 of LuxCore, the roughplastic gap: 12%.
# - glossytranslucent: reflection only (black floor): glossy2 renders 0.80-0.89
#   in Mitsuba 3; with the mix's scaling: 0.75-0.86: bound 27%.
# - carpaint 2k acrylack: 0.88: 15%. cloth (equal yarns): 0.98: 5%.
# - velvet: a diffuse of kd times its albedo averaged over views (0.443 per
#   unit kd); its sheen is dropped, and at this view (cos 0.8) velvet.cpp's
#   albedo is 0.308 (quadrature; LuxCore renders 0.316): measured 1.40x, the
#   view dependence the approximation cannot carry. Bound: within 5% of that
#   expected ratio (mean albedo / LuxCore's at this view); the grey 0.5
#   fallback would be 2.6x.
# - shinymetal, scatter, layered: LuxCore has none of them (ParseLXS makes
#   them matte 0.9), so the reference is the albedo the LuxRender source
#   gives under this light, computed by hand: shinymetal Ks + Kr (its two
#   lobes' normal reflectances: 0.7 0.6 0.5; a conductor's Fresnel at 37
#   degrees is within 1% of its normal value): bound 10%; scatter with g 0
#   sends half of Kd back, 0.4: 8%; layered: 0.5 of the top (0.8) and 0.5 of
#   the bottom (0.2) seen through the null: 0.5 (LuxRender's walk between the
#   layers adds light the bottom reflects back into the top, at most
#   0.5 * 0.2 * 0.5 * 0.8 = 0.04): bound 10%.
MITSUBA_BOUNDS = {"glossycoating": 0.12, "glossytranslucent": 0.27, "carpaint": 0.15, "cloth": 0.05,
                  "velvet": 0.08, "shinymetal": 0.10, "scatter": 0.08, "layered": 0.10}
# velvet.cpp's albedo per unit kd at this view (cos 0.8), by the quadrature of
# test_luxcore_foreign.py::test_velvet_albedo_matches_luxcore_at_the_test_view
# (which checks it against LuxCore: 0.316).
VELVET_AT_VIEW = 0.308
BY_HAND = {"shinymetal": np.array([0.7, 0.6, 0.5]), "scatter": np.full(3, 0.4), "layered": np.full(3, 0.5)}


@pytest.mark.render
@pytest.mark.parametrize("case", sorted(LXS_MATERIALS))
def test_approximation_renders_in_mitsuba3_like_luxrender(case, tmp_path, request):
    if case == "shinymetal":
        # Measured: Mitsuba 3.9's blendbsdf of a rough conductor (0.7 grey) and a smooth one (0.7 0.56 0.42),
        # weight 0.714, renders 0.695 0.675 0.655 under this sky where its parts render 0.689 and 0.7 0.56 0.42
        # alone (expected 0.696 0.6 0.5): the blend of a delta lobe is wrong there (the Mitsuba writer's
        # blendbsdf, not this approximation; pbrt-v4's mix picks one material per hit).
        request.applymarker(pytest.mark.xfail(reason="Mitsuba 3 blendbsdf with a smooth conductor part",
                                              strict=True))
    from sceneport.diagnostics import Diagnostics
    from sceneport.passes.foreign_materials import approximate_foreign
    scene = sceneport.read(lxs(tmp_path, LXS_MATERIALS[case]))
    if case in BY_HAND:
        reference = BY_HAND[case]
    else:
        lux = require_pyluxcore()
        reference = _mean(lux, sceneport.write(scene, tmp_path / "lux", "luxcore").main_file)
    # the pass by hand: api.write does not run it for LuxRender sources yet (the xfail above)
    mitsuba = _mitsuba_mean(approximate_foreign(scene, "mitsuba-3", Diagnostics()), tmp_path / "mi")
    ratio = mitsuba / reference
    if case == "velvet":  # see above: the mean albedo over views against this view's
        from sceneport.passes.foreign_materials import velvet_albedo
        ratio = ratio / (velvet_albedo(-2, 20, 2, 0.1) / VELVET_AT_VIEW)
    print(f"{case}: reference {np.round(reference, 4)}, Mitsuba 3 {np.round(mitsuba, 4)}, ratio {np.round(ratio, 3)}")
    assert np.all(np.abs(ratio - 1) <= MITSUBA_BOUNDS[case]), ratio


@pytest.mark.render
@pytest.mark.parametrize("case", sorted(BY_HAND))
def test_luxrender_only_material_renders_in_luxcore_like_luxrender(case, tmp_path):
    """LuxCore has no shinymetal, scatter or layered: its output gets the
    same approximation (parts written first, each layer before the stack),
    checked against the albedo LuxRender's source gives (BY_HAND)."""
    lux = require_pyluxcore()
    out = sceneport.write(sceneport.read(lxs(tmp_path, LXS_MATERIALS[case])), tmp_path / "lux", "luxcore")
    assert any(d.code == "approximated" and f"LuxRender {case}" in d.message for d in out.diagnostics)
    ratio = _mean(lux, out.main_file) / BY_HAND[case]
    print(f"{case}: LuxCore / by hand {np.round(ratio, 4)}")
    assert np.all(np.abs(ratio - 1) <= MITSUBA_BOUNDS[case]), ratio


def test_luxcore_output_defines_a_coating_after_its_base(tmp_path):
    body = ('MakeNamedMaterial "zbase" "string type" ["matte"]\n'
            'MakeNamedMaterial "test" "string type" ["glossycoating"] "string basematerial" ["zbase"]\n')
    text = scn_text(sceneport.write(sceneport.read(lxs(tmp_path, body)), tmp_path / "out", "luxcore"))
    assert text.index("scene.materials.zbase.") < text.index("scene.materials.test.")


def test_textured_parameters_keep_their_textures_both_ways(tmp_path):
    """A colour and a float texture of one name (LuxRender keeps the two kinds
    apart): each parameter keeps the texture of its own kind."""
    body = ('Texture "c" "color" "checkerboard" "color tex1" [0.8 0.1 0.1] "color tex2" [0.1 0.1 0.8]\n'
            'Texture "c" "float" "constant" "float value" [0.05]\n'
            'MakeNamedMaterial "test" "string type" ["velvet"] "texture Kd" ["c"] "texture thickness" ["c"]\n')
    scene = sceneport.read(lxs(tmp_path, body))
    back = sceneport.read(sceneport.write(scene, tmp_path / "lxs", "luxrender").main_file)
    params = back.materials["test"].params
    thickness = back.textures[params["texture thickness"][0]]
    assert thickness.kind == "float" and thickness.value == 0.05
    assert back.textures[params["texture Kd"][0]].kind == "spectrum"
    text = scn_text(sceneport.write(scene, tmp_path / "lux", "luxcore"))
    test = props(text)
    assert f'scene.textures.{test["thickness"]}.type = "constfloat1"' in text
    assert f'scene.textures.{test["kd"]}.type = "checkerboard2d"' in text
