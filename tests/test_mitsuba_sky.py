"""Sun and sky written for Mitsuba 3 and Mitsuba 0.6 (issue 3, issue 5 part 3).

Oracle: Mitsuba 3 itself. A converted scene is loaded with `mi.load_file`
and its environment emitter is evaluated in many directions beside a
hand-written Mitsuba 3 scene that means the same thing (or the source
scene itself), so that frames, units and the one-environment rule are
checked by the renderer, not by this project's code.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import sceneport
from sceneport.formats.mitsuba.sky import SKY06_TO_CANONICAL, SUN06_TO_CANONICAL
from sceneport.scene import lights as L

mi = pytest.importorskip("mitsuba", reason="Mitsuba 3 not installed: pip install mitsuba")
mi.set_variant("scalar_rgb")

SUN = (0.3, 0.5, 0.81)  # toward the sun, world space, z up, about 54 degrees high
HEAD = """<scene version="3.0.0">
  <integrator type="path"><integer name="max_depth" value="2"/></integrator>
  <sensor type="perspective"><film type="hdrfilm"><integer name="width" value="8"/>
  <integer name="height" value="8"/></film></sensor>
  <shape type="sphere"><float name="radius" value="0.5"/></shape>
"""


def xml3(tmp_path, emitters: str, name="src.xml"):
    p = tmp_path / name
    p.write_text(HEAD + emitters + "</scene>\n")
    return p


def sunsky3(sun_scale, sky_scale, turbidity=4.0, albedo=0.2, direction=SUN, extra=""):
    return (f'<emitter type="sunsky"><vector name="sun_direction" x="{direction[0]}" y="{direction[1]}" '
            f'z="{direction[2]}"/><float name="turbidity" value="{turbidity}"/>'
            f'<float name="albedo" value="{albedo}"/><float name="sun_scale" value="{sun_scale}"/>'
            f'<float name="sky_scale" value="{sky_scale}"/>{extra}</emitter>\n')


def kind(emitter) -> str:
    return str(emitter).split("[", 1)[0].strip()  # e.g. "SunskyEmitter": Mitsuba's own description


def environment(path):
    scene = mi.load_file(str(path))
    envs = [e for e in scene.emitters() if e.is_environment()]
    assert len(envs) == 1, scene.emitters()
    return scene, envs[0]


def directions(n=200, seed=3):
    rng = np.random.default_rng(seed)
    d = rng.normal(size=(n, 3))
    d[:, 2] = np.abs(d[:, 2]) + 0.05  # the upper hemisphere, where the sky is not black
    d = np.vstack([d / np.linalg.norm(d, axis=1, keepdims=True), np.asarray(SUN) / np.linalg.norm(SUN)])
    return d


def radiance(emitter, dirs) -> np.ndarray:
    out = []
    for d in dirs:
        si = mi.SurfaceInteraction3f()
        si.wi = mi.Vector3f(*(-d))  # an environment emitter returns the radiance arriving along -wi
        out.append(np.asarray(emitter.eval(si)))
    return np.array(out)


def convert(src, tmp_path, target="mitsuba-3", fmt=None):
    out = sceneport.write(sceneport.read(src, fmt), tmp_path / f"out-{target}", target)
    return out


@pytest.mark.parametrize("sun_scale,sky_scale", [(2.0, 0.5), (0.0, 1.5), (1.0, 0.0)])
def test_mitsuba3_sunsky_round_trip_is_one_emitter_with_the_same_radiance(tmp_path, sun_scale, sky_scale):
    src = xml3(tmp_path, sunsky3(sun_scale, sky_scale))
    out = convert(src, tmp_path)
    _, original = environment(src)
    _, converted = environment(out.main_file)  # one environment emitter: Mitsuba accepts the scene
    dirs = directions()
    a, b = radiance(original, dirs), radiance(converted, dirs)
    assert np.abs(a - b).max() <= 1e-5 * np.abs(a).max()
    assert a[-1].max() > (1e3 if sun_scale else 0.0)  # the sun direction is in the set: the disk is compared too


def test_hosek_wilkie_sun_and_sky_lights_become_one_sunsky(tmp_path):
    """Canonical sun and sky lights (as LuxCore or pbrt readers give them)
    written for Mitsuba 3: one sunsky, whose radiance is that of a sunsky
    written by hand with the same parameters."""
    src = xml3(tmp_path, "")
    scene = sceneport.read(src)
    scene.lights = [L.SunLight(direction=SUN, turbidity=3.0, scale=0.7),
                    L.SkyLight(direction=SUN, turbidity=3.0, albedo=0.4, scale=1.3)]
    out = sceneport.write(scene, tmp_path / "out", "mitsuba-3")
    _, converted = environment(out.main_file)
    _, expected = environment(xml3(tmp_path, sunsky3(0.7, 1.3, turbidity=3.0, albedo=0.4), "hand.xml"))
    dirs = directions()
    a, b = radiance(expected, dirs), radiance(converted, dirs)
    assert np.abs(a - b).max() <= 1e-5 * np.abs(a).max()


def test_preetham_sun_becomes_a_directional_light_toward_the_sun(tmp_path):
    src = xml3(tmp_path, "")
    scene = sceneport.read(src)
    scene.lights = [L.SunLight(direction=SUN, turbidity=3.0, model="preetham"),
                    L.SkyLight(direction=SUN, turbidity=3.0, albedo=0.0)]
    out = sceneport.write(scene, tmp_path / "out", "mitsuba-3")
    loaded = mi.load_file(str(out.main_file))
    kinds = sorted(kind(e) for e in loaded.emitters())
    assert kinds == ["DirectionalEmitter", "SunskyEmitter"], kinds
    directional = next(e for e in loaded.emitters() if not e.is_environment())
    # Mitsuba's own sampling: the light arrives from the sun
    ds, weight = directional.sample_direction(mi.Interaction3f(), mi.Point2f(0.5, 0.5))
    assert np.allclose(np.asarray(ds.d), np.asarray(SUN) / np.linalg.norm(SUN), atol=1e-5)
    assert np.asarray(weight).min() > 0
    assert any(d.code == "approximated" and "distant light" in d.message for d in out.diagnostics)


def test_two_constant_environments_are_summed(tmp_path):
    src = xml3(tmp_path, "")
    scene = sceneport.read(src)
    scene.lights = [L.EnvironmentLight(radiance=sceneport.scene.spectra.RGB(0.1, 0.2, 0.3), scale=2.0),
                    L.EnvironmentLight(radiance=0.5)]
    out = sceneport.write(scene, tmp_path / "out", "mitsuba-3")
    _, env = environment(out.main_file)
    assert np.allclose(radiance(env, directions(3))[0], [0.7, 0.9, 1.1], atol=1e-6)
    assert not [d for d in out.diagnostics if d.code == "dropped" and "environment" in d.message]


def test_an_environment_map_beside_a_sky_is_summed_with_it(tmp_path):
    """Mitsuba 3 takes one environment emitter: the sky is baked and added
    to the map (formats/mitsuba/envsum.py), nothing is dropped."""
    src = xml3(tmp_path, "")
    scene = sceneport.read(src)
    scene.lights = [L.EnvironmentLight(name="studio", image=np.full((8, 16, 3), 0.25, np.float32)),
                    L.SkyLight(direction=SUN, turbidity=3.0, albedo=0.0)]
    out = sceneport.write(scene, tmp_path / "out", "mitsuba-3")
    _, env = environment(out.main_file)
    assert kind(env) == "EnvironmentMapEmitter"
    assert not [d for d in out.diagnostics if d.code == "dropped" and "studio" in d.message]
    # below the horizon the sky is black (albedo 0): the studio's 0.25 alone there
    down = radiance(env, np.array([[0.0, 0.0, -1.0]]))[0]
    assert np.allclose(down, 0.25, atol=0.02), down


# ------------------------------------------------------------ Mitsuba 0.6

SKY06 = """<scene version="0.6.0">
  <sensor type="perspective"><film type="hdrfilm"><integer name="width" value="8"/>
  <integer name="height" value="8"/></film></sensor>
  <shape type="sphere"><float name="radius" value="0.5"/></shape>
  {emitters}
</scene>
"""


def test_mitsuba06_sky_in_mitsuba3_matches_its_hosek_wilkie_model(tmp_path):
    """0.6 sky.cpp: +y is up in the emitter frame, sunDirection in emitter
    space, default albedo 0.2 (the code's; its doc says 0.15), and its RGB
    radiance ``arhosek_tristim_skymodel_radiance / 106.856980 * scale``
    where Mitsuba 3 gives the same data ``* sky_scale / 106.75026``
    (sunsky.h, MI_CIE_Y_NORMALIZATION): the same sky needs sky_scale =
    scale x 106.75026 / 106.856980. (This factor was inverted before: 0.2%
    too bright.) The expected scene is written by hand from those facts."""
    d06 = (0.3, 0.81, -0.5)  # 0.6 frame: y up
    src = tmp_path / "sky06.xml"
    src.write_text(SKY06.format(emitters=f'<emitter type="sky"><vector name="sunDirection" x="{d06[0]}" '
                                f'y="{d06[1]}" z="{d06[2]}"/><float name="turbidity" value="5"/>'
                                f'<float name="scale" value="2"/></emitter>'))
    out = convert(src, tmp_path)
    _, converted = environment(out.main_file)
    # the same sky in Mitsuba 3, written by hand: to_world takes +z to +y
    hand = (f'<emitter type="sunsky"><vector name="sun_direction" x="{d06[0]}" y="{d06[1]}" z="{d06[2]}"/>'
            f'<float name="turbidity" value="5"/><float name="albedo" value="0.2"/>'
            f'<float name="sun_scale" value="0"/><float name="sky_scale" value="{2 * 106.75026 / 106.856980}"/>'
            '<transform name="to_world"><rotate x="1" angle="-90"/></transform></emitter>\n')
    _, expected = environment(xml3(tmp_path, hand, "hand.xml"))
    rot = np.array([[1, 0, 0], [0, 0, 1], [0, -1, 0]], float)  # z-up directions to y-up
    dirs = directions() @ rot.T
    a, b = radiance(expected, dirs), radiance(converted, dirs)
    assert a.max() > 0
    assert np.abs(a - b).max() <= 1e-4 * np.abs(a).max()


def test_mitsuba06_sunsky_scales_replace_scale(tmp_path):
    # 0.6 sunsky.cpp: sunScale = getFloat("sunScale", scale), skyScale likewise
    src = tmp_path / "sunsky06.xml"
    src.write_text(SKY06.format(emitters='<emitter type="sunsky"><vector name="sunDirection" x="0" y="1" z="0.5"/>'
                                '<float name="scale" value="2"/><float name="sunScale" value="3"/></emitter>'))
    scene = sceneport.read(src)
    sun = next(x for x in scene.lights if isinstance(x, L.SunLight))
    sky = next(x for x in scene.lights if isinstance(x, L.SkyLight))
    assert sun.model == "preetham" and sky.model == "hosek-wilkie"
    assert sun.scale == pytest.approx(3 * SUN06_TO_CANONICAL) and sky.scale == pytest.approx(2 * SKY06_TO_CANONICAL)


def test_mitsuba06_writer_writes_sun_and_sky_as_one_sunsky_that_reads_back(tmp_path):
    src = xml3(tmp_path, "")
    scene = sceneport.read(src)
    scene.lights = [L.SunLight(direction=SUN, turbidity=3.0, model="preetham", scale=1.5),
                    L.SkyLight(direction=SUN, turbidity=3.0, albedo=0.4, scale=0.5)]
    out = sceneport.write(scene, tmp_path / "out06", "mitsuba-0.6")
    text = out.main_file.read_text() if hasattr(out.main_file, "read_text") else open(out.main_file).read()
    assert text.count("<emitter") == 1 and 'type="sunsky"' in text  # 0.6 takes one environment emitter
    back = sceneport.read(out.main_file)
    sun = next(x for x in back.lights if isinstance(x, L.SunLight))
    sky = next(x for x in back.lights if isinstance(x, L.SkyLight))
    unit = np.asarray(SUN) / np.linalg.norm(SUN)
    for light, scale in ((sun, 1.5), (sky, 0.5)):
        assert np.allclose(light.direction, unit, atol=1e-6)
        assert np.allclose(light.up, (0, 0, 1), atol=1e-6)
        assert light.turbidity == pytest.approx(3.0)
        assert light.scale == pytest.approx(scale, rel=1e-6)
    assert sky.albedo == pytest.approx(0.4) or getattr(sky.albedo, "r", None) == pytest.approx(0.4)


def test_mitsuba06_sun_alone_in_mitsuba3_is_the_preetham_sun_baked(tmp_path):
    src = tmp_path / "sun06.xml"
    src.write_text(SKY06.format(emitters='<emitter type="sun"><vector name="sunDirection" x="0.3" y="0.8" '
                                'z="-0.5"/><float name="turbidity" value="3"/></emitter>'))
    out = convert(src, tmp_path)
    loaded = mi.load_file(str(out.main_file))
    assert [kind(e) for e in loaded.emitters()] == ["DirectionalEmitter"]
    ds, _ = loaded.emitters()[0].sample_direction(mi.Interaction3f(), mi.Point2f(0.5, 0.5))
    assert np.allclose(np.asarray(ds.d), np.array([0.3, 0.8, -0.5]) / math.sqrt(0.98), atol=1e-5)


def test_sunsky_options_are_written_or_reported(tmp_path):
    src = xml3(tmp_path, sunsky3(1.0, 1.0, extra='<float name="sun_aperture" value="1.5"/>'
                                               '<boolean name="complex_sun" value="true"/>'))
    out = convert(src, tmp_path)
    _, env = environment(out.main_file)
    described = str(env)  # Mitsuba's own description of the loaded emitter
    assert "Sun aperture = 1.5" in described and "Complex sun model = true" in described
    # Mitsuba 0.6 has neither option: reported, not lost silently
    out06 = sceneport.write(sceneport.read(src), tmp_path / "out06", "mitsuba-0.6")
    dropped = [d.message for d in out06.diagnostics if d.code == "dropped"]
    assert any("'sun_aperture'" in m for m in dropped) and any("'complex_sun'" in m for m in dropped)


def test_mitsuba06_sky_options_survive_a_06_round_trip(tmp_path):
    src = tmp_path / "sky06.xml"
    src.write_text(SKY06.format(emitters='<emitter type="sunsky"><vector name="sunDirection" x="0" y="1" z="0.5"/>'
                                '<boolean name="extend" value="true"/><integer name="resolution" value="256"/>'
                                '<float name="sunRadiusScale" value="2"/><float name="stretch" value="1.5"/>'
                                '</emitter>'))
    out = sceneport.write(sceneport.read(src), tmp_path / "out06", "mitsuba-0.6")
    back = sceneport.read(out.main_file)
    for light in back.lights:
        assert light.params == {"extend": True, "resolution": 256, "sun_radius_scale": 2.0, "stretch": 1.5}


def _mitsuba06_sun_rgb(theta, turbidity):
    """Mitsuba 0.6's sun radiance, RGB build (src/emitters/sunsky/sunmodel.h
    computeSunRadiance, written out here from that file): the solar table
    (W m^-2 nm^-1 sr^-1) times the Rayleigh, aerosol, ozone, mixed-gas and
    water-vapour transmittances with Kasten's optical mass in degrees,
    sampled every 5 nm over 350..800, then Spectrum::fromContinuousSpectrum:
    the CIE 1931 integrals over 360..830 nm divided by the y-bar integral,
    and 0.6's own XYZ -> linear Rec. 709 matrix (spectrum.cpp fromXYZ)."""
    from sceneport.assets import sky as SKY  # the published tables only (Preetham et al., appendix A.1)
    from sceneport.assets.spectra import cie_xyz
    lam = np.arange(350.0, 800.5, 5.0)
    m = 1.0 / (math.cos(theta) + 0.15 * (93.885 - math.degrees(theta)) ** -1.253)
    beta = 0.04608365822050 * turbidity - 0.04586025928522
    table = lambda nm, vals: np.interp(lam, nm, vals, left=0.0, right=0.0)
    k_o, k_g, k_wa = table(SKY._K_O_NM, SKY._K_O), table(SKY._K_G_NM, SKY._K_G), table(SKY._K_WA_NM, SKY._K_WA)
    sol = table(np.arange(380.0, 751.0, 10.0), SKY._SOL_RADIANCE)
    um = lam / 1000.0
    spectrum = (sol * np.exp(-m * 0.008735 * um ** -4.08) * np.exp(-m * beta * um ** -1.3) * np.exp(-m * k_o * 0.35)
                * np.exp(-1.41 * k_g * m / (1 + 118.93 * k_g * m) ** 0.45)
                * np.exp(-0.2385 * k_wa * 2.0 * m / (1 + 20.07 * k_wa * 2.0 * m) ** 0.45))
    grid = np.arange(360.0, 830.01, 0.25)
    cmf = cie_xyz(grid)
    s = np.interp(grid, lam, spectrum, left=0.0, right=0.0)
    xyz = (cmf * s[:, None]).sum(axis=0) / cmf[:, 1].sum()
    to709 = np.array([[3.240479, -1.537150, -0.498535], [-0.969256, 1.875991, 0.041556],
                      [0.055648, -0.204043, 1.057311]])
    return to709 @ xyz


def test_mitsuba06_sunsky_in_mitsuba3_has_the_radiance_of_06s_formulas(tmp_path):
    """A 0.6 sunsky (scale 2, sunScale 3) converted to Mitsuba 3: its sun,
    baked to a directional light (Mitsuba 3 has no Preetham sun), has
    0.6's irradiance sunScale x radiance x solid angle of its disk, 2 pi
    (1 - cos(0.5358/2 degrees)) (sun.cpp: the directional it makes when
    sunRadiusScale is 0 has exactly that ``irradiance``), with 0.6's
    radiance computed above; its sky is 0.6's Hosek-Wilkie sky of scale 2
    (against Mitsuba 3's own sunsky at sky_scale 1 times 106.75026 /
    106.856980 x 2). Measured: irradiance within 0.2% per channel, sky
    within 1e-5. Before the fix the sun was 0.977x (the disk ratio
    inverted) and the sky 1.002x."""
    d = np.array([0.3, 0.8, -0.5]) / math.sqrt(0.98)  # 0.6 frame: y up; sunsky takes world directions
    src = tmp_path / "sunsky06.xml"
    src.write_text(SKY06.format(emitters=f'<emitter type="sunsky"><vector name="sunDirection" x="{d[0]}" '
                                f'y="{d[1]}" z="{d[2]}"/><float name="turbidity" value="3"/>'
                                '<float name="scale" value="2"/><float name="sunScale" value="3"/></emitter>'))
    out = convert(src, tmp_path)
    loaded = mi.load_file(str(out.main_file))
    directional = [e for e in loaded.emitters() if not e.is_environment()]
    assert len(directional) == 1, loaded.emitters()
    _, irradiance = directional[0].sample_direction(mi.Interaction3f(), mi.Point2f(0.5, 0.5))
    theta = math.acos(d[1])  # the sun's zenith angle
    solid_angle = 2 * math.pi * (1 - math.cos(math.radians(0.5358 / 2)))
    want = 3.0 * _mitsuba06_sun_rgb(theta, 3.0) * solid_angle
    got = np.asarray(irradiance)
    print(f"0.6 sun in Mitsuba 3: irradiance {np.round(got, 5)} vs 0.6's {np.round(want, 5)}, "
          f"ratio {np.round(got / want, 4)}")
    assert np.allclose(got, want, rtol=0.005)
    # the sky: Mitsuba 3's sunsky evaluates the same Hosek-Wilkie RGB data
    _, converted = environment(out.main_file)
    hand = (f'<emitter type="sunsky"><vector name="sun_direction" x="{d[0]}" y="{d[1]}" z="{d[2]}"/>'
            '<float name="turbidity" value="3"/><float name="albedo" value="0.2"/>'
            '<float name="sun_scale" value="0"/><float name="sky_scale" value="1"/>'
            '<transform name="to_world"><rotate x="1" angle="-90"/></transform></emitter>\n')
    _, reference = environment(xml3(tmp_path, hand, "reference.xml"))
    rot = np.array([[1, 0, 0], [0, 0, 1], [0, -1, 0]], float)  # z-up directions to y-up
    dirs = directions() @ rot.T
    want_sky = radiance(reference, dirs) * 106.7502593994140625 / 106.856980 * 2.0
    got_sky = radiance(converted, dirs)
    assert np.abs(got_sky - want_sky).max() <= 1e-5 * np.abs(want_sky).max()
