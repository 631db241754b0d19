"""Hair materials (`M.Hair`, pbrt's parametrisation) across formats: pbrt-v3/v4
`hair`, Mitsuba 3 `hair`, Tungsten `hair` (d'Eon et al.), a diffuse of the
fibre's colour elsewhere; LuxRender v1 `hairfile` shapes; and renders:
pbrt-v3 hair in rs_pbrt vs Mitsuba 3, a .lxs hairfile in Mitsuba 3."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from sceneport import api
from sceneport.assets import curves as C
from sceneport.scene import materials as M
from sceneport.scene import shapes as S
from sceneport.scene.spectra import RGB

from renderers import require_rs_pbrt
from test_curves import CURVES, PBRT_HEAD, bezier_curve_at, coverage

# pbrt-v3 src/materials/hair.cpp, written out here from the paper's numbers
# (d'Eon et al. 2011; Chiang et al. 2016 eq. 9) to check the code against.
EU, PHEO = np.array([0.419, 0.697, 1.37]), np.array([0.187, 0.4, 1.05])


def chiang_sigma_a(colour, beta_n):
    b = beta_n
    fit = 5.969 - 0.215 * b + 2.532 * b ** 2 - 10.73 * b ** 3 + 5.574 * b ** 4 + 0.245 * b ** 5
    return (np.log(np.asarray(colour)) / fit) ** 2


def hair_pbrt(folder: Path, params: str, curves=True) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    body = [PBRT_HEAD, "AttributeBegin", f'  Material "hair" {params}']
    if curves:
        body.append('  Shape "curve" "point P" [ 0 -1 0  0.3 -0.3 0  0.3 0.3 0  0 1 0 ] "float width" [ 0.2 ]')
    body += ["AttributeEnd", "WorldEnd", ""]
    path = folder / "scene.pbrt"
    path.write_text("\n".join(body))
    return path


def the_hair(scene) -> M.Hair:
    hairs = [m for m in scene.materials.values() if isinstance(m, M.Hair)]
    assert len(hairs) == 1, scene.materials
    return hairs[0]


def material_of_curves(scene) -> M.Material:
    (c,) = [s for s in scene.shapes if isinstance(s, S.Curves)]
    return scene.materials[c.material]


def rgb(v) -> np.ndarray:
    return np.array(v.as_tuple() if isinstance(v, RGB) else (v,) * 3, float)


# ------------------------------------------------------------ parameters

MELANIN = '"float eumelanin" [ 0.8 ] "float pheomelanin" [ 0.4 ] "float eta" [ 1.6 ] ' \
          '"float beta_m" [ 0.25 ] "float beta_n" [ 0.4 ] "float alpha" [ 3 ]'


@pytest.mark.parametrize("fmt", ["pbrt-v3", "pbrt-v4", "mitsuba-3"])
def test_hair_parameters_survive_formats_with_a_hair_bsdf(fmt, tmp_path):
    """Melanin, index, both roughnesses and the scale tilt come back as
    given, with no diagnostic about the hair."""
    src = hair_pbrt(tmp_path / "src", MELANIN)
    out = api.write(api.read(str(src)), tmp_path / "out", fmt)
    assert not [d for d in out.diagnostics if "hair" in d.message]
    h = the_hair(api.read(out.main_file))
    got = [h.eumelanin, h.pheomelanin, h.eta, h.beta_m, h.beta_n, h.alpha]
    assert got == pytest.approx([0.8, 0.4, 1.6, 0.25, 0.4, 3.0], abs=1e-6)
    assert h.sigma_a is None and h.reflectance is None


def test_pbrt_colour_becomes_v4_reflectance_and_mitsuba_sigma_a(tmp_path):
    """pbrt-v3 "color" is pbrt-v4 "reflectance"; Mitsuba 3 has no colour
    parameter, so it gets the absorption pbrt computes from the colour
    (SigmaAFromReflectance with beta_n), which is what pbrt renders."""
    src = hair_pbrt(tmp_path / "src", '"rgb color" [ 0.6 0.4 0.2 ] "float beta_n" [ 0.5 ]')
    v4 = api.write(api.read(str(src)), tmp_path / "v4", "pbrt-v4")
    assert '"rgb reflectance" [ 0.6 0.4 0.2 ]' in Path(v4.main_file).read_text()
    assert rgb(the_hair(api.read(v4.main_file)).reflectance) == pytest.approx([0.6, 0.4, 0.2])
    m3 = api.write(api.read(str(src)), tmp_path / "m3", "mitsuba-3")
    h = the_hair(api.read(m3.main_file))
    assert rgb(h.sigma_a) == pytest.approx(chiang_sigma_a([0.6, 0.4, 0.2], 0.5), rel=1e-5)


def test_pbrt_hair_precedence_is_pbrts(tmp_path):
    """sigma_a wins over color and melanin (hair.cpp CreateHairMaterial),
    and the ignored ones are reported, as pbrt warns."""
    src = hair_pbrt(tmp_path / "src", '"rgb sigma_a" [ 0.1 0.2 0.3 ] "rgb color" [ 0.5 0.5 0.5 ] '
                                      '"float eumelanin" [ 2 ]', curves=False)
    scene = api.read(str(src))
    h = the_hair(scene)
    assert rgb(h.sigma_a) == pytest.approx([0.1, 0.2, 0.3]) and h.reflectance is None
    ignored = [d.message for d in scene.diagnostics if d.code == "unused-parameter" and "hair" in d.message]
    assert len(ignored) == 2 and all("sigma_a" in m for m in ignored)
    # only pheomelanin given: eumelanin is 0, not the default 1.3
    only = the_hair(api.read(str(hair_pbrt(tmp_path / "p", '"float pheomelanin" [ 0.7 ]', curves=False))))
    assert (only.eumelanin, only.pheomelanin) == (0.0, 0.7)


def test_mitsuba3_hair_defaults_are_mitsubas(tmp_path):
    """mitsuba3 src/bsdfs/hair.cpp: eumelanin 1.3 and pheomelanin 0.2 (pbrt's
    default has none), eta amber / air; sigma_a times `scale`. Written to
    pbrt, the pheomelanin is explicit."""
    xml = tmp_path / "s.xml"
    xml.write_text('<scene version="3.0.0"><bsdf type="hair" id="h"/>'
                   '<bsdf type="hair" id="s"><rgb name="sigma_a" value="0.2, 0.25, 0.7"/>'
                   '<float name="scale" value="2"/></bsdf></scene>')
    scene = api.read(str(xml))
    h, s = scene.materials["h"], scene.materials["s"]
    assert (h.eumelanin, h.pheomelanin) == pytest.approx((1.3, 0.2))
    assert h.eta == pytest.approx(1.55 / 1.000277)
    assert rgb(s.sigma_a) == pytest.approx([0.4, 0.5, 1.4])
    out = api.write(scene, tmp_path / "v4", "pbrt-v4")
    assert '"float pheomelanin" [ 0.2 ]' in Path(out.main_file).read_text()


def test_tungsten_hair_maps_melanin_and_longitudinal_roughness(tmp_path):
    """Tungsten HairBcsdf.cpp: sigma_a = concentration * lerp(eumelanin,
    pheomelanin, ratio), longitudinal std beta_R = pi/2 * roughness, index
    1.55. Read: the same absorption and longitudinal variance as pbrt's
    (v = (0.726 b + 0.812 b^2 + 3.7 b^20)^2); written back: the same
    numbers."""
    doc = {"bsdfs": [{"name": "h", "type": "hair", "melanin_concentration": 1.2, "melanin_ratio": 0.25,
                      "roughness": 0.2, "scale_angle": 3}],
           "primitives": [], "camera": {"type": "pinhole", "resolution": [8, 8]}}
    (tmp_path / "s.json").write_text(json.dumps(doc))
    scene = api.read(str(tmp_path / "s.json"))
    h = scene.materials["h"]
    tungsten_sigma = 1.2 * ((1 - 0.25) * EU + 0.25 * PHEO)
    assert h.eumelanin * EU + h.pheomelanin * PHEO == pytest.approx(tungsten_sigma)
    bm = h.beta_m
    assert (0.726 * bm + 0.812 * bm ** 2 + 3.7 * bm ** 20) == pytest.approx(math.pi / 2 * 0.2, rel=1e-6)
    assert h.eta == 1.55 and h.alpha == 3.0
    assert any("azimuthal" in d.message for d in scene.diagnostics)
    out = api.write(scene, tmp_path / "out", "tungsten")
    (b,) = [b for b in json.loads(Path(out.main_file).read_text())["bsdfs"] if b["name"] == "h"]
    assert b["type"] == "hair"
    assert (b["melanin_concentration"], b["melanin_ratio"], b["roughness"], b["scale_angle"]) == pytest.approx(
        (1.2, 0.25, 0.2, 3.0))


def test_pbrt_hair_to_tungsten_says_what_it_cannot_keep(tmp_path):
    """An index other than 1.55 and an azimuthal roughness that Tungsten's
    single roughness does not give are reported; melanin is exact."""
    out = api.write(api.read(str(hair_pbrt(tmp_path / "src", MELANIN))), tmp_path / "out", "tungsten")
    (b,) = [b for b in json.loads(Path(out.main_file).read_text())["bsdfs"] if b["type"] == "hair"]
    assert b["melanin_concentration"] * ((1 - b["melanin_ratio"]) * EU + b["melanin_ratio"] * PHEO) == \
        pytest.approx(0.8 * EU + 0.4 * PHEO)
    msgs = " ".join(d.message for d in out.diagnostics if d.code == "approximated")
    assert "1.55" in msgs and "beta_n" in msgs


@pytest.mark.parametrize("fmt", ["mitsuba-0.6", "luxcore", "luxrender"])
def test_hair_is_a_diffuse_of_its_colour_where_there_is_no_hair_bsdf(fmt, tmp_path):
    """The stand-in's colour is the one pbrt's own "color" parameter would
    turn into this absorption (Chiang et al.'s fit inverted), with an
    `approximated` diagnostic."""
    src = hair_pbrt(tmp_path / "src", '"float eumelanin" [ 0.3 ] "float pheomelanin" [ 0.2 ] "float beta_n" [ 0.35 ]')
    out = api.write(api.read(str(src)), tmp_path / "out", fmt)
    assert any(d.code == "approximated" and "hair" in d.message for d in out.diagnostics)
    m = material_of_curves(api.read(out.main_file))
    assert isinstance(m, M.Diffuse)
    assert chiang_sigma_a(rgb(m.reflectance), 0.35) == pytest.approx(0.3 * EU + 0.2 * PHEO, rel=1e-4)


# ------------------------------------------------------------ render

# test_curves' head (a camera on +z, the curves' wall behind glowing),
# with direct light only; lit from the camera by a distant light instead.
BACKLIT = PBRT_HEAD.replace('"integer maxdepth" [ 2 ]', '"integer maxdepth" [ 1 ]')
FRONT_LIGHT = BACKLIT.replace('  AreaLightSource "diffuse" "rgb L" [ 1 1 1 ]\n', "").replace(
    "WorldBegin\n", 'WorldBegin\nLightSource "distant" "point from" [ 0 0 5 ] "point to" [ 0 0 0 ] "rgb L" [ 3 3 3 ]\n')
# rs_pbrt 0.9.12 shades the curves that bend towards -x dark in places
# (measured with a matte: a shading-frame fault), so only those bending
# towards +x are used.
GOOD_CURVES = [c for c in CURVES if c[1] > 0]


def three_curves(folder: Path, head: str, material: str) -> Path:
    lines = [head, "AttributeBegin", f"  {material}"]
    for x, b, w0, w1 in GOOD_CURVES:
        lines.append(f'  Shape "curve" "point P" [ {x} -1.5 0  {x + b} -0.5 0  {x + b} 0.5 0  {x} 1.5 0 ] '
                     f'"float width0" [ {w0} ] "float width1" [ {w1} ]')
    lines += ["AttributeEnd", "WorldEnd", ""]
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "scene.pbrt").write_text("\n".join(lines))
    return folder / "scene.pbrt"


def test_pbrt_v3_hair_renders_alike_in_rs_pbrt_and_mitsuba3(tmp_path):
    """Three thick curves with pbrt-v3 hair (eumelanin 1.3) lit from the
    camera by a distant light, rendered by rs_pbrt, and converted to Mitsuba
    3 hair: the mean colour of the hair pixels (each renderer's own
    silhouette, from a render of the curves in black against a glowing
    wall) has the same chromaticity within 0.0025 (measured: 0.0004; Mitsuba's
    default pheomelanin 0.2 instead of 0 shifts it by 0.005) and the same
    brightness within 30% (measured: Mitsuba 14% brighter; the same curves
    in a matte differ by 16% between the two, rs_pbrt's flat-curve shading).
    Only direct light (maxdepth 1): rs_pbrt shows no light through its hair
    from behind (its TT paths are lost) and panics on hair-to-hair bounces
    (Bsdf::new on a zero dpdu). It also converts the scale tilt to radians
    twice (materials/hair.rs), a small shift of the highlight here."""
    require_rs_pbrt()
    from sceneport.verify.mitsuba import render_mitsuba
    from sceneport.verify.rs_pbrt import render_rs_pbrt

    def both(name: str, head: str, material: str):
        src = three_curves(tmp_path / name, head, material)
        v3 = api.write(api.read(str(src)), tmp_path / f"{name}-v3", "pbrt-v3", renderer="rs_pbrt")
        rs, _ = render_rs_pbrt(v3.main_file, tmp_path / f"{name}-rs", width=32, spp=16)
        m3 = api.write(api.read(str(src)), tmp_path / f"{name}-m3", "mitsuba-3")
        assert '<bsdf type="hair"' in Path(m3.main_file).read_text() or name == "mask"
        mi = render_mitsuba(m3.main_file, width=32, spp=16).image
        return rs[..., :3], mi[..., :3]

    rs_mask, mi_mask = (coverage(img) for img in both("mask", BACKLIT, 'Material "matte" "rgb Kd" [ 0 0 0 ]'))
    assert 0.1 < rs_mask.mean() < 0.3 and (rs_mask ^ mi_mask).mean() < 0.03
    rs, mi = both("hair", FRONT_LIGHT, 'Material "hair" "float eumelanin" [ 1.3 ]')
    c_rs, c_mi = rs[rs_mask].mean(0), mi[mi_mask].mean(0)
    assert c_rs.sum() > 0.05  # the hair is lit
    assert np.abs(c_rs / c_rs.sum() - c_mi / c_mi.sum()).max() < 0.0025
    assert abs(math.log(c_mi.sum() / c_rs.sum())) < math.log(1.3)
    assert c_mi[0] > c_mi[1] > c_mi[2]  # brown: eumelanin absorbs blue most


# ------------------------------------------------------------ LuxRender hairfile

def test_lxs_hairfile_round_trip_keeps_points_and_thickness(tmp_path):
    """A .hair file of polylines read through a LuxRender `hairfile` with
    "solid" tessellation: tubes of full width = thickness (hairfile.cpp:
    radius = thickness / 2) along the same points; written back, the same
    points and thickness in the new .hair file, and the same parameters."""
    pts = np.array([[0, -1, 0], [0.2, 0, 0], [0, 1, 0], [1, -1, 0], [1.1, 1, 0]], float)
    C.write_cyhair(str(tmp_path / "h.hair"), pts, np.array([0.1, 0.2, 0.1, 0.3, 0.3]), np.array([0, 3, 5]))
    (tmp_path / "s.lxs").write_text(
        'LookAt 0 0 5 0 0 0 0 1 0\nCamera "perspective" "float fov" [40]\nWorldBegin\n'
        'Shape "hairfile" "string filename" ["h.hair"] "string tesseltype" ["solid"] '
        '"integer solid_sidecount" [6] "string acceltype" ["qbvh"]\nWorldEnd\n')
    scene = api.read(str(tmp_path / "s.lxs"))
    assert not [d for d in scene.diagnostics if d.code == "unused-parameter"]
    (c,) = [s for s in scene.shapes if isinstance(s, S.Curves)]
    assert c.curve_type == "cylinder"
    poly = C.as_polylines(c.points, C.point_widths(c), C.offsets_of(c.points, c.curve_offsets), c.basis, c.degree)
    assert poly is not None and np.allclose(poly[0], pts) and np.allclose(poly[1], [0.1, 0.2, 0.1, 0.3, 0.3])
    out = api.write(scene, tmp_path / "out", "luxrender")
    text = Path(out.main_file).read_text()
    assert 'Shape "hairfile"' in text and '"string tesseltype" ["solid"]' in text
    rel = text.split('Shape "hairfile" "string filename" ["')[1].split('"')[0]
    back = C.read_cyhair(str(Path(out.main_file).parent / rel), "written")
    assert np.allclose(back["points"], pts) and np.allclose(back["thickness"], [0.1, 0.2, 0.1, 0.3, 0.3])
    assert list(back["offsets"]) == [0, 3, 5]


def test_curves_are_written_as_a_hairfile_not_dropped(tmp_path):
    """pbrt curves to LuxRender v1: a hairfile (8 straight pieces per
    segment, reported) that reads back as curves through the same points."""
    src = hair_pbrt(tmp_path / "src", '"float eumelanin" [ 1 ]')
    scene = api.read(str(src))
    out = api.write(scene, tmp_path / "out", "luxrender")
    assert not [d for d in out.diagnostics if d.code == "dropped" and "Curves" in d.message]
    (c,) = [s for s in api.read(out.main_file).shapes if isinstance(s, S.Curves)]
    cp = np.array([[0, -1, 0], [0.3, -0.3, 0], [0.3, 0.3, 0], [0, 1, 0]], float)
    t = np.linspace(0, 1, 9)
    poly = C.as_polylines(c.points, C.point_widths(c), C.offsets_of(c.points, c.curve_offsets), c.basis, c.degree)
    assert np.allclose(poly[0], bezier_curve_at(cp, t), atol=1e-6)
    assert np.allclose(poly[1], 0.2)


def test_bad_hairfile_is_located(tmp_path):
    from sceneport.diagnostics import SceneError
    (tmp_path / "s.lxs").write_text('WorldBegin\nShape "hairfile"\n  "string filename" ["missing.hair"]\nWorldEnd\n')
    with pytest.raises(SceneError) as e:
        api.read(str(tmp_path / "s.lxs"))
    assert "missing.hair" in str(e.value) and ":3:" in str(e.value)


def test_lxs_hairfile_renders_in_mitsuba3_where_the_file_puts_it(tmp_path):
    """A .lxs with a hairfile (5 Catmull-Rom strands, "solidadaptive") in
    front of a glowing wall, converted to Mitsuba 3: the covered pixels are
    those whose centre lies within thickness / 2 of the strands evaluated
    here with hairfile.cpp's CatmullRomCurve (end points doubled). Bound:
    < 5% of the pixels differ (the layout is not mirror-symmetric)."""
    from sceneport.verify.mitsuba import render_mitsuba
    strands = []
    for i, x in enumerate(np.linspace(-1.2, 1.2, 5)):
        b = 0.3 if i % 2 else -0.3
        strands.append(np.array([[x, -1.8, 0], [x + b, -0.6, 0], [x - b, 0.6, 0], [x, 1.8, 0]]))
    pts = np.concatenate(strands)
    thickness = 0.24
    C.write_cyhair(str(tmp_path / "h.hair"), pts, np.full(len(pts), thickness), np.arange(0, 21, 4))
    (tmp_path / "s.lxs").write_text(
        'LookAt 0 0 5 0 0 0 0 1 0\nCamera "perspective" "float fov" [40]\n'
        'Film "fleximage" "integer xresolution" [32] "integer yresolution" [32]\nWorldBegin\n'
        'MakeNamedMaterial "black" "string type" ["matte"] "color Kd" [0 0 0]\n'
        'AttributeBegin\nAreaLightSource "area" "color L" [1 1 1]\nNamedMaterial "black"\n'
        'Shape "trianglemesh" "integer indices" [0 1 2 0 2 3] "point P" [-8 -8 -1 8 -8 -1 8 8 -1 -8 8 -1]\n'
        'AttributeEnd\nNamedMaterial "black"\n'
        'Shape "hairfile" "string filename" ["h.hair"] "string tesseltype" ["solidadaptive"]\nWorldEnd\n')
    m3 = api.write(api.read(str(tmp_path / "s.lxs")), tmp_path / "m3", "mitsuba-3")
    img = render_mitsuba(m3.main_file, width=32, spp=16).image[..., :3]
    m = coverage(img / img.max())  # LuxRender's area light normalisation makes the wall brighter than 1

    def catmull_rom(p, n=200):  # hairfile.cpp CatmullRomSpline, end points doubled
        q = np.concatenate([p[:1], p, p[-1:]])
        out = []
        for s in range(len(p) - 1):
            p0, p1, p2, p3 = q[s:s + 4]
            for t in np.linspace(0, 1, n):
                out.append(0.5 * (2 * p1 + (-p0 + p2) * t + (2 * p0 - 5 * p1 + 4 * p2 - p3) * t * t
                                  + (-p0 + 3 * p1 - 3 * p2 + p3) * t ** 3))
        return np.array(out)

    half = 5 * np.tan(np.radians(20))
    c = (np.arange(32) + 0.5) / 32 * 2 - 1
    px, py = np.meshgrid(c * half, -c * half)  # image right = +x, top = +y
    axis = np.concatenate([catmull_rom(s[:, :2]) for s in strands])
    d = np.sqrt((px[..., None] - axis[:, 0]) ** 2 + (py[..., None] - axis[:, 1]) ** 2).min(-1)
    want = d < thickness / 2
    assert 0.1 < want.mean() < 0.4
    assert abs(m.mean() - want.mean()) < 0.1 * want.mean()
    assert (m ^ want).mean() < 0.05
