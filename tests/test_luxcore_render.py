"""Rendering with pyluxcore: conversions to LuxCore look like their sources.

Renders are tiny (48 px wide, 16 spp, PATHCPU, box filter 0.5, a linear
pipeline: `sceneport.verify.luxcore`). Images are compared after clamping to
1 (as a display would): visible emitters of radiance in the hundreds would
otherwise make the mean a measure of a handful of pixels. The bound of each
comparison comes from the noise, measured as the difference between two
renders with different seeds; a right conversion differs from its reference
by about that much (1.0-1.5x measured), a wrong one by many times more.
"""

from __future__ import annotations


from pathlib import Path

import numpy as np
import pytest

import sceneport
from conftest import CORPUS, corpus_params, entry_path
from test_luxcore_helpers import align_to_pbrt, downsample, mean_abs_diff, render_luxcore, require_pyluxcore

pytestmark = pytest.mark.render

WIDTH, SPP = 48, 16

# Measured (err / noise at 48 px, 16 spp); the reason is in the note.
KNOWN_GAPS = {
    # (killeroo-simple 24x, pbrt-v4 veach-mis 2.1x and Bitterli veach-mis 1.3x
    # were sphere lights LuxCore did not sample: fixed in the writer, see
    # test_tessellated_sphere_light_lights_the_floor)
    # was 4.4x noise, mean 0.117: LuxCore's single scattering (now written
    # as multiscattering 1, test_scattering_medium_in_luxcore_scatters_multiply)
    # Measured (48 px, clamped means): LuxCore 0.255 at 16 spp, 0.277 at 256,
    # 0.280 at 1024; the same conversion to Mitsuba 3 volpath 0.278, 0.286,
    # 0.292; the reference (pbrt-v4 bdpt, 128 spp) 0.316-0.322. Both path
    # tracers agree and converge 9-12% below bdpt: the light is a 5x4 mm quad
    # above a glass sphere in the medium, whose caustic (light, glass, medium
    # or floor) a path tracer reaches only by hitting that quad through the
    # glass. The rest at 16 spp is LuxCore's noisier estimate losing more to
    # the clamp. Unclamped: LuxCore 0.333 (16 spp), 0.344 (1024), reference
    # 0.380; Mitsuba 0.346 at 256 spp but 0.457 at 1024 (one caustic path
    # found). LuxCore's own BIDIRCPU on the same .cfg (256 spp, box filter)
    # finds the caustic and overshoots: 0.431 unclamped, 0.382 clamped.
    "bitterli/volumetric-caustic.pbrt-v4": "0.94x noise but mean 0.255 vs 0.322 (16 spp): a path tracer's caustic "
                                           "(pbrt used bdpt): Mitsuba 3 volpath on the same conversion converges "
                                           "to 0.292 as LuxCore does to 0.280 (1024 spp); the medium is converted "
                                           "right (test_luxcore_media.py)",
    "pbrt-v4-scenes/caustic-glass": "2.5x noise, mean 0.113 vs 0.123: the caustic of a spot light through glass "
                                    "cannot be path traced (pbrt used bdpt)",
}


def clamp(a: np.ndarray) -> np.ndarray:
    return np.minimum(a, 1.0)


def reference_rows():
    params = []
    for p in corpus_params("pbrt-v4"):
        row = p.values[0]
        if row is not None and not (CORPUS / row["path"] / "reference" / "pbrt-v4.exr").exists():
            continue
        marks = list(p.marks)
        if row is not None and row["path"] in KNOWN_GAPS:
            marks.append(pytest.mark.xfail(reason=KNOWN_GAPS[row["path"]], strict=False))
        params.append(pytest.param(row, marks=marks, id=p.id))
    return params


@pytest.mark.parametrize("row", reference_rows())
def test_pbrt_v4_scene_in_luxcore_matches_its_reference(row, tmp_path):
    from sceneport.assets.images import read_image
    require_pyluxcore()
    ref_full = read_image(str(CORPUS / row["path"] / "reference" / "pbrt-v4.exr"))[..., :3]
    scene = sceneport.read(entry_path(row))
    a, r = render_luxcore(scene, tmp_path / "a", WIDTH, SPP, seed=1)
    b, _ = render_luxcore(scene, tmp_path / "b", WIDTH, SPP, seed=2)
    assert r.warnings() == []
    ref = downsample(ref_full, a.shape[1], a.shape[0])
    noise = mean_abs_diff(clamp(a), clamp(b))
    err = mean_abs_diff(*align_to_pbrt(clamp(a), clamp(ref)))
    print(f"{row['path']}: err {err:.4f}, noise {noise:.4f} ({err / noise:.2f}x), {r.seconds:.2f} s; mean "
          f"LuxCore {clamp(a).mean():.4f} reference {clamp(ref).mean():.4f}")
    assert err <= 2.0 * noise + 2e-3
    assert abs(clamp(a).mean() - clamp(ref).mean()) <= 0.10 * clamp(ref).mean()  # brightness within 10%


@pytest.mark.parametrize("row", corpus_params("luxcore"))
def test_luxcore_scene_rewritten_renders_like_the_original(row, tmp_path):
    """LuxCore -> model -> LuxCore renders as the original .cfg does."""
    lux = require_pyluxcore()
    src = entry_path(row)
    # the original, as LuxCore runs it: from the root of its scene tree
    root = CORPUS / row["path"]
    orig = [lux.render(str(src), width=WIDTH, spp=SPP, seed=s, root=str(root)).image for s in (1, 2)]
    scene = sceneport.read(src)
    conv, r = render_luxcore(scene, tmp_path / "conv", WIDTH, SPP, seed=1)
    assert r.warnings() == []
    noise = mean_abs_diff(clamp(orig[0]), clamp(orig[1]))
    err = mean_abs_diff(clamp(conv), clamp(orig[0]))
    # what the reader announced it could not keep (e.g. a second uv set) may show
    announced = [d.message for d in scene.diagnostics if d.code == "approximated" and d.severity == "warning"
                 and "filter" not in d.message and "path depths" not in d.message]
    print(f"{row['path']}: err {err:.5f}, noise {noise:.5f}, announced: {announced}")
    assert err <= (4.0 if announced else 1.5) * noise + 1e-3


def test_cornell_box_v3_and_v4_in_luxcore_match_rs_pbrt(tmp_path):
    """Bitterli's cornell box, pbrt-v3 and pbrt-v4, converted to LuxCore,
    against rs_pbrt's render of the pbrt-v3 file (8-bit sRGB, decoded)."""
    from renderers import render_rs_pbrt, require_rs_pbrt, shrink_pbrt_scene
    require_rs_pbrt()
    require_pyluxcore()
    base = CORPUS / "bitterli"
    if not (base / "cornell-box.pbrt-v3").exists():
        pytest.skip(f"corpus not found at {CORPUS}")
    v3 = shrink_pbrt_scene(base / "cornell-box.pbrt-v3", "cornell-box.pbrt", tmp_path / "rs", WIDTH, 64)
    ref = render_rs_pbrt(v3, tmp_path / "rs" / "work")
    for version, path in (("v3", base / "cornell-box.pbrt-v3" / "cornell-box.pbrt"),
                          ("v4", base / "cornell-box.pbrt-v4" / "scene-v4.pbrt")):
        scene = sceneport.read(path)
        a, _ = render_luxcore(scene, tmp_path / version / "a", WIDTH, 64, seed=1)
        b, _ = render_luxcore(scene, tmp_path / version / "b", WIDTH, 64, seed=2)
        noise = mean_abs_diff(clamp(a), clamp(b))
        err = mean_abs_diff(*align_to_pbrt(clamp(a), clamp(ref)))
        print(f"cornell-box {version}: err {err:.4f}, noise {noise:.4f} ({err / noise:.2f}x); mean lux "
              f"{clamp(a).mean((0, 1)).round(4)} rs_pbrt {ref.mean((0, 1)).round(4)}")
        assert err <= 2.0 * noise + 4e-3  # + 8-bit quantisation of rs_pbrt's PNG


def test_emission_power_normalisation_matches_luxcore(tmp_path):
    """A quad light given by power and efficiency renders, in LuxCore, as the
    radiance the reader computes for it: L = colour*P*eff/(Y(colour)*pi*A)
    (semantics.py; LuxCore material.cpp)."""
    import math
    from sceneport.passes.power import area_power_scale
    lux = require_pyluxcore()
    colour = (1.0, 0.5, 0.25)
    scn = ("scene.camera.lookat.orig = 0 -6 2\nscene.camera.lookat.target = 0 0 0.5\n"
           "scene.materials.floor.type = matte\nscene.materials.floor.kd = 0.7\n"
           "scene.materials.lamp.type = matte\nscene.materials.lamp.kd = 0\n"
           f"scene.materials.lamp.emission = {colour[0]} {colour[1]} {colour[2]}\n"
           "scene.materials.lamp.emission.power = 40\nscene.materials.lamp.emission.efficiency = 3\n"
           "scene.shapes.floor.type = inlinedmesh\n"
           "scene.shapes.floor.vertices = -5 -5 0 5 -5 0 5 5 0 -5 5 0\nscene.shapes.floor.faces = 0 1 2 0 2 3\n"
           "scene.shapes.lamp.type = inlinedmesh\n"  # 1 x 2 quad at z = 3 facing down
           "scene.shapes.lamp.vertices = -0.5 -1 3 -0.5 1 3 0.5 1 3 0.5 -1 3\n"
           "scene.shapes.lamp.faces = 0 1 2 0 2 3\n"
           "scene.objects.floor.shape = floor\nscene.objects.floor.material = floor\n"
           "scene.objects.lamp.shape = lamp\nscene.objects.lamp.material = lamp\n")
    (tmp_path / "p.scn").write_text(scn)
    (tmp_path / "p.cfg").write_text("film.width = 32\nfilm.height = 32\nscene.file = p.scn\n")
    scene = sceneport.read(tmp_path / "p.cfg")
    lamp = [s for s in scene.shapes if s.name == "lamp"][0]
    assert lamp.emission.power == 120.0
    # the radiance this power means, by pbrt-v4's definition (passes/power.py) over luminance
    y = 0.2126 * colour[0] + 0.7152 * colour[1] + 0.0722 * colour[2]
    radiance = area_power_scale(lamp, lamp.emission) / y
    assert math.isclose(radiance, 120.0 / (math.pi * 2.0 * y), rel_tol=1e-6)
    by_power = lux.render(str(tmp_path / "p.cfg"), spp=64, seed=1).image
    other = lux.render(str(tmp_path / "p.cfg"), spp=64, seed=2).image
    (tmp_path / "r.scn").write_text(scn.replace("emission.power = 40", "emission.power = 0").replace(
        f"emission = {colour[0]} {colour[1]} {colour[2]}",
        f"emission = {colour[0] * radiance} {colour[1] * radiance} {colour[2] * radiance}"))
    (tmp_path / "r.cfg").write_text("film.width = 32\nfilm.height = 32\nscene.file = r.scn\n")
    by_radiance = lux.render(str(tmp_path / "r.cfg"), spp=64, seed=1).image
    noise = mean_abs_diff(by_power, other)
    err = mean_abs_diff(by_power, by_radiance)
    print(f"power vs radiance: err {err:.5f}, noise {noise:.5f}; means {by_power.mean():.4f} {by_radiance.mean():.4f}")
    assert abs(by_power.mean() - by_radiance.mean()) <= 0.02 * by_radiance.mean()
    assert err <= 1.5 * noise + 1e-4


def test_environment_map_is_linear_and_resampled(tmp_path):
    """A pbrt-v4 environment (a square equal-area EXR of constant radiance 0.5)
    converted to LuxCore: resampled to equirect, written with gamma 1 (LuxCore's
    infinite light defaults to gamma 2.2 even for EXR, FORMAT-FACTS), so the
    sky is 0.5 and a white-ish diffuse sphere under it is albedo x 0.5."""
    from sceneport.assets.images import write_image
    require_pyluxcore()
    write_image(tmp_path / "sky.exr", np.full((32, 32, 3), 0.5, dtype=np.float32))
    (tmp_path / "env.pbrt").write_text(
        'LookAt 0 -6 0  0 0 0  0 0 1\nCamera "perspective" "float fov" [ 30 ]\n'
        'Film "rgb" "integer xresolution" [ 32 ] "integer yresolution" [ 32 ] "string filename" "e.exr"\n'
        'Sampler "independent" "integer pixelsamples" [ 64 ]\nWorldBegin\n'
        'LightSource "infinite" "string filename" "sky.exr"\n'
        'Material "diffuse" "rgb reflectance" [ 0.8 0.8 0.8 ]\nShape "sphere" "float radius" [ 1 ]\n')
    scene = sceneport.read(tmp_path / "env.pbrt")
    img, r = render_luxcore(scene, tmp_path / "lux", 32, 64)
    assert r.warnings() == []
    corner = img[:4, :4].mean()
    centre = img[14:18, 14:18].mean()
    print(f"environment: sky {corner:.4f} (expected 0.5), sphere centre {centre:.4f} (expected 0.4)")
    assert abs(corner - 0.5) < 0.01
    assert abs(centre - 0.4) < 0.03


_QUAD_SCN = """scene.camera.lookat.orig = 0 0 5
scene.camera.lookat.target = 0 0 0
scene.camera.up = 0 1 0
scene.camera.fieldofview = 20
scene.materials.lamp.type = matte
scene.materials.lamp.kd = 0
scene.materials.lamp.emission = 0.5 0.25 0.125
scene.shapes.quad.type = inlinedmesh
scene.shapes.quad.vertices = -5 -5 0 5 -5 0 5 5 0 -5 5 0
scene.shapes.quad.faces = 0 1 2 0 2 3
scene.objects.quad.shape = quad
scene.objects.quad.material = lamp
"""


def test_rendering_through_the_harness_keeps_pyluxcore_out_of_this_process(tmp_path):
    """The harness renders in a child: the test process never loads pyluxcore
    (whose malloc replacement aborts later OpenEXR/Mitsuba/numpy use), and
    the image comes back right: a camera filled by a quad emitting
    (0.5, 0.25, 0.125) shows that radiance through the linear pipeline."""
    import sys
    lux = require_pyluxcore()
    (tmp_path / "q.scn").write_text(_QUAD_SCN)
    (tmp_path / "q.cfg").write_text("film.width = 8\nfilm.height = 6\nscene.file = q.scn\n")
    r = lux.render(str(tmp_path / "q.cfg"), spp=4)
    assert "pyluxcore" not in sys.modules
    assert r.image.shape == (6, 8, 3)
    assert np.allclose(r.image.mean((0, 1)), (0.5, 0.25, 0.125), rtol=0.01)


_QUAD_LXS = """LookAt 0 0 5  0 0 0  0 1 0
Camera "perspective" "float fov" [20]
Film "fleximage" "integer xresolution" [8] "integer yresolution" [6]
WorldBegin
AttributeBegin
AreaLightSource "area" "color L" [0.5 0.25 0.125] "float gain" [2] "float power" [0] "float efficacy" [0]
Shape "trianglemesh" "integer indices" [0 1 2 0 2 3] "point P" [-5 -5 0 5 -5 0 5 5 0 -5 5 0]
AttributeEnd
WorldEnd
"""


def test_harness_renders_lxs_through_parselxs(tmp_path):
    """`lxs=True`: a LuxRender v1 file parsed by ParseLXS, rendered by the same
    pipeline, in a child. The camera is the file's (ParseLXS names it
    scene.GetCamera(); unrenamed, LuxCore's default camera would look at the
    quad's edge from (0, 10, 0)), and the quad shows L x gain."""
    import sys
    lux = require_pyluxcore()
    (tmp_path / "q.lxs").write_text(_QUAD_LXS)
    r = lux.render(str(tmp_path / "q.lxs"), spp=4, lxs=True)
    assert "pyluxcore" not in sys.modules
    assert r.image.shape == (6, 8, 3)
    print("lxs quad:", r.image.mean((0, 1)))
    assert np.allclose(r.image.mean((0, 1)), (1.0, 0.5, 0.25), rtol=0.01)


def test_harness_reports_a_file_parselxs_refuses(tmp_path):
    """A broken .lxs: an error from the child (ParseLXS may abort its
    interpreter), never a crash of this process."""
    lux = require_pyluxcore()
    (tmp_path / "bad.lxs").write_text('LookAt 0 0 5 0 0 0\nCamera "perspective" [\n')
    with pytest.raises(RuntimeError):
        lux.render(str(tmp_path / "bad.lxs"), spp=1, lxs=True)


_LIGHTS_PBRT = """LookAt 0 -6 3  0 0 0  0 0 1
Camera "perspective" "float fov" [ 40 ]
Film "rgb" "integer xresolution" [ 16 ] "integer yresolution" [ 12 ] "string filename" "l.exr"
Sampler "independent" "integer pixelsamples" [ 4 ]
WorldBegin
{light}
Material "diffuse" "rgb reflectance" [ 0.5 0.5 0.5 ]
Shape "trianglemesh" "integer indices" [ 0 1 2 0 2 3 ] "point3 P" [ -10 -10 0 10 -10 0 10 10 0 -10 10 0 ]
"""

# one-valued colours on purpose: LuxCore refuses a one-valued Spectrum property
LIGHTS = {
    "point": 'LightSource "point" "blackbody I" [ 5500 ] "float scale" [ 4 ] "point3 from" [ 0 0 2 ]',
    # pbrt-v4 takes a sampled I at luminance 1 (lights.cpp SpotLight::Create), hence the scale
    "spot": 'LightSource "spot" "spectrum I" [ 400 3 700 3 ] "float scale" [ 3 ] "point3 from" [ 0 0 3 ] '
            '"point3 to" [ 0 0 0 ] "float coneangle" [ 60 ]',
    "distant": 'LightSource "distant" "blackbody L" [ 6500 ] "point3 from" [ 0 0 1 ] "point3 to" [ 0 0 0 ]',
    "infinite": 'LightSource "infinite" "blackbody L" [ 6500 ]',
}


@pytest.mark.parametrize("kind", sorted(LIGHTS))
def test_every_light_type_writes_three_valued_colours_and_lights_the_floor(kind, tmp_path):
    """Each light type converted from pbrt-v4: every LuxCore Spectrum
    property has three values (one value is refused: "Wrong number of values
    in property"), LuxCore renders it without a warning, and the floor is lit."""
    import re
    lux = require_pyluxcore()
    (tmp_path / "l.pbrt").write_text(_LIGHTS_PBRT.format(light=LIGHTS[kind]))
    out = sceneport.write(sceneport.read(tmp_path / "l.pbrt"), tmp_path / "lux", "luxcore")
    scn = Path(out.main_file).with_suffix(".scn").read_text()
    for line in scn.splitlines():
        if re.match(r"scene\.lights\.[^.]+\.(color|gain|groundalbedo|ground\.color) =", line):
            assert len(line.split("=")[1].split()) == 3, line
    r = lux.render(out.main_file, spp=4)
    assert r.warnings() == []
    assert r.image.mean() > 0.01, r.image.mean()


def test_sun_and_sky2_with_grey_gains_render(tmp_path):
    """A LuxCore sun and sky2 with grey gains: read (the gain folded into
    the canonical scale), written back with three-valued gains, rendered
    like the original (mean within 5%)."""
    lux = require_pyluxcore()
    (tmp_path / "s.scn").write_text(
        "scene.camera.lookat.orig = 0 -6 3\nscene.camera.lookat.target = 0 0 0\n"
        "scene.materials.m.type = matte\nscene.materials.m.kd = 0.5\n"
        "scene.shapes.p.type = inlinedmesh\nscene.shapes.p.vertices = -10 -10 0 10 -10 0 10 10 0 -10 10 0\n"
        "scene.shapes.p.faces = 0 1 2 0 2 3\nscene.objects.p.shape = p\nscene.objects.p.material = m\n"
        "scene.lights.sky.type = sky2\nscene.lights.sky.dir = 0.3 0.2 0.9\nscene.lights.sky.gain = 2e-5 2e-5 2e-5\n"
        "scene.lights.sun.type = sun\nscene.lights.sun.dir = 0.3 0.2 0.9\nscene.lights.sun.gain = 2e-5 2e-5 2e-5\n")
    (tmp_path / "s.cfg").write_text("film.width = 16\nfilm.height = 12\nscene.file = s.scn\n")
    scene = sceneport.read(tmp_path / "s.cfg")
    out = sceneport.write(scene, tmp_path / "lux", "luxcore")
    scn = Path(out.main_file).with_suffix(".scn").read_text()
    gains = [ln for ln in scn.splitlines() if ln.startswith("scene.lights.") and ".gain =" in ln]
    assert len(gains) == 2 and all(len(g.split("=")[1].split()) == 3 for g in gains), gains
    r = lux.render(out.main_file, spp=4)
    assert r.warnings() == []
    orig = lux.render(str(tmp_path / "s.cfg"), spp=4)
    print("sun+sky: converted", r.image.mean(), "original", orig.image.mean())
    assert abs(r.image.mean() / orig.image.mean() - 1) < 0.05


_BELOW_PBRT = """LookAt 0 0 10  0 0 0  0 1 0
Camera "perspective" "float fov" [ 2 ]
Film "rgb" "integer xresolution" [ 4 ] "integer yresolution" [ 4 ] "string filename" "b.exr"
Sampler "independent" "integer pixelsamples" [ 4 ]
WorldBegin
{light}
Material "diffuse" "rgb reflectance" [ 0.5 0.5 0.5 ]
Shape "trianglemesh" "integer indices" [ 0 1 2 0 2 3 ] "point3 P" [ -10 -10 0 10 -10 0 10 10 0 -10 10 0 ]
"""


@pytest.mark.parametrize("light", [
    'LightSource "point" "rgb I" [ 2 1 0.5 ] "point3 from" [ 0 0 2 ]',
    'LightSource "spot" "rgb I" [ 2 1 0.5 ] "point3 from" [ 0 0 2 ] "point3 to" [ 0 0 0 ] "float coneangle" [ 30 ]',
], ids=["point", "spot"])
def test_point_and_spot_intensity_match_pbrt(light, tmp_path):
    """A pbrt-v4 point or spot light of intensity I, 2 above a matte floor
    (albedo 0.5), converted to LuxCore: the floor right below shows
    0.5/pi x I/2^2 (pbrt's definition). LuxCore divides a point light's colour
    by 4 pi (slg/lights/pointlight.cpp): the writer multiplies it back."""
    import math
    lux = require_pyluxcore()
    (tmp_path / "b.pbrt").write_text(_BELOW_PBRT.format(light=light))
    out = sceneport.write(sceneport.read(tmp_path / "b.pbrt"), tmp_path / "lux", "luxcore")
    r = lux.render(out.main_file, spp=4)
    expected = 0.5 / math.pi * np.array([2, 1, 0.5]) / 4
    got = r.image.mean((0, 1))
    print("below the light:", got, "expected", expected)
    assert np.allclose(got, expected, rtol=0.02)
    back = sceneport.read(out.main_file)  # and the reader reads I back
    assert np.allclose(back.lights[0].intensity.as_tuple(), (2, 1, 0.5), rtol=1e-6)


_SPHERE_LIGHT_PBRT = """LookAt 3 0 10  0 0 0  0 0 1
Camera "perspective" "float fov" [ 1 ]
Film "rgb" "integer xresolution" [ 4 ] "integer yresolution" [ 4 ] "string filename" "s.exr"
Sampler "independent" "integer pixelsamples" [ 16 ]
WorldBegin
AttributeBegin
Translate 0 0 5
AreaLightSource "diffuse" "rgb L" [ 10 10 10 ]
Material "diffuse" "rgb reflectance" [ 0 0 0 ]
Shape "sphere" "float radius" [ 1 ]
AttributeEnd
Material "diffuse" "rgb reflectance" [ 0.5 0.5 0.5 ]
Shape "trianglemesh" "integer indices" [ 0 1 2 0 2 3 ] "point3 P" [ -10 -10 0 10 -10 0 10 10 0 -10 10 0 ]
"""


def test_tessellated_sphere_light_lights_the_floor(tmp_path):
    """A pbrt sphere light (radius 1, L = 10, 5 above a floor of albedo 0.5),
    written as a LuxCore mesh of thousands of triangles: the floor below
    shows albedo x L x (r/d)^2 = 0.2 (a sphere's irradiance is pi L
    sin^2(alpha)). LuxCore samples a mesh of more than 24 triangles as a
    light only with emission.directlightsampling.type ENABLED
    (slg/lights/trianglelight.cpp); before the writer set it, this floor was
    black but for fireflies (killeroo-simple 24x too dark)."""
    lux = require_pyluxcore()
    (tmp_path / "s.pbrt").write_text(_SPHERE_LIGHT_PBRT)
    out = sceneport.write(sceneport.read(tmp_path / "s.pbrt"), tmp_path / "lux", "luxcore")
    # 16 pixels x 1024 spp (about a second): the light is sampled triangle by
    # triangle, half of them facing away; measured spread at 256 spp: 6%
    r = lux.render(out.main_file, spp=1024)
    got = r.image.mean((0, 1))
    print("floor below the sphere light:", got, "expected 0.2", f"{r.seconds:.2f} s")
    assert np.allclose(got, 0.2, rtol=0.04)


_FURNACE_PBRT = """LookAt 0 -5 0  0 0 0  0 0 1
Camera "perspective" "float fov" [ 10 ]
Film "rgb" "integer xresolution" [ 4 ] "integer yresolution" [ 4 ] "string filename" "f.exr"
Sampler "independent" "integer pixelsamples" [ 64 ]
Integrator "volpath" "integer maxdepth" [ 200 ]
WorldBegin
LightSource "infinite" "rgb L" [ 1 1 1 ]
MakeNamedMedium "fog" "string type" "homogeneous" "rgb sigma_a" [ 0 0 0 ] "rgb sigma_s" [ 0.25 0.25 0.25 ]
AttributeBegin
MediumInterface "fog" ""
Material "interface"
Shape "sphere" "float radius" [ 1 ]
AttributeEnd
"""


def test_scattering_medium_in_luxcore_scatters_multiply(tmp_path):
    """A white furnace: a sphere of purely scattering medium (albedo 1,
    optical radius 0.25) under a uniform sky of 1, from pbrt-v4. With
    multiple scattering (pbrt, Mitsuba) every pixel is 1. LuxCore's default,
    single scattering (slg/volumes/homogenous.cpp), renders it 0.934, so the
    writer writes multiscattering 1: measured 1.004 (256 spp).
    Not a conversion matter, so not asserted: LuxCore's multiple scattering
    gains energy in dense media (furnace at optical radius 1: 1.056, at 4:
    1.417; single scattering 0.572 and 0.218)."""
    lux = require_pyluxcore()
    (tmp_path / "f.pbrt").write_text(_FURNACE_PBRT)
    out = sceneport.write(sceneport.read(tmp_path / "f.pbrt"), tmp_path / "lux", "luxcore")
    r = lux.render(out.main_file, spp=256)
    assert r.warnings() == []
    got = r.image.mean((0, 1))
    print("furnace:", got, "expected 1")
    assert np.allclose(got, 1.0, rtol=0.025)
