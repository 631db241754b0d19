"""The Mitsuba 0.6 and Mitsuba 3 writers on small scenes built here.

Mitsuba 3 (scalar_rgb) loads and renders what the writer produces; its
parser rejects unused properties and unknown plugins, so loading at all is
the strictness check. The conventions (camera mirror, uv orientation,
checkerboard cells, two-sidedness, blend weights, conductor presets,
environment-map orientation) are checked by what the renders show, not by
the text of the file.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

import sceneport
from sceneport.assets.images import write_image
from sceneport.diagnostics import Diagnostics
from sceneport.scene import (RGB, AreaEmission, CheckerboardTexture, CoatedConductor, CoatedDiffuse, Conductor,
                             Cube, Cylinder, Dielectric, Diffuse, DiffuseTransmission, Disk, DistantLight,
                             EnvironmentLight, HomogeneousMedium, ImageTexture, Instance, Interface, MediumInterface,
                             MeshData, Mix, NamedSpectrum, ObjectGroup, PointLight, Principled, Rectangle, Roughness,
                             SampledSpectrum, Scene, ScaleTexture, Sphere, SpotLight, TextureRef, TriangleMesh,
                             TwoSided, UVMapping)
from sceneport.scene.spectra import Blackbody

mi = pytest.importorskip("mitsuba", reason="Mitsuba 3 not installed: pip install mitsuba")
from sceneport.verify.mitsuba import render_mitsuba  # noqa: E402


def look(eye, target, up=(0, 1, 0)) -> np.ndarray:
    """Canonical camera-to-world (pbrt's frame: +x image right)."""
    eye, target, up = (np.asarray(v, dtype=np.float64) for v in (eye, target, up))
    d = target - eye
    d /= np.linalg.norm(d)
    right = np.cross(up, d)
    right /= np.linalg.norm(right)
    m = np.eye(4)
    m[:3, 0], m[:3, 1], m[:3, 2], m[:3, 3] = right, np.cross(d, right), d, eye
    return m


def translate(x, y, z) -> np.ndarray:
    m = np.eye(4)
    m[:3, 3] = (x, y, z)
    return m


def base_scene(width=24, height=24, spp=8) -> Scene:
    s = Scene(source_format="pbrt-v4")
    o = s.options
    o.film.width, o.film.height = width, height
    o.sampler.kind, o.sampler.spp = "independent", spp
    o.integrator.kind, o.integrator.max_depth = "path", 3
    o.filter.kind, o.filter.radius = "box", (0.5, 0.5)
    o.camera.transform = look((0, 0, -4), (0, 0, 0))
    o.camera.fov, o.camera.fov_axis = 40.0, "smaller"
    return s


def write(scene: Scene, tmp_path: Path, version="mitsuba-3", name="scene"):
    return sceneport.write(scene, tmp_path / name, version)


def render(scene: Scene, tmp_path: Path, spp=8, name="scene") -> np.ndarray:
    return render_mitsuba(write(scene, tmp_path, name=name).main_file, None, spp, seed=1).image


def quad(transform=None, uvs=True) -> MeshData:
    p = np.array([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]], dtype=np.float64)
    uv = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], dtype=np.float64) if uvs else None
    return MeshData(p, np.array([[0, 1, 2], [0, 2, 3]]), None, uv)


# ---------------------------------------------------------------- strictness

def everything_scene(tmp_path: Path) -> Scene:
    s = base_scene()
    img = np.zeros((4, 4, 3), np.float32)
    img[:2, :2] = (1, 0, 0)
    write_image(tmp_path / "tex.png", img)
    write_image(tmp_path / "env.exr", np.full((8, 16, 3), 0.5, np.float32))
    s.base_dir = str(tmp_path)
    s.textures = {
        "img": ImageTexture("img", filename="tex.png", mapping=UVMapping(su=2, sv=3, du=0.1, dv=0.2)),
        "check": CheckerboardTexture("check", tex1=RGB(0.8, 0.1, 0.1), tex2=0.2, mapping=UVMapping(su=4, sv=4)),
        "scaled": ScaleTexture("scaled", tex=TextureRef("img"), scale=0.5),
        "bumps": ImageTexture("bumps", kind="float", filename="tex.png", encoding="linear"),
    }
    rough = Roughness(0.2, 0.2)
    s.materials = {
        "diffuse": Diffuse(name="diffuse", reflectance=TextureRef("img")),
        "oren": Diffuse(name="oren", reflectance=0.5, sigma=20.0),
        "glass": Dielectric(name="glass", eta=NamedSpectrum("glass-BK7")),
        "roughglass": Dielectric(name="roughglass", eta=1.33, roughness=Roughness(0.1, 0.3)),
        "thin": Dielectric(name="thin", eta=1.5, thin=True),
        "gold": Conductor(name="gold", eta=NamedSpectrum("metal-Au-eta"), k=NamedSpectrum("metal-Au-k"), roughness=rough),
        "brass": Conductor(name="brass", eta=NamedSpectrum("metal-CuZn-eta"), k=NamedSpectrum("metal-CuZn-k")),
        "rgbmetal": Conductor(name="rgbmetal", eta=RGB(0.2, 0.9, 1.1), k=RGB(3.9, 2.4, 2.1),
                              roughness=Roughness(0.1, 0.3, "beckmann")),
        "spectral": Conductor(name="spectral", eta=SampledSpectrum((400, 500, 600, 700), (1.5, 1.2, 0.5, 0.3)),
                              k=SampledSpectrum((400, 700), (2.0, 4.0))),
        "refl": Conductor(name="refl", reflectance=RGB(0.9, 0.6, 0.3), roughness=rough),
        "plastic": CoatedDiffuse(name="plastic", diffuse=TextureRef("check"), roughness=rough),
        "v3plastic": CoatedDiffuse(name="v3plastic", diffuse=RGB(0.5, 0.3, 0.8), specular=0.2, roughness=rough,
                                   model="pbrt-v3-plastic"),
        "smoothplastic": CoatedDiffuse(name="smoothplastic", diffuse=TextureRef("scaled")),
        "coatedmetal": CoatedConductor(name="coatedmetal", conductor_eta=NamedSpectrum("metal-Cu-eta"),
                                       conductor_k=NamedSpectrum("metal-Cu-k"), conductor_roughness=rough),
        "translucent": DiffuseTransmission(name="translucent"),
        "mix": Mix(name="mix", materials=("diffuse", "gold"), amount=0.3),
        "sided": TwoSided(name="sided", front="oren"),
        "onesided": Diffuse(name="onesided", one_sided=True),
        "none": Interface(name="none"),
        "disney": Principled(name="disney", base_color=RGB(0.8, 0.2, 0.2), metallic=0.3),
        "bumped": Diffuse(name="bumped", bump=TextureRef("bumps")),
    }
    s.media = {"fog": HomogeneousMedium(name="fog", sigma_a=RGB(0.1, 0.2, 0.3), sigma_s=RGB(2.0, 1.0, 0.5), g=0.3)}
    s.lights = [
        PointLight(transform=translate(0, 2, -2), intensity=RGB(5, 5, 5)),
        SpotLight(transform=look((0, 3, 0), (0, 0, 0), (0, 0, 1)), intensity=Blackbody(3000), cone_angle=30,
                  cone_delta=5, power=10.0),
        DistantLight(transform=look((0, 0, 0), (0, -1, 1)), irradiance=SampledSpectrum((400, 700), (1.0, 2.0))),
        EnvironmentLight(filename="env.exr", radiance=0.5),
    ]
    shapes = []
    for i, name in enumerate(s.materials):
        x = -3 + (i % 6) * 1.2
        y = -2 + (i // 6) * 1.2
        shape_types = [Sphere(radius=0.4), Disk(radius=0.4, height=0.1), Cylinder(radius=0.3, z_min=-0.3, z_max=0.3),
                       Rectangle(), Cube(), TriangleMesh(mesh=quad())]
        sh = shape_types[i % len(shape_types)]
        sh.transform = translate(x, y, 1) @ (np.diag([0.4, 0.4, 0.4, 1]) if isinstance(sh, (Rectangle, Cube, TriangleMesh))
                                             else np.eye(4))
        sh.material = name
        shapes.append(sh)
    shapes[0].emission = AreaEmission(radiance=RGB(1, 2, 3), scale=2.0)
    shapes[1].media = MediumInterface(inside="fog", outside=None)
    shapes[2].reverse_orientation = True
    shapes[3].alpha = 0.5
    s.shapes = shapes
    s.groups = {"g": ObjectGroup("g", [Sphere(radius=0.2, material="diffuse")])}
    s.instances = [Instance("g", translate(1, 2, 0)), Instance("g", translate(-1, 2, 0))]
    return s


def test_every_family_loads_and_renders_in_mitsuba3(tmp_path):
    scene = everything_scene(tmp_path)
    result = write(scene, tmp_path)
    img = render_mitsuba(result.main_file, 16, 4).image
    assert np.isfinite(img).all() and img.mean() > 0
    messages = " | ".join(d.message for d in result.diagnostics)
    # What Mitsuba 3 cannot express is said, not silently changed.
    for expected in ("no diffuse transmission", "no Oren-Nayar", "coated conductor", "spot falloff",
                     "blackbody", "no scale texture", "CuZn"):
        assert expected in messages, expected


def test_mitsuba3_output_never_names_a_preset_and_an_ior(tmp_path):
    root = ET.parse(write(everything_scene(tmp_path), tmp_path).main_file).getroot()
    for bsdf in root.iter("bsdf"):
        names = {c.get("name") for c in bsdf}
        assert not ("material" in names and "eta" in names), ET.tostring(bsdf)
    gold = next(b for b in root.iter("bsdf") if b.get("id") == "gold")
    assert any(c.get("name") == "material" and c.get("value") == "Au" for c in gold.iter("string"))


# Plugins of Mitsuba 0.6 (mitsuba-renderer/mitsuba src/*/SConscript) that the writer may use.
PLUGINS_06 = {"diffuse", "roughdiffuse", "dielectric", "roughdielectric", "thindielectric", "conductor",
              "roughconductor", "plastic", "roughplastic", "coating", "roughcoating", "twosided", "blendbsdf", "null", "difftrans", "mask",
              "bumpmap", "bitmap", "checkerboard", "scale", "area", "point", "spot", "directional", "constant",
              "envmap", "sun", "sky", "perspective", "thinlens", "orthographic", "spherical", "hdrfilm", "ldrfilm",
              "box", "tent", "gaussian", "mitchell", "lanczos", "independent", "stratified", "ldsampler", "halton",
              "hammersley", "sobol", "path", "volpath", "direct", "bdpt", "homogeneous", "hg", "isotropic", "ply",
              "sphere", "disk", "cylinder", "rectangle", "cube", "shapegroup", "instance"}


def test_mitsuba06_output_uses_camel_case_and_06_plugins(tmp_path):
    root = ET.parse(write(everything_scene(tmp_path), tmp_path, "mitsuba-0.6").main_file).getroot()
    assert root.get("version").startswith("0.")
    for el in root.iter():
        if el.get("name"):
            assert "_" not in el.get("name"), ET.tostring(el)[:200]
        if el.get("type"):
            assert el.get("type") in PLUGINS_06, el.get("type")


def test_mitsuba06_output_reads_back_without_unused_parameters(tmp_path):
    pytest.importorskip("sceneport.formats.mitsuba.read", reason="the Mitsuba reader is not there yet")
    result = write(everything_scene(tmp_path), tmp_path, "mitsuba-0.6")
    again = sceneport.read(result.main_file)
    assert again.source_format == "mitsuba-0.6"
    assert [str(d) for d in again.diagnostics if d.code == "unused-parameter"] == []
    assert len(list(again.all_shapes())) == len(list(everything_scene(tmp_path).all_shapes()))


def test_output_is_deterministic(tmp_path):
    a = Path(write(everything_scene(tmp_path), tmp_path, name="a").main_file).read_bytes()
    b = Path(write(everything_scene(tmp_path), tmp_path, name="b").main_file).read_bytes()
    assert a == b


# ---------------------------------------------------------------- conventions, by rendering

def lit(scene: Scene, radiance=1.0) -> Scene:
    scene.lights.append(EnvironmentLight(radiance=radiance))
    return scene


def test_camera_is_not_mirrored(tmp_path):
    """A red square right of the view axis in pbrt's frame (+x is image right)
    shows in the right half of the Mitsuba image."""
    s = lit(base_scene())
    s.materials["red"] = Diffuse(name="red", reflectance=RGB(0.9, 0, 0))
    s.shapes = [TriangleMesh(mesh=quad(), material="red", transform=translate(0.8, 0, 0) @ np.diag([0.5, 0.5, 1, 1]))]
    green = render(s, tmp_path)[..., 1]  # the white background is green, the red square is not
    w = green.shape[1]
    assert green[:, w // 2:].mean() < 0.8 * green[:, : w // 2].mean()


def test_fov_axis_smaller_of_a_landscape_film(tmp_path):
    """pbrt's fov spans the shorter axis: a square exactly filling a 45 degree
    fov vertically fills the height of a 2:1 film and half its width."""
    s = base_scene(32, 16)
    s.options.camera.fov = 45.0
    half = 4 * math.tan(math.radians(22.5))  # the square's half side at distance 4
    # An emitting square facing the camera (normal -z), nothing else.
    s.shapes = [TriangleMesh(mesh=quad(uvs=False), emission=AreaEmission(radiance=1.0), reverse_orientation=True,
                             transform=np.diag([half, half, 1, 1]))]
    img = render(s, tmp_path).mean(axis=2)
    covered = img > 0.5 * img.max()
    assert abs(covered[8].sum() - 16) <= 1 and abs(covered[:, 16].sum() - 16) <= 1


@pytest.mark.parametrize("du", [0.0, 0.5])
def test_texture_v_is_up_on_written_meshes(tmp_path, du):
    """uv (0, 0) is the image's bottom-left (canonical, pbrt): an image whose
    top-left quarter is red shows red at the top-left of a quad with uv (0, 0)
    at its bottom-left, as pbrt would show it; a u offset of 1/2 (repeat)
    moves it to the top-right."""
    img = np.full((8, 8, 3), 0.05, np.float32)
    img[:4, :4] = (1, 0, 0)
    write_image(tmp_path / "tl.exr", img)
    s = lit(base_scene())
    s.base_dir = str(tmp_path)
    s.textures["t"] = ImageTexture("t", filename="tl.exr", encoding="linear", filter="point",
                                   mapping=UVMapping(du=du))
    s.materials["m"] = Diffuse(name="m", reflectance=TextureRef("t"))
    s.options.camera.fov = 30.0
    s.shapes = [TriangleMesh(mesh=quad(), material="m")]
    out = render(s, tmp_path)
    h, w = out.shape[:2]
    quarters = {"top-left": out[h // 4: h // 2, w // 4: w // 2, 0].mean(),
                "top-right": out[h // 4: h // 2, w // 2: 3 * w // 4, 0].mean(),
                "bottom-left": out[h // 2: 3 * h // 4, w // 4: w // 2, 0].mean(),
                "bottom-right": out[h // 2: 3 * h // 4, w // 2: 3 * w // 4, 0].mean()}
    red = "top-left" if du == 0 else "top-right"
    assert quarters[red] > 5 * max(v for k, v in quarters.items() if k != red), quarters


def test_checkerboard_cells_follow_pbrt(tmp_path):
    """pbrt's checkerboard has one cell per unit of uv (tex1 where floor(u) +
    floor(v) is even); Mitsuba's has two. With uscale 2 the quad's left half
    is tex1 and its right half tex2."""
    s = lit(base_scene())
    s.textures["c"] = CheckerboardTexture("c", tex1=RGB(0.9, 0, 0), tex2=RGB(0, 0.9, 0), mapping=UVMapping(su=2))
    s.materials["m"] = Diffuse(name="m", reflectance=TextureRef("c"))
    s.options.camera.fov = 30.0
    s.shapes = [TriangleMesh(mesh=quad(), material="m")]
    out = render(s, tmp_path)
    h, w = out.shape[:2]
    left, right = out[h // 3: 2 * h // 3, w // 4: w // 2], out[h // 3: 2 * h // 3, w // 2: 3 * w // 4]
    assert left[..., 0].mean() > 5 * left[..., 1].mean()
    assert right[..., 1].mean() > 5 * right[..., 0].mean()


def test_pbrt_materials_shade_both_sides(tmp_path):
    """A quad seen from behind: the canonical (pbrt) diffuse is lit from both
    sides, a one-sided one (Mitsuba's own) is black from behind."""
    s = base_scene()
    s.lights = [PointLight(transform=translate(0, 0, -3), intensity=RGB(20, 20, 20))]
    s.shapes = [TriangleMesh(mesh=quad(), material="m")]  # normal +z: away from the camera and the light
    s.materials["m"] = Diffuse(name="m", reflectance=0.8)
    both = render(s, tmp_path, name="both").mean()
    s.materials["m"] = Diffuse(name="m", reflectance=0.8, one_sided=True)
    one = render(s, tmp_path, name="one").mean()
    assert both > 0.05 and one < 0.01 * both


def test_mix_amount_weights_the_second_material(tmp_path):
    s = lit(base_scene())
    s.materials = {"red": Diffuse(name="red", reflectance=RGB(0.9, 0, 0)),
                   "green": Diffuse(name="green", reflectance=RGB(0, 0.9, 0)),
                   "mix": Mix(name="mix", materials=("red", "green"), amount=0.8)}
    s.options.camera.fov = 20.0
    s.shapes = [TriangleMesh(mesh=quad(), material="mix")]
    r, g, _ = render(s, tmp_path).reshape(-1, 3).mean(axis=0)
    assert g / r == pytest.approx(0.8 / 0.2, rel=0.15)


def test_named_metal_preset_renders_like_its_rgb_ior(tmp_path):
    """Mitsuba's 'Cu' preset and the unbounded RGB eta/k (> 1, which a
    bounded <rgb> would clamp) give the same copper."""
    from sceneport.formats.pbrt.spectra_data import METAL_RGB
    s = lit(base_scene(16, 16, 16))
    s.shapes = [Sphere(radius=1.0, material="cu")]
    s.materials["cu"] = Conductor(name="cu", eta=NamedSpectrum("metal-Cu-eta"), k=NamedSpectrum("metal-Cu-k"))
    preset = render(s, tmp_path, name="preset")
    eta, k = METAL_RGB["Cu"]
    s.materials["cu"] = Conductor(name="cu", eta=RGB(*eta), k=RGB(*k))
    rgb = render(s, tmp_path, name="rgb")
    centre = (slice(5, 11), slice(5, 11))
    assert np.allclose(preset[centre].mean(axis=(0, 1)), rgb[centre].mean(axis=(0, 1)), rtol=0.01)
    r, _, b = rgb[centre].mean(axis=(0, 1))
    assert r > 1.5 * b  # copper, not a grey mirror


def test_environment_map_keeps_its_directions(tmp_path):
    """A map bright only around the canonical light-space +x (equirect u = 0,
    v = 1/2) lights a camera looking along world +x, not one looking along -x;
    rotating the light 90 degrees about z moves the bright spot to +y."""
    env = np.zeros((16, 32, 3), np.float32)
    env[6:10, :3] = env[6:10, -3:] = 10.0
    write_image(tmp_path / "spot.exr", env)

    def brightness(direction, rotate=False):
        s = base_scene(8, 8, 4)
        s.base_dir = str(tmp_path)
        up = (0, 0, 1)
        s.options.camera.transform = look((0, 0, 0), direction, up)
        m = np.eye(4)
        if rotate:
            m[:3, :3] = [[0, -1, 0], [1, 0, 0], [0, 0, 1]]
        s.lights = [EnvironmentLight(filename="spot.exr", transform=m)]
        name = f"{direction}-{rotate}".replace(" ", "")
        return render(s, tmp_path, 4, name=name).mean()

    assert brightness((1, 0, 0)) > 10 * brightness((-1, 0, 0)) + 0.1
    assert brightness((0, 1, 0), rotate=True) > 10 * brightness((1, 0, 0), rotate=True) + 0.1


def test_equal_area_map_is_resampled_and_announced(tmp_path):
    from sceneport.assets.envmap import equirect_to_equal_area
    env = np.zeros((16, 32, 3), np.float32)
    env[6:10, :3] = env[6:10, -3:] = 10.0
    write_image(tmp_path / "ea.exr", equirect_to_equal_area(env, 32))
    s = base_scene(8, 8, 4)
    s.base_dir = str(tmp_path)
    s.options.camera.transform = look((0, 0, 0), (1, 0, 0), (0, 0, 1))
    s.lights = [EnvironmentLight(filename="ea.exr", mapping="equal-area")]
    result = write(s, tmp_path)
    assert any("resampled from equal-area to equirect" in d.message for d in result.diagnostics)
    toward = render_mitsuba(result.main_file, None, 4).image.mean()
    s.options.camera.transform = look((0, 0, 0), (-1, 0, 0), (0, 0, 1))
    away = render(s, tmp_path, 4, name="away").mean()
    assert toward > 10 * away + 0.1


def test_area_lights_are_one_sided_and_two_sided_is_announced(tmp_path):
    """A small emitter between the camera and a wall lights the wall only when
    its normal faces the wall (pbrt and Mitsuba emit on the normal's side)."""
    s = base_scene()
    s.materials["wall"] = Diffuse(name="wall", reflectance=0.8)
    light = TriangleMesh(mesh=quad(uvs=False), emission=AreaEmission(radiance=20.0),
                         transform=translate(0, 0, 0.5) @ np.diag([0.2, 0.2, 1, 1]))  # normal +z: toward the wall
    s.shapes = [TriangleMesh(mesh=quad(), material="wall", transform=translate(0, 0, 1) @ np.diag([3, 3, 1, 1])), light]

    def wall():  # the border of the image: wall only, no emitter
        img = render(s, tmp_path, name=f"r{len(list(tmp_path.iterdir()))}").mean(axis=2)
        return np.concatenate([img[:4].ravel(), img[-4:].ravel()]).mean()

    toward = wall()
    light.reverse_orientation = True  # now emitting toward the camera
    away = wall()
    assert toward > 0.02 and away < 0.1 * toward
    s.shapes[1].emission.two_sided = True
    diags = write(s, tmp_path, name="two").diagnostics
    assert any("one-sided" in d.message for d in diags)


def test_writer_refuses_an_unknown_version(tmp_path):
    from sceneport.diagnostics import SceneError
    from sceneport.formats.mitsuba.write import write as write_mitsuba
    from sceneport.output import Output
    with pytest.raises(SceneError):
        write_mitsuba(base_scene(), Output(str(tmp_path / "x")), "mitsuba-2", Diagnostics(), "s.xml")


def test_mitsuba06_output_renders_like_the_mitsuba3_output(tmp_path):
    """Mitsuba 3 reads 0.x files itself (it renames camelCase properties and
    uoffset/uscale, not plugins): where the plugins of both versions agree, the
    0.6 output must render exactly as the Mitsuba 3 output, same seed."""
    s = base_scene(24, 24, 8)
    s.options.camera.fov = 60.0
    s.textures["c"] = CheckerboardTexture("c", tex1=RGB(0.8, 0.2, 0.1), tex2=0.3, mapping=UVMapping(su=3, sv=2, dv=0.25))
    s.materials = {
        "floor": Diffuse(name="floor", reflectance=TextureRef("c")),
        "cu": Conductor(name="cu", eta=NamedSpectrum("metal-Cu-eta"), k=NamedSpectrum("metal-Cu-k"),
                        roughness=Roughness(0.2, 0.2, "beckmann")),
        "plastic": CoatedDiffuse(name="plastic", diffuse=RGB(0.2, 0.4, 0.8), roughness=Roughness(0.1, 0.1),
                                 model="mitsuba-plastic"),
        "glass": Dielectric(name="glass", eta=1.5),
        "mix": Mix(name="mix", materials=("floor", "plastic"), amount=0.4),
    }
    s.shapes = [
        TriangleMesh(mesh=quad(), material="floor", transform=translate(0, 0, 2) @ np.diag([3, 3, 1, 1])),
        Sphere(radius=0.5, material="cu", transform=translate(-0.8, 0, 1)),
        Cube(material="plastic", transform=translate(0.8, 0.6, 1) @ np.diag([0.3, 0.3, 0.3, 1])),
        Sphere(radius=0.3, material="glass", transform=translate(0.6, -0.6, 0.5)),
        Rectangle(material="mix", transform=translate(-0.5, 0.9, 1.2) @ np.diag([0.3, 0.3, 1, 1])),
        Rectangle(emission=AreaEmission(radiance=RGB(4, 4, 3)), reverse_orientation=True,
                  transform=translate(0, 1.2, 0) @ np.diag([0.4, 0.4, 1, 1])),
    ]
    s.lights = [PointLight(transform=translate(1, 1, -1), intensity=RGB(2, 2, 2)),
                SpotLight(transform=look((0, -1.5, -1), (0, 0, 2)), intensity=RGB(6, 6, 6), cone_angle=25,
                          cone_delta=5, falloff="linear"),
                EnvironmentLight(radiance=0.2)]
    v3 = write(s, tmp_path, "mitsuba-3", name="v3")
    v06 = write(s, tmp_path, "mitsuba-0.6", name="v06")
    a = render_mitsuba(v3.main_file, None, 8, seed=7).image
    b = render_mitsuba(v06.main_file, None, 8, seed=7).image
    assert a.mean() > 0.01
    assert np.abs(a - b).max() < 1e-5


def test_names_shared_across_kinds_get_distinct_ids(tmp_path):
    """pbrt keeps textures, materials and media apart; Mitsuba has one id
    namespace and rejects a duplicate id."""
    s = lit(base_scene(8, 8, 2))
    s.textures["x"] = CheckerboardTexture("x")
    s.materials["x"] = Diffuse(name="x", reflectance=TextureRef("x"))
    s.media["x"] = HomogeneousMedium(name="x")
    s.shapes = [TriangleMesh(mesh=quad(), material="x", media=MediumInterface("x", None))]
    result = write(s, tmp_path)
    assert render_mitsuba(result.main_file, 8, 2).image.mean() > 0
    assert sum("one id namespace" in d.message for d in result.diagnostics) == 2


def test_render_harness_resizes_like_a_file_written_at_that_size(tmp_path):
    """verify/mitsuba.py resizes the film after loading; the image must be
    the one of the same scene written at that size (same seed)."""
    s = lit(base_scene(64, 32, 4), radiance=0.3)
    s.materials["m"] = Diffuse(name="m", reflectance=RGB(0.8, 0.3, 0.1))
    s.shapes = [Sphere(radius=1.0, material="m"), Sphere(radius=0.5, material="m", transform=translate(1.5, 0, 0))]
    s.lights.append(PointLight(transform=translate(2, 2, -2), intensity=RGB(10, 10, 10)))
    big = render_mitsuba(write(s, tmp_path, name="big").main_file, 16, 4, seed=5)
    s.options.film.width, s.options.film.height = 16, 8
    direct = render_mitsuba(write(s, tmp_path, name="direct").main_file, None, 4, seed=5)
    assert big.image.shape == direct.image.shape == (8, 16, 3)
    assert np.abs(big.image - direct.image).max() < 1e-6
    assert big.seconds > 0


@pytest.mark.parametrize("kind", ["rectangle", "disk", "cube", "sphere", "mesh"])
@pytest.mark.parametrize("mirrored", [False, True])
@pytest.mark.parametrize("reverse", [False, True])
def test_mirrored_shape_keeps_its_emitting_side(tmp_path, kind, mirrored, reverse):
    """An emitting shape seen from -z, written as Mitsuba 3 and rendered: the
    camera sees light exactly when the canonical normal (pbrt's rule: object
    normal through the inverse transpose, flipped by reverse_orientation)
    faces it. For a closed shape (cube, sphere) the camera sees the outside,
    lit unless reversed."""
    s = base_scene(8, 8, 1)
    # A mirror in x keeps the +z normal of a rectangle/disk/mesh (its inverse
    # transpose is itself), so a facing-away shape must stay dark.
    mirror = np.diag([-1.0, 1, 1, 1]) if mirrored else np.eye(4)
    shape = {"rectangle": Rectangle, "disk": Disk, "cube": Cube, "sphere": Sphere,
             "mesh": lambda: TriangleMesh(mesh=quad(uvs=False))}[kind]()
    shape.transform = mirror @ np.diag([0.5, 0.5, 0.5, 1])
    shape.emission = AreaEmission(radiance=1.0)
    shape.reverse_orientation = reverse
    s.shapes = [shape]
    img = render(s, tmp_path, spp=1)
    closed = kind in ("cube", "sphere")
    faces_camera = (not reverse) if closed else reverse  # planar normal +z points away from the camera at -z
    assert (img.max() > 0.5) == faces_camera, img.max()


def test_exact_rectangle_renders_like_the_quad_mesh(tmp_path, monkeypatch):
    """exact_rectangle finds the canonical rectangle of a pbrt-style 2-triangle
    quad (textured, tilted, scaled, mirrored), and the writer writes it as
    Mitsuba's rectangle, which renders as the quad's PLY (the writer with
    the detection switched off); a quad that is not a parallelogram or has
    other uvs is no rectangle."""
    from sceneport.formats.mitsuba.write import _Writer, exact_rectangle
    img = np.zeros((4, 4, 3), np.float32)
    img[:2, :2] = (1, 0, 0)  # red top-left: shows whether uv is upright
    img[2:, 2:] = (0, 0, 1)
    write_image(tmp_path / "tex.png", img)
    p = np.array([[0.2, -0.9, 0.1], [1.0, -0.6, 0.4], [0.6, 0.9, 0.3], [-0.2, 0.6, 0.0]])  # parallelogram
    quad_mesh = MeshData(p, np.array([[0, 1, 2], [0, 2, 3]]), None, np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float))
    assert exact_rectangle(quad_mesh) is not None
    skew = MeshData(p + [[0, 0, 0], [0, 0, 0], [0.1, 0, 0], [0, 0, 0]], quad_mesh.indices, None, quad_mesh.uvs)
    assert exact_rectangle(skew) is None
    wrong_uv = MeshData(p, quad_mesh.indices, None, quad_mesh.uvs * 2)  # a repeated texture: no rectangle uv
    assert exact_rectangle(wrong_uv) is None
    assert exact_rectangle(wrong_uv, ignore_uvs=True) is not None  # for an untextured material

    def scene_with(mesh):
        s = lit(base_scene(24, 24, 16))
        s.base_dir = str(tmp_path)
        s.textures = {"img": ImageTexture("img", filename="tex.png", filter="point")}
        s.materials = {"m": Diffuse(name="m", reflectance=TextureRef("img"))}
        s.shapes = [TriangleMesh(mesh=mesh, material="m", transform=np.diag([-1.0, 1, 1, 1]) @ translate(0, 0, 1))]
        return s

    rect = write(scene_with(quad_mesh), tmp_path, name="rect")
    assert [sh.get("type") for sh in ET.parse(rect.main_file).getroot().iter("shape")] == ["rectangle"]
    textured_wrong_uv = write(scene_with(wrong_uv), tmp_path, name="wrong-uv")
    assert [sh.get("type") for sh in ET.parse(textured_wrong_uv.main_file).getroot().iter("shape")] == ["ply"]
    monkeypatch.setattr(_Writer, "exact_primitive", lambda self, s: s)
    mesh_out = write(scene_with(quad_mesh), tmp_path, name="mesh")
    assert [sh.get("type") for sh in ET.parse(mesh_out.main_file).getroot().iter("shape")] == ["ply"]
    a = render_mitsuba(rect.main_file, None, 16, seed=1).image
    b = render_mitsuba(mesh_out.main_file, None, 16, seed=1).image
    assert a.mean() > 0.05
    assert np.abs(a - b).mean() < 0.01 * a.mean()


@pytest.mark.parametrize("rough", [False, True])
def test_coated_conductor_is_a_06_coating_and_reads_back(tmp_path, rough):
    """Mitsuba 0.6 has coating/roughcoating (0.6 src/bsdfs/coating.cpp): a
    coated conductor written for 0.6 reads back as the same coated conductor
    (no 0.6 renderer here); Mitsuba 3 has none, which the writer announces."""
    s = lit(base_scene())
    coat = Roughness(0.2, 0.2, "ggx") if rough else Roughness()
    s.materials = {"cc": CoatedConductor(name="cc", conductor_eta=RGB(0.2, 0.9, 1.1), conductor_k=RGB(3.9, 2.4, 2.1),
                                         conductor_roughness=Roughness(0.1, 0.1, "beckmann"), interface_eta=1.4,
                                         interface_roughness=coat, thickness=0.5)}
    s.shapes = [Sphere(radius=0.5, material="cc")]
    out = write(s, tmp_path, "mitsuba-0.6", name="v06")
    types = [b.get("type") for b in ET.parse(out.main_file).getroot().iter("bsdf")]
    assert types == ["twosided", "roughcoating" if rough else "coating", "roughconductor"]
    back = sceneport.read(out.main_file)
    assert [str(d) for d in back.diagnostics if d.code == "unused-parameter"] == []
    m = back.materials[next(n for n in back.materials if isinstance(back.materials[n], CoatedConductor))]
    assert m.interface_eta == pytest.approx(1.4) and m.thickness == pytest.approx(0.5)
    assert (m.interface_roughness.alpha_u, m.interface_roughness.distribution) == \
        ((0.2, "ggx") if rough else (0.0, m.interface_roughness.distribution))
    assert m.conductor_roughness.alpha_u == pytest.approx(0.1) and m.conductor_eta == RGB(0.2, 0.9, 1.1)
    v3_messages = [d.message for d in write(s, tmp_path, name="v3").diagnostics]
    assert any("Mitsuba 3 has no coating" in msg for msg in v3_messages)


def _box_mesh(per_face: bool, inward: bool = False) -> MeshData:
    """A 12-triangle box [0,2]x[0,1]x[0,3], outward wound (or inward)."""
    corners = np.array([[x, y, z] for x in (0, 2) for y in (0, 1) for z in (0, 3)], dtype=np.float64)
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    tris = [t for a, b, c, d in quads for t in ((a, b, c), (a, c, d))]
    if inward:
        tris = [(a, c, b) for a, b, c in tris]
    if not per_face:
        return MeshData(corners, np.array(tris), None, None)
    pos = corners[np.array(tris).ravel()]
    return MeshData(pos, np.arange(len(pos)).reshape(-1, 3), None, None)


@pytest.mark.parametrize("per_face", [False, True])
def test_exact_box_is_found(per_face):
    """exact_box recognises a 12-triangle box (shared or per-face vertices),
    inward wound as reversed, and not an open box. The writer does not use it
    yet: Mitsuba 3.9 cannot merge its cube (a mesh with uvs and normals) with
    other meshes of the same bsdf (measured on bitterli/cornell-box)."""
    from sceneport.formats.mitsuba.write import exact_box
    box = _box_mesh(per_face)
    local, reverse = exact_box(box)
    assert not reverse and np.linalg.det(local[:3, :3]) != 0
    corners = (local @ np.array([[x, y, z, 1] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]).T).T[:, :3]
    assert {tuple(c) for c in np.round(corners, 9)} == {tuple(c) for c in np.round(box.positions, 9)}
    assert exact_box(_box_mesh(per_face, inward=True))[1] is True
    assert exact_box(MeshData(box.positions, box.indices[:-1], None, None)) is None


def _grid(normals: bool) -> MeshData:
    """A planar 3x3-vertex grid over [-1,1]^2, wound about +z: a mesh that is
    no exact rectangle."""
    x, y = np.meshgrid(np.linspace(-1, 1, 3), np.linspace(-1, 1, 3))
    pos = np.column_stack([x.ravel(), y.ravel(), np.zeros(9)])
    idx = np.array([t for i in range(2) for j in range(2)
                    for t in ((3 * i + j, 3 * i + j + 1, 3 * i + j + 4), (3 * i + j, 3 * i + j + 4, 3 * i + j + 3))])
    return MeshData(pos, idx, np.tile([0, 0, 1.0], (9, 1)) if normals else None, None)


@pytest.mark.parametrize("kind", ["rectangle", "quad-mesh", "flat-mesh", "smooth-mesh", "cube"])
@pytest.mark.parametrize("mirrored", [False, True])
@pytest.mark.parametrize("reverse", [False, True])
def test_media_sides_survive_mirrors_and_reversal(tmp_path, kind, mirrored, reverse):
    """A null shape with ink (absorbing, sigma_t 0.5) inside, seen from -z
    against a white environment, written for Mitsuba 3 and rendered: the
    rays through the centre end in the ink (black) exactly when the
    canonical side says they go into it: a planar shape whose canonical
    normal (pbrt's: object +z through the inverse transpose, turned by
    reverse_orientation) faces the camera, or a reversed (inside-out) cube.
    Mitsuba takes media from the winding, not the normals: mirrored
    rectangles and cubes swap them unless the writer compensates."""
    s = base_scene(8, 8, 4)
    s.lights = [EnvironmentLight(radiance=1.0)]
    s.materials = {"null": Interface(name="null")}
    s.media = {"ink": HomogeneousMedium(name="ink", sigma_a=0.5, sigma_s=0.0)}
    shape = {"rectangle": Rectangle, "cube": Cube, "quad-mesh": lambda: TriangleMesh(mesh=quad(uvs=False)),
             "flat-mesh": lambda: TriangleMesh(mesh=_grid(False)),
             "smooth-mesh": lambda: TriangleMesh(mesh=_grid(True))}[kind]()
    shape.transform = (np.diag([1.0, 1, -1, 1]) if mirrored else np.eye(4)) @ np.diag([0.8, 0.8, 0.8, 1])
    shape.reverse_orientation = reverse
    shape.material = "null"
    shape.media = MediumInterface(inside="ink", outside=None)
    s.shapes = [shape]
    result = write(s, tmp_path)
    types = [sh.get("type") for sh in ET.parse(result.main_file).getroot().iter("shape")]
    if kind in ("rectangle", "quad-mesh"):
        assert types == ["rectangle"]
    img = render_mitsuba(result.main_file, None, 4, seed=1).image
    centre = img[3:5, 3:5].mean()
    assert centre < 0.05 or centre > 0.3, centre
    if kind == "cube":
        into_ink = reverse
    else:
        normal_z = (-1 if mirrored else 1) * (-1 if reverse else 1)
        into_ink = normal_z < 0  # faces the camera at -z: the ink (inside) is behind
    assert (centre < 0.05) == into_ink, centre


# ---------------------------------------------------------------- exact primitives, Bitterli's cornell box

from conftest import CORPUS, corpus_entries, entry_path  # noqa: E402

CORNELL = {r["format"]: r for r in corpus_entries("pbrt-v3", "pbrt-v4", "mitsuba-3")
           if r["same_scene"] == "bitterli/cornell-box" and r["path"].startswith("bitterli/")}


def _cornell(fmt: str) -> Path:
    if fmt not in CORNELL:
        pytest.skip(f"bitterli/cornell-box ({fmt}) not in the corpus at {CORPUS}")
    return entry_path(CORNELL[fmt])


def _shape_types(path) -> list[str]:
    return sorted(sh.get("type") for sh in ET.parse(path).getroot().iter("shape"))


@pytest.mark.parametrize("fmt", ["pbrt-v3", "pbrt-v4"])
def test_cornell_box_quads_and_boxes_become_rectangles_and_cubes(tmp_path, monkeypatch, fmt):
    """Bitterli's cornell box in pbrt (walls, light: 2-triangle quads; boxes:
    24-vertex meshes) is written for Mitsuba 3 as 6 rectangles and 2 cubes,
    which Mitsuba 3.9 loads (its mesh merging accepts them: no flip_normals,
    see write.py shape()) and renders like the same scene written as PLY
    meshes (the detection switched off), within the seed-to-seed noise."""
    from sceneport.formats.mitsuba.write import _Writer
    from sceneport.verify.mitsuba import render_mitsuba
    scene = sceneport.read(_cornell(fmt))
    scene.options.film.width, scene.options.film.height, scene.options.film.crop = 32, 32, None
    prims = write(scene, tmp_path, name="prims")
    assert _shape_types(prims.main_file) == ["cube"] * 2 + ["rectangle"] * 6
    a = render_mitsuba(prims.main_file, None, 32, seed=1).image
    a2 = render_mitsuba(prims.main_file, None, 32, seed=2).image
    monkeypatch.setattr(_Writer, "exact_primitive", lambda self, s: s)
    meshes = write(scene, tmp_path, name="meshes")
    assert _shape_types(meshes.main_file) == ["ply"] * 8
    b = render_mitsuba(meshes.main_file, None, 32, seed=1).image
    floor, err = np.abs(a - a2).mean(), np.abs(a - b).mean()
    print(f"{fmt}: primitives vs meshes {err:.4f}, seed-to-seed {floor:.4f}, means {a.mean():.4f} {b.mean():.4f}")
    assert a.mean() > 0.05
    assert err <= 1.5 * floor


def test_mitsuba3_cornell_box_through_pbrt_v4_keeps_its_primitives(tmp_path):
    """Mitsuba 3 rectangle/cube -> pbrt-v4 (triangle meshes) -> Mitsuba 3:
    rectangles and cubes again, and the same picture within noise."""
    from sceneport.verify.mitsuba import render_mitsuba
    src = _cornell("mitsuba-3")
    before = _shape_types(src)
    v4 = sceneport.write(sceneport.read(src), tmp_path / "v4", "pbrt-v4")
    assert "rectangle" not in open(v4.main_file).read()
    back = write(sceneport.read(v4.main_file), tmp_path, name="back")
    assert _shape_types(back.main_file) == before and "cube" in before and "rectangle" in before
    a = render_mitsuba(src, 32, 32, seed=1).image
    a2 = render_mitsuba(src, 32, 32, seed=2).image
    b = render_mitsuba(back.main_file, 32, 32, seed=1).image
    floor, err = np.abs(a - a2).mean(), np.abs(a - b).mean()
    print(f"original vs round trip {err:.4f}, seed-to-seed {floor:.4f}")
    assert err <= 1.5 * floor


PRIMITIVES_XML = """<scene version="3.0.0">
<integrator type="path"/>
<sensor type="perspective"><float name="fov" value="45"/>
 <transform name="to_world"><lookat origin="0, -6, 2" target="0, 0, 0" up="0, 0, 1"/></transform>
 <film type="hdrfilm"><integer name="width" value="24"/><integer name="height" value="24"/></film></sensor>
<bsdf type="diffuse" id="grey"/>
<bsdf type="diffuse" id="red"><rgb name="reflectance" value="0.8, 0.2, 0.2"/></bsdf>
<shape type="rectangle"><transform name="to_world"><scale x="3" y="3"/></transform><ref id="grey"/></shape>
<shape type="rectangle"><transform name="to_world"><scale x="-1"/><rotate x="1" angle="-60"/>
 <translate z="1" y="1"/></transform><ref id="red"/><boolean name="flip_normals" value="true"/></shape>
<shape type="cube"><transform name="to_world"><scale x="0.5" y="0.3" z="0.4"/><rotate z="1" angle="30"/>
 <translate x="1" z="0.4"/></transform><ref id="grey"/></shape>
<shape type="cube"><transform name="to_world"><scale x="-0.3" y="0.3" z="0.3"/><translate x="-1" z="0.3"/>
 </transform><ref id="grey"/></shape>
<shape type="rectangle"><transform name="to_world"><scale value="0.5"/><rotate x="1" angle="180"/>
 <translate z="3"/></transform><emitter type="area"><rgb name="radiance" value="8"/></emitter></shape>
</scene>
"""


def test_mitsuba3_primitives_through_pbrt_v4_come_back(tmp_path):
    """Rectangles (one mirrored and flipped) and cubes (one mirrored) of a
    Mitsuba 3 scene written here, through pbrt-v4 and back: the same
    primitives, rendering the same picture within noise. (The flipped
    rectangle has a bsdf of its own: Mitsuba 3.9 refuses to merge it with
    unflipped meshes of the same bsdf, measured: "Mesh::merge(): the two
    meshes are incompatible".)"""
    from sceneport.verify.mitsuba import render_mitsuba
    src = tmp_path / "prims.xml"
    src.write_text(PRIMITIVES_XML)
    v4 = sceneport.write(sceneport.read(src), tmp_path / "v4", "pbrt-v4")
    back = write(sceneport.read(v4.main_file), tmp_path, name="back")
    assert _shape_types(back.main_file) == _shape_types(src)
    a = render_mitsuba(src, None, 32, seed=1).image
    a2 = render_mitsuba(src, None, 32, seed=2).image
    b = render_mitsuba(back.main_file, None, 32, seed=1).image
    floor, err = np.abs(a - a2).mean(), np.abs(a - b).mean()
    print(f"original vs round trip {err:.4f}, seed-to-seed {floor:.4f}")
    assert a.mean() > 0.02
    assert err <= 1.5 * floor


@pytest.mark.parametrize("mirrored", [False, True])
@pytest.mark.parametrize("reverse", [False, True])
def test_rectangle_media_sides_read_back_from_mitsuba06(tmp_path, mirrored, reverse):
    """No Mitsuba 0.6 renderer here: its rectangle is analytic, its normal
    to_world applied to a Normal (0.6 src/shapes/rectangle.cpp), so unlike
    Mitsuba 3 a mirrored one keeps its media sides. Written for 0.6 and read
    back, the ink stays on the canonical side it was on."""
    s = lit(base_scene(8, 8, 1))
    s.materials = {"null": Interface(name="null")}
    s.media = {"ink": HomogeneousMedium(name="ink", sigma_a=0.5, sigma_s=0.0)}
    rect = Rectangle(transform=np.diag([1.0, 1, -1 if mirrored else 1, 1]), reverse_orientation=reverse,
                     material="null", media=MediumInterface(inside="ink", outside=None))
    s.shapes = [rect]

    def ink_behind_normal(shape) -> bool:
        normal_z = (np.linalg.inv(shape.transform[:3, :3]).T @ [0, 0, 1])[2] * (-1 if shape.reverse_orientation else 1)
        return (normal_z > 0) == (shape.media.inside == "ink")  # ink on the -normal side, i.e. inside

    back = sceneport.read(write(s, tmp_path, "mitsuba-0.6").main_file).shapes[0]
    assert isinstance(back, Rectangle)
    assert ink_behind_normal(back) == ink_behind_normal(rect)
    text = Path(write(s, tmp_path, "mitsuba-0.6", name="again").main_file).read_text()
    assert "flipNormals" not in text and "flip_normals" not in text
