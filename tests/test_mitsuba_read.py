"""The Mitsuba reader: the corpus, and the semantics a conversion depends on,
checked against Mitsuba 3 itself where it can say (renders, texture and
emitter evaluations, loaded mesh buffers)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sceneport.formats.mitsuba.sky import SKY06_TO_CANONICAL, SUN06_TO_CANONICAL

from conftest import corpus_params, entry_path
from sceneport.diagnostics import Diagnostics, SceneError
from sceneport.formats.mitsuba.read import read
from sceneport.scene import materials as M
from sceneport.scene import shapes as S
from sceneport.scene import textures as T
from sceneport.scene.spectra import RGB, Blackbody, NamedSpectrum, SampledSpectrum

MITSUBA = ("mitsuba-0.6", "mitsuba-3")

# Unused properties left in the corpus, each decided:
KEPT_UNUSED = {
    # lajolla's own integrator option; neither Mitsuba version has it.
    "lajolla/vol_cbox": ["property 'version' of integrator 'volpath'"],
}
# Scenes Mitsuba 3 itself only loads with -D (measured: mi.load_file fails with
# "undefined parameter: $spp"); read with the value the docs render with.
DEFINES = {"mitsuba-data/sensor_thinlens": {"spp": "4"}}


def write(tmp_path, text: str, name="scene.xml"):
    p = tmp_path / name
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text(text)
    return p


def read_text(tmp_path, text: str, defines=None):
    d = Diagnostics()
    return read(str(write(tmp_path, text)), d, defines), d


def v3(body: str) -> str:
    return f'<scene version="3.0.0">\n{body}\n</scene>\n'


def v06(body: str) -> str:
    return f'<scene version="0.5.0">\n{body}\n</scene>\n'


# ----------------------------------------------------------------------------- corpus

@pytest.mark.parametrize("row", corpus_params(*MITSUBA))
def test_corpus_scene_reads_with_only_the_decided_unused_parameters(row):
    d = Diagnostics()
    scene = read(str(entry_path(row)), d, DEFINES.get(row["path"]))
    assert scene.source_format == row["format"], "version told by <scene version>"
    unused = [x.message.removesuffix(" is not used by the conversion") for x in d if x.code == "unused-parameter"]
    assert unused == KEPT_UNUSED.get(row["path"], [])
    assert all(x.loc is not None and x.loc.line > 0 for x in d if x.code == "unused-parameter")
    assert scene.shapes or scene.instances
    for shape in scene.all_shapes():
        assert shape.material in scene.materials
        if isinstance(shape, S.TriangleMesh):  # the lazy loaders work on the real files
            assert len(shape.mesh.positions) and len(shape.mesh.indices)
            assert shape.mesh.indices.max() < len(shape.mesh.positions)


def test_thinlens_doc_scene_needs_its_define_as_in_mitsuba():
    rows = [r for r in corpus_params(*MITSUBA) if r.values[0] and r.values[0]["path"] in DEFINES]
    if not rows:
        pytest.skip("corpus not found")
    with pytest.raises(SceneError, match=r"undefined parameter: \$spp"):
        read(str(entry_path(rows[0].values[0])), Diagnostics())


# ----------------------------------------------------------------------------- camera

def _mitsuba():
    mi = pytest.importorskip("mitsuba")
    mi.set_variant("scalar_rgb")
    return mi


CAMERA_SCENE = v3('''
  <integrator type="path"><integer name="max_depth" value="2"/></integrator>
  <sensor type="perspective">
    <float name="fov" value="40"/>
    <string name="fov_axis" value="y"/>
    <transform name="to_world"><lookat origin="0, 0, 0" target="0, 0, 1" up="0, 1, 0"/></transform>
    <sampler type="independent"><integer name="sample_count" value="4"/></sampler>
    <film type="hdrfilm">
      <integer name="width" value="48"/><integer name="height" value="24"/>
      <rfilter type="box"/>
    </film>
  </sensor>
  <shape type="sphere">
    <point name="center" x="0.4" y="0.2" z="1"/>
    <float name="radius" value="0.03"/>
    <emitter type="area"><rgb name="radiance" value="10"/></emitter>
  </shape>''')


def test_camera_mirror_and_fov_axis_match_a_mitsuba_render(tmp_path):
    """Where Mitsuba 3 draws a small emitter equals where the canonical camera
    (pbrt's frame: +x image right) projects it, with the fov converted from
    Mitsuba's y axis to x by 2 atan(tan(f/2) ratio)."""
    mi = _mitsuba()
    path = write(tmp_path, CAMERA_SCENE)
    img = np.asarray(mi.render(mi.load_file(str(path)), spp=4))[..., :3].sum(-1)
    row, col = np.unravel_index(np.argmax(img), img.shape)

    scene = read(str(path), Diagnostics())
    cam = scene.options.camera
    W, H = scene.options.film.width, scene.options.film.height
    assert (cam.fov, cam.fov_axis) == (40.0, "y")
    p = np.linalg.inv(cam.transform) @ np.array([0.4, 0.2, 1.0, 1.0])
    tx = math.tan(math.radians(cam.fov_along("x", W, H)) / 2)
    ty = math.tan(math.radians(cam.fov_along("y", W, H)) / 2)
    x_pix = W / 2 * (1 + p[0] / (p[2] * tx))  # canonical +x is image right
    y_pix = H / 2 * (1 - p[1] / (p[2] * ty))  # +y image up, rows from the top
    assert abs(col + 0.5 - x_pix) < 1.0, (col, x_pix)
    assert abs(row + 0.5 - y_pix) < 1.0, (row, y_pix)
    assert x_pix < W / 2, "world +x (Mitsuba camera +x) is on the image's left"


def test_orthographic_window_matches_a_mitsuba_render(tmp_path):
    mi = _mitsuba()
    xml = CAMERA_SCENE.replace('<sensor type="perspective">', '<sensor type="orthographic">').replace(
        '<float name="fov" value="40"/>', "").replace('<string name="fov_axis" value="y"/>', "").replace(
        'x="0.4" y="0.2" z="1"', 'x="0.5" y="0.25" z="1"')
    path = write(tmp_path, xml)
    img = np.asarray(mi.render(mi.load_file(str(path)), spp=4))[..., :3].sum(-1)
    row, col = np.unravel_index(np.argmax(img), img.shape)
    scene = read(str(path), Diagnostics())
    cam, film = scene.options.camera, scene.options.film
    x0, x1, y0, y1 = cam.screen_window
    p = np.linalg.inv(cam.transform) @ np.array([0.5, 0.25, 1.0, 1.0])
    x_pix = film.width * (p[0] - x0) / (x1 - x0)
    y_pix = film.height * (y1 - p[1]) / (y1 - y0)
    assert abs(col + 0.5 - x_pix) < 1.0 and abs(row + 0.5 - y_pix) < 1.0, ((col, row), (x_pix, y_pix))


def test_focal_length_without_fov_is_a_diagonal_fov(tmp_path):
    scene, _ = read_text(tmp_path, v3('<sensor type="perspective"><string name="focal_length" value="35mm"/></sensor>'))
    cam = scene.options.camera
    # 36 x 24 mm film: the diagonal is sqrt(36^2 + 24^2) = 43.27 mm.
    assert cam.fov_axis == "diagonal"
    assert cam.fov == pytest.approx(math.degrees(2 * math.atan(43.2666 / 70)), rel=1e-4)


def test_06_camel_case_names_are_read(tmp_path):
    scene, d = read_text(tmp_path, v06('''
  <sensor type="perspective">
    <float name="fov" value="30"/><string name="fovAxis" value="smaller"/>
    <float name="nearClip" value="0.5"/>
    <transform name="toWorld"><lookAt origin="0,0,5" target="0,0,0" up="0,1,0"/></transform>
    <sampler type="independent"><integer name="sampleCount" value="7"/></sampler>
  </sensor>
  <integrator type="path"><integer name="maxDepth" value="3"/></integrator>'''))
    o = scene.options
    assert (o.camera.fov_axis, o.camera.near_clip, o.sampler.spp) == ("smaller", 0.5, 7)
    assert o.integrator.max_depth == 2, "Mitsuba's 3 path vertices are 2 bounces"
    assert not d.by_code("unused-parameter")


# ----------------------------------------------------------------------------- values

def test_srgb_is_linearised(tmp_path):
    scene, _ = read_text(tmp_path, v06('<bsdf type="diffuse" id="a"><srgb name="reflectance" value="0.5, 1, 0"/></bsdf>'))
    r = scene.materials["a"].reflectance
    # IEC 61966-2-1: ((0.5 + 0.055) / 1.055) ** 2.4
    assert (r.r, r.g, r.b) == pytest.approx((0.2140411, 1.0, 0.0), abs=1e-6)


def test_spectrum_forms(tmp_path):
    write(tmp_path, "# wavelength value\n400 0.25\n500 0.5\n600 0.75\n", "spd/ramp.spd")
    scene, _ = read_text(tmp_path, v06('''
  <bsdf type="diffuse" id="pairs"><spectrum name="reflectance" value="400:0.1, 700:0.9"/></bsdf>
  <bsdf type="diffuse" id="const"><spectrum name="reflectance" value="0.3"/></bsdf>
  <bsdf type="diffuse" id="file"><spectrum name="reflectance" filename="spd/ramp.spd"/></bsdf>
  <shape type="sphere"><emitter type="area"><blackbody name="radiance" temperature="3000K" scale="2"/></emitter></shape>'''))
    assert scene.materials["pairs"].reflectance == SampledSpectrum((400.0, 700.0), (0.1, 0.9))
    assert scene.materials["const"].reflectance == 0.3
    f = scene.materials["file"].reflectance
    assert (f.wavelengths, f.values) == ((400.0, 500.0, 600.0), (0.25, 0.5, 0.75))
    em = scene.shapes[0].emission
    assert em.radiance == Blackbody(3000.0, "none") and em.scale == 2.0


def test_default_and_dollar_substitution_and_defines(tmp_path):
    text = v3('<default name="r" value="2"/>\n<default name="r" value="9"/>\n'
              '<shape type="sphere"><float name="radius" value="$r"/></shape>')
    scene, _ = read_text(tmp_path, text)
    assert scene.shapes[0].radius == 2.0, "the first <default> wins"
    scene, _ = read_text(tmp_path, text, {"r": "3"})
    assert scene.shapes[0].radius == 3.0, "a define overrides the default, as mitsuba -D"


def test_include_splices_with_its_own_folder_and_version(tmp_path):
    write(tmp_path, '<scene version="0.5.0"><bsdf type="conductor" id="metal"/>'
          '<default name="spp" value="9"/></scene>', "parts/materials.xml")
    scene, _ = read_text(tmp_path, v3('''<include filename="parts/materials.xml"/>
  <sampler type="independent"><integer name="sample_count" value="$spp"/></sampler>
  <shape type="sphere"><ref id="metal"/></shape>'''))
    assert scene.source_format == "mitsuba-3"
    assert scene.shapes[0].material == "metal"
    assert scene.materials["metal"].eta == NamedSpectrum("metal-Cu-eta"), "the 0.5 file's conductor default"
    assert str(tmp_path / "parts" / "materials.xml") in scene.source_files


# ----------------------------------------------------------------------------- transforms

def test_transform_elements_apply_in_order(tmp_path):
    scene, _ = read_text(tmp_path, v3('''<shape type="rectangle"><transform name="to_world">
      <translate x="1"/><scale value="2"/><rotate y="1" angle="90"/>
      <matrix value="1 0 0 0  0 1 0 5  0 0 1 0  0 0 0 1"/>
    </transform></shape>'''))
    m = scene.shapes[0].transform
    # origin -> (1,0,0) -> (2,0,0) -> rotated about +y by 90 deg: (0,0,-2) -> +5 in y
    assert m @ np.array([0, 0, 0, 1.0]) == pytest.approx([0, 5, -2, 1], abs=1e-12)
    # +z rotates to +x about +y (right-handed)
    assert m[:3, :3] @ np.array([0, 0, 1.0]) == pytest.approx([2, 0, 0], abs=1e-12)


def test_transforms_match_mitsubas_own_vertices(tmp_path):
    """Mitsuba 3 bakes to_world into a mesh's vertices: the canonical
    transform applied to the file's vertices must give the same points."""
    mi = _mitsuba()
    write(tmp_path, OBJ, "m.obj")
    body = '''<transform name="to_world">
        <matrix value="1 0.2 0 0  0 1 0 0.5  0.1 0 1 0  0 0 0 1"/><rotate x="0.3" y="1" z="0.2" angle="37"/>
        <scale x="2" y="1" z="0.5"/><lookat origin="1, 2, 3" target="0, 0, 0" up="0, 0, 1"/><translate value="1 -2 3"/>
      </transform>'''
    scene, _ = read_text(tmp_path, v3(f'<shape type="obj" id="m"><string name="filename" value="m.obj"/>{body}</shape>'))
    shape = scene.shapes[0]
    ours = (shape.transform @ np.c_[shape.mesh.positions, np.ones(3)].T).T[:, :3]
    ref = mi.load_file(str(tmp_path / "scene.xml")).shapes()[0]
    theirs = np.asarray(mi.traverse(ref)["vertex_positions"]).reshape(-1, 3)
    assert np.sort(ours, axis=0) == pytest.approx(np.sort(theirs, axis=0), abs=1e-5)


# ----------------------------------------------------------------------------- materials

def test_blendbsdf_weight_selects_the_second_bsdf(tmp_path):
    scene, _ = read_text(tmp_path, v3('''<bsdf type="blendbsdf" id="mix">
      <float name="weight" value="0.8"/>
      <bsdf type="diffuse" id="red"><rgb name="reflectance" value="1 0 0"/></bsdf>
      <bsdf type="diffuse" id="green"><rgb name="reflectance" value="0 1 0"/></bsdf>
    </bsdf>'''))
    mix = scene.materials["mix"]
    # canonical Mix: amount weights materials[1]
    assert isinstance(mix, M.Mix) and mix.materials == ("red", "green") and mix.amount == 0.8


@pytest.mark.parametrize("version,expected", [("0.5.0", "copper"), ("3.0.0", "mirror")])
def test_conductor_default_depends_on_version(tmp_path, version, expected):
    scene, _ = read_text(tmp_path, f'<scene version="{version}"><bsdf type="conductor" id="c"/></scene>')
    c = scene.materials["c"]
    if expected == "copper":
        assert (c.eta, c.k, c.reflectance) == (NamedSpectrum("metal-Cu-eta"), NamedSpectrum("metal-Cu-k"), None)
    else:
        assert (c.eta, c.k, c.reflectance) == (None, None, 1.0)


def test_roughness_is_alpha_with_distribution(tmp_path):
    scene, _ = read_text(tmp_path, v3('''
      <bsdf type="roughconductor" id="a"><float name="alpha_u" value="0.05"/><float name="alpha_v" value="0.3"/>
        <string name="distribution" value="ggx"/><string name="material" value="Au"/></bsdf>
      <bsdf type="roughplastic" id="b"/>'''))
    a, b = scene.materials["a"].roughness, scene.materials["b"].roughness
    assert (a.alpha_u, a.alpha_v, a.distribution, a.remap) == (0.05, 0.3, "ggx", None)
    assert (b.alpha_u, b.distribution) == (0.1, "beckmann"), "Mitsuba's rough defaults"
    assert scene.materials["a"].eta == NamedSpectrum("metal-Au-eta")


def test_twosided_and_one_sided(tmp_path):
    scene, _ = read_text(tmp_path, v3('''<bsdf type="diffuse" id="one"/>
      <bsdf type="twosided" id="two"><ref id="one"/></bsdf>
      <shape type="sphere"/>'''))
    assert scene.materials["one"].one_sided and not scene.materials["two"].one_sided
    default = scene.materials[scene.shapes[0].material]
    assert isinstance(default, M.Diffuse) and default.one_sided and default.reflectance == 0.5


def test_mixture_mask_and_bumpmap(tmp_path):
    scene, d = read_text(tmp_path, v06('''
      <bsdf type="mixturebsdf" id="mx"><string name="weights" value="0.2, 0.3, 0.5"/>
        <bsdf type="diffuse" id="a"/><bsdf type="diffuse" id="b"/><bsdf type="diffuse" id="c"/></bsdf>
      <bsdf type="mask" id="leaf"><float name="opacity" value="0.25"/><bsdf type="diffuse"/></bsdf>
      <bsdf type="bumpmap" id="bumpy"><texture type="checkerboard"/><bsdf type="roughplastic"/></bsdf>
      <shape type="sphere"><ref id="leaf"/></shape>'''))
    mats = scene.materials
    # 0.2 a + 0.3 b + 0.5 c as nested two-way mixes, each amount weighting the newcomer
    top = mats["mx"]
    inner = mats[top.materials[0]]
    assert top.materials[1] == "c" and top.amount == pytest.approx(0.5)
    assert inner.materials == ("a", "b") and inner.amount == pytest.approx(0.6)
    assert scene.shapes[0].alpha == 0.25 and isinstance(mats["leaf"], M.Diffuse)
    assert isinstance(mats["bumpy"], M.CoatedDiffuse) and isinstance(mats["bumpy"].bump, T.TextureRef)
    assert not d.by_code("unused-parameter")


def test_06_emitters_default_to_d65(tmp_path):
    scene, _ = read_text(tmp_path, v06('<shape type="sphere"><emitter type="area"/></shape><emitter type="point"/>'
                                       '<emitter type="spot"/>'))
    assert scene.shapes[0].emission.radiance == NamedSpectrum("stdillum-D65")
    assert scene.lights[0].intensity == NamedSpectrum("stdillum-D65")
    assert scene.lights[1].intensity == 1.0, "0.6 spot.cpp: intensity 1"


def test_dielectric_ior_names(tmp_path):
    scene, _ = read_text(tmp_path, v3('''<bsdf type="dielectric" id="g"><string name="int_ior" value="water"/>
      <float name="ext_ior" value="1.5"/></bsdf><bsdf type="dielectric" id="d"/>'''))
    assert scene.materials["g"].eta == pytest.approx(1.333 / 1.5)
    assert scene.materials["d"].eta == pytest.approx(1.5046 / 1.000277), "bk7 in air"


# ----------------------------------------------------------------------------- textures

def test_checkerboard_matches_mitsuba_evaluation(tmp_path):
    """Mitsuba 3's checkerboard at Mitsuba uv (u, v) equals the canonical
    (pbrt) checkerboard at canonical uv (u, 1 - v), through a to_uv."""
    mi = _mitsuba()
    scene, _ = read_text(tmp_path, v3('''<texture type="checkerboard" id="c">
      <rgb name="color0" value="1 0 0"/><rgb name="color1" value="0 1 0"/>
      <transform name="to_uv"><translate x="0.1" y="0.3"/><scale x="3" y="2"/></transform>
    </texture>'''))
    tex = scene.textures["c"]
    ref = mi.load_dict({"type": "checkerboard", "color0": {"type": "rgb", "value": [1, 0, 0]},
                        "color1": {"type": "rgb", "value": [0, 1, 0]},
                        "to_uv": mi.ScalarTransform4f().scale([3, 2, 1]).translate([0.1, 0.3, 0])})
    rng = np.random.default_rng(1)
    si = mi.SurfaceInteraction3f()
    for u, v in rng.random((200, 2)):
        si.uv = mi.Point2f(u, v)
        mitsuba_red = ref.eval(si)[0] > 0.5
        m = tex.mapping
        s, t = m.su * u + m.du, m.sv * (1 - v) + m.dv  # canonical uv is (u, 1 - v)
        canonical_red = (math.floor(s) + math.floor(t)) % 2 == 0  # pbrt: tex1 on even cells
        assert canonical_red == mitsuba_red, (u, v)
    assert (tex.tex1, tex.tex2) == (RGB(1, 0, 0), RGB(0, 1, 0))


def test_bitmap_uv_transform_is_flipped_to_canonical(tmp_path):
    write(tmp_path, "", "tex.png")
    scene, _ = read_text(tmp_path, v3('''<texture type="bitmap" id="b"><string name="filename" value="tex.png"/>
      <transform name="to_uv"><scale x="2" y="4"/><translate y="0.25"/></transform></texture>'''))
    tex = scene.textures["b"]
    assert tex.encoding == "srgb", "8-bit files are sRGB unless raw"
    # Mitsuba looks up row v' = 4 v_m + 0.25 from the top, v_m = 1 - v_c:
    # canonical image v (from the bottom) = 1 - v' = 4 v_c - 3.25.
    for vc in (0.0, 0.3, 0.9):
        vm = 1 - vc
        assert tex.mapping.sv * vc + tex.mapping.dv == pytest.approx(1 - (4 * vm + 0.25))
    assert (tex.mapping.su, tex.mapping.du) == (2.0, 0.0)


OBJ = "v 0 0 0\nv 1 0 0\nv 1 1 0\nvt 0.25 0.1\nvt 0.75 0.2\nvt 0.5 0.9\nf 1/1 2/2 3/3\n"
PLY = ("ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
       "property float u\nproperty float v\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n"
       "0 0 0 0.25 0.1\n1 0 0 0.75 0.2\n1 1 0 0.5 0.9\n3 0 1 2\n")


@pytest.mark.parametrize("kind,flip", [("obj", None), ("obj", "false"), ("ply", None), ("ply", "true")])
def test_flip_tex_coords_matches_mitsuba_mesh_uvs(tmp_path, kind, flip):
    """The canonical uv of each vertex is (u, 1 - v) of the uv Mitsuba 3
    loads (Mitsuba's v = 0 is the image top): OBJ flips by default, PLY not."""
    mi = _mitsuba()
    write(tmp_path, OBJ if kind == "obj" else PLY, f"m.{kind}")
    opt = f'<boolean name="flip_tex_coords" value="{flip}"/>' if flip else ""
    scene, _ = read_text(tmp_path, v3(f'<shape type="{kind}"><string name="filename" value="m.{kind}"/>{opt}</shape>'))
    uv = scene.shapes[0].mesh.uvs
    props = {"type": kind, "filename": str(tmp_path / f"m.{kind}")}
    if flip:
        props["flip_tex_coords"] = flip == "true"
    mesh = mi.load_dict(props)
    muv = np.asarray(mi.traverse(mesh)["vertex_texcoords"]).reshape(-1, 2)
    mpos = np.asarray(mi.traverse(mesh)["vertex_positions"]).reshape(-1, 3)
    ours = {tuple(np.round(p, 5)): tuple(t) for p, t in zip(scene.shapes[0].mesh.positions, uv)}
    for p, (u, v) in zip(mpos, muv):
        assert ours[tuple(np.round(p, 5))] == pytest.approx((u, 1 - v), abs=1e-6)


# ----------------------------------------------------------------------------- lights

def test_envmap_orientation_matches_mitsuba(tmp_path):
    """A hot texel of an equirect map: the canonical convention (lights.py)
    sends it along the same world direction as Mitsuba 3's envmap."""
    mi = _mitsuba()
    from sceneport.assets.images import write_image
    h, w = 16, 32
    img = np.full((h, w, 3), 0.01, np.float32)
    i, j = 5, 21  # row, column
    img[i, j] = 100.0
    write_image(tmp_path / "env.exr", img)
    xml = v3('''<emitter type="envmap"><string name="filename" value="env.exr"/>
      <transform name="to_world"><rotate x="1" angle="-90"/><rotate z="1" angle="30"/></transform></emitter>''')
    scene, _ = read_text(tmp_path, xml)
    light = scene.lights[0]
    u, v = (j + 0.5) / w, (i + 0.5) / h
    phi, theta = 2 * math.pi * u, math.pi * v
    d_light = np.array([math.sin(theta) * math.cos(phi), math.sin(theta) * math.sin(phi), math.cos(theta)])
    d = light.transform[:3, :3] @ d_light
    d /= np.linalg.norm(d)
    env = mi.load_file(str(tmp_path / "scene.xml")).emitters()[0]
    si = mi.SurfaceInteraction3f()
    si.wi = mi.Vector3f(*(-d))
    assert env.eval(si)[0] > 50, "Mitsuba sees the hot texel along the canonical direction"
    si.wi = mi.Vector3f(*(-(light.transform[:3, :3] @ (d_light * [1, 1, -1]))))
    assert env.eval(si)[0] < 1


def test_spot_cone_and_linear_ramp(tmp_path):
    scene, _ = read_text(tmp_path, v3('<emitter type="spot"><float name="cutoff_angle" value="30"/></emitter>'))
    s = scene.lights[0]
    # mitsuba3 spot.cpp: beam_width defaults to 3/4 of cutoff_angle
    assert (s.cone_angle, s.cone_delta, s.falloff) == (30.0, 7.5, "linear")


def test_area_light_is_one_sided(tmp_path):
    scene, _ = read_text(tmp_path, v3('<shape type="rectangle"><emitter type="area">'
                                      '<rgb name="radiance" value="2 3 4"/></emitter></shape>'))
    em = scene.shapes[0].emission
    assert em.radiance == RGB(2, 3, 4) and em.two_sided is False


# ----------------------------------------------------------------------------- shapes

def test_mirrored_mesh_keeps_mitsubas_emitting_side(tmp_path):
    """Mitsuba takes a mesh's face normal from its world-space vertices, so a
    mirroring to_world turns the face over; pbrt (canonical) does not."""
    write(tmp_path, OBJ, "m.obj")
    scene, _ = read_text(tmp_path, v3('''
      <shape type="obj"><string name="filename" value="m.obj"/><transform name="to_world"><scale x="-1"/></transform></shape>
      <shape type="obj"><string name="filename" value="m.obj"/></shape>
      <shape type="rectangle"><transform name="to_world"><scale x="-1"/></transform></shape>'''))
    def side_z(s):  # the canonical normal's z: vertex normals decide when there are some (pbrt)
        mesh = getattr(s, "mesh", None)
        n = mesh.normals[0] if mesh is not None and mesh.normals is not None else np.array([0, 0, 1.0])
        return float((np.linalg.inv(s.transform[:3, :3]).T @ n)[2] * (-1 if s.reverse_orientation else 1))
    # OBJ's triangle is wound about +z: mirrored, Mitsuba's face (and computed normals) point to -z.
    assert [np.sign(side_z(s)) for s in scene.shapes] == [-1, 1, 1]


@pytest.mark.parametrize("kind", ["obj", "obj-with-normals", "rectangle", "disk", "sphere"])
@pytest.mark.parametrize("mirrored", [False, True])
@pytest.mark.parametrize("flip", [False, True])
def test_emitting_side_matches_a_mitsuba_render(tmp_path, kind, mirrored, flip):
    """Mitsuba 3 itself: a one-sided emitting triangle (or rectangle) seen from
    +z, with and without a mirroring to_world and flip_normals, lights the
    image exactly when the canonical normal (object normal +z turned by the
    transform's inverse transpose, flipped by reverse_orientation: pbrt's rule)
    faces the camera."""
    mi = _mitsuba()
    write(tmp_path, "v -1 -1 0\nv 1 -1 0\nv 0 1 0\nf 1 2 3\n", "tri.obj")
    if kind == "obj-with-normals":  # vertex normals decide the side, mirrored or not
        write(tmp_path, "v -1 -1 0\nv 1 -1 0\nv 0 1 0\nvn 0 0 1\nf 1//1 2//1 3//1\n", "tri.obj")
        kind = "obj"
    tw = '<transform name="to_world"><scale x="-1"/></transform>' if mirrored else ""
    tw += '<boolean name="flip_normals" value="true"/>' if flip else ""
    src = '<string name="filename" value="tri.obj"/>' if kind == "obj" else ""
    xml = v3(f'''<integrator type="path"/><sensor type="perspective"><float name="fov" value="60"/>
      <transform name="to_world"><lookat origin="0,0,4" target="0,0,0" up="0,1,0"/></transform>
      <film type="hdrfilm"><integer name="width" value="8"/><integer name="height" value="8"/></film></sensor>
      <shape type="{kind}">{src}{tw}
        <emitter type="area"><rgb name="radiance" value="1"/></emitter></shape>''')
    path = write(tmp_path, xml)
    lit = float(np.asarray(mi.render(mi.load_file(str(path)), spp=1)).max()) > 0.5
    scene = read(str(path), Diagnostics())
    shape = scene.shapes[0]
    m = shape.transform[:3, :3]
    # pbrt's rule: vertex normals, when the mesh has them (the reader computes
    # Mitsuba's for a normal-less mesh), decide the side; else the winding (+z).
    mesh = getattr(shape, "mesh", None)
    n_obj = mesh.normals[0] if mesh is not None and mesh.normals is not None else np.array([0, 0, 1.0])
    normal = np.linalg.inv(m).T @ n_obj * (-1 if shape.reverse_orientation else 1)
    assert lit == (normal[2] > 0), (lit, normal)
    # ... and written back as Mitsuba 3, it lights the same side.
    import sceneport
    again = sceneport.write(scene, tmp_path / "out", "mitsuba-3").main_file
    assert (float(np.asarray(mi.render(mi.load_file(str(again)), spp=1)).max()) > 0.5) == lit


def test_shapegroup_and_instance(tmp_path):
    scene, _ = read_text(tmp_path, v3('''<shape type="shapegroup" id="g"><shape type="sphere"/></shape>
      <shape type="instance"><ref id="g"/><transform name="to_world"><translate x="3"/></transform></shape>'''))
    assert list(scene.groups) == ["g"] and isinstance(scene.groups["g"].shapes[0], S.Sphere)
    assert scene.instances[0].group == "g" and scene.instances[0].transform[0, 3] == 3


def test_medium_from_sigma_t_and_albedo(tmp_path):
    scene, _ = read_text(tmp_path, v3('''<medium type="homogeneous" id="fog">
      <float name="sigma_t" value="2"/><rgb name="albedo" value="0.5 0.25 1"/>
      <phase type="hg"><float name="g" value="0.3"/></phase></medium>
      <shape type="sphere"><ref name="interior" id="fog"/><bsdf type="null"/></shape>'''))
    fog = scene.media["fog"]
    assert fog.sigma_s == RGB(1.0, 0.5, 2.0) and fog.sigma_a == RGB(1.0, 1.5, 0.0) and fog.g == 0.3
    assert scene.shapes[0].media.inside == "fog"
    assert isinstance(scene.materials[scene.shapes[0].material], M.Interface)


def test_unused_property_is_reported_with_location(tmp_path):
    _, d = read_text(tmp_path, v3('<bsdf type="diffuse" id="a">\n  <float name="roughness" value="0.2"/>\n</bsdf>'))
    (u,) = d.by_code("unused-parameter")
    assert (u.loc.line, u.loc.col) == (3, 3) and "'roughness' of bsdf 'diffuse'" in u.message


def test_known_plugin_without_canonical_meaning_is_kept(tmp_path):
    scene, d = read_text(tmp_path, v3('<bsdf type="polarizer" id="h"><float name="theta" value="30"/></bsdf>'))
    h = scene.materials["h"]
    assert isinstance(h, M.Unknown) and h.type == "polarizer" and h.params == {"float theta": 30.0}
    assert d.by_code("unknown-type") and not d.by_code("unused-parameter")


# ----------------------------------------------------------------------------- conversion

@pytest.mark.parametrize("row", corpus_params(*MITSUBA))
def test_corpus_scene_converts_to_pbrt_v4(row, tmp_path):
    """The CLI path (read, write pbrt-v4) works, and pbrt-v4 reads the result
    back with the same camera (the mirror folded in), film and light count."""
    import sceneport
    defines = DEFINES.get(row["path"])
    scene = read(str(entry_path(row)), Diagnostics(), defines)
    result = sceneport.write(scene, tmp_path / "out", "pbrt-v4")
    back = sceneport.read(result.main_file, "pbrt-v4")
    assert not [x for x in back.diagnostics if x.code == "unused-parameter"]
    c0, c1 = scene.options.camera, back.options.camera
    assert np.allclose(c0.transform, c1.transform, atol=1e-5)
    W, H = scene.options.film.width, scene.options.film.height
    assert (back.options.film.width, back.options.film.height) == (W, H)
    if c0.projection == "perspective":
        assert c1.fov_along("x", W, H) == pytest.approx(c0.fov_along("x", W, H), rel=1e-5)
    emitters = lambda s: len(s.lights) + sum(1 for sh in s.all_shapes() if sh.emission is not None)  # noqa: E731
    assert emitters(back) == emitters(scene)


def test_heterogeneous_medium_and_path_folders(tmp_path):
    write(tmp_path, "VOL", "assets/volumes/smoke.vol")
    scene, d = read_text(tmp_path, v3('''<path value="assets"/>
      <medium type="heterogeneous" id="smoke">
        <volume type="gridvolume" name="sigma_t"><string name="filename" value="volumes/smoke.vol"/>
          <transform name="to_world"><scale value="2"/></transform></volume>
        <float name="albedo" value="0.5"/><float name="scale" value="4"/>
      </medium>'''))
    smoke = scene.media["smoke"]
    assert smoke.filename == str(tmp_path / "assets" / "volumes" / "smoke.vol"), "found through <path>"
    assert (smoke.sigma_s, smoke.sigma_a, smoke.scale) == (0.5, 0.5, 4.0), "the grid is the density of sigma_t"
    assert smoke.transform[0, 0] == 2.0
    assert not d.by_code("unused-parameter")


FIXTURES = __import__("pathlib").Path(__file__).parent / "fixtures" / "mitsuba"


def test_every_mitsuba3_plugin_is_lowered():
    d = Diagnostics()
    scene = read(str(FIXTURES / "every_plugin_3.xml"), d)
    kinds = {k: type(v).__name__ for k, v in scene.materials.items() if not k.startswith("bsdf-")}
    assert kinds == {"glass": "Dielectric", "thin": "Dielectric", "frosted": "Dielectric", "gold": "Conductor",
                     "custom": "Conductor", "plastic": "CoatedDiffuse", "rplastic": "CoatedDiffuse",
                     "disney": "Principled", "nothing": "Interface", "nm": "Diffuse", "front-back": "TwoSided"}
    assert scene.materials["thin"].thin and scene.materials["frosted"].roughness.alpha_u == 0.3
    assert scene.materials["plastic"].diffuse == T.TextureRef("tex")
    tex = scene.textures["tex"]
    assert (tex.encoding, tex.filter, tex.wrap) == ("linear", "point", "clamp")
    assert scene.materials["nm"].normal_map.endswith("red.ppm")
    assert [type(x).__name__ for x in scene.lights] == ["PointLight", "SpotLight", "DistantLight",
                                                        "EnvironmentLight", "ProjectionLight"]
    spot = scene.lights[1]
    assert (spot.cone_angle, spot.cone_delta) == (25.0, 15.0)
    assert spot.transform[:3, 2] == pytest.approx([0, -1, 0]), "the spot points along its lookat"
    assert scene.lights[2].transform[:3, 2] == pytest.approx([0, -1, 0]), "directional light travels along direction"
    cyl = scene.shapes[4]
    assert cyl.transform @ np.array([0, 0, cyl.z_max, 1.0]) == pytest.approx([1, 0, 2, 1])
    assert cyl.transform @ np.array([0, 0, cyl.z_min, 1.0]) == pytest.approx([1, 0, 0, 1])
    assert scene.shapes[2].reverse_orientation, "flip_normals"
    o = scene.options
    assert (o.camera.lens_radius, o.camera.focus_distance) == (0.05, 4.0)
    assert (o.sampler.kind, o.sampler.spp, o.sampler.jitter) == ("stratified", 16, False)
    assert (o.integrator.kind, o.integrator.max_depth) == ("volpath", 7)
    assert (o.filter.kind, o.film.width, o.film.height) == ("mitchell", 64, 48)
    assert not d.by_code("unused-parameter")


def test_every_mitsuba06_plugin_is_lowered():
    d = Diagnostics()
    scene = read(str(FIXTURES / "every_plugin_06.xml"), d)
    m = scene.materials
    assert m["clay"].sigma == pytest.approx(math.degrees(0.5 / math.sqrt(2))), "0.6 roughdiffuse.cpp: alpha / sqrt 2"
    assert isinstance(m["varnish"], M.CoatedDiffuse) and m["varnish"].thickness == 2.0
    assert isinstance(m["coated-gold"], M.CoatedConductor)
    assert m["coated-gold"].conductor_eta == NamedSpectrum("metal-Au-eta")
    assert (m["paper"].reflectance, m["paper"].transmittance) == (0.0, 0.7)
    assert m["ward"].roughness.alpha_v == 0.3
    half = scene.textures["half"]
    assert isinstance(half, T.ScaleTexture) and half.scale == 0.5
    checker = scene.textures[half.tex.name]
    assert checker.tex1 == RGB(*[0.21404114048223255] * 3) and checker.tex2 == 0.2
    sun, sky, env = scene.lights
    assert sun.direction == pytest.approx((0, 2 ** -0.5, 2 ** -0.5)) and sky.up == (0.0, 1.0, 0.0)
    # 0.6 sky.cpp is Hosek-Wilkie; only its sun (sunmodel.h) is Preetham's
    # and their units are folded into the scales (formats/mitsuba/sky.py)
    assert (sky.model, sun.model) == ("hosek-wilkie", "preetham")
    assert (sky.scale, sun.scale) == pytest.approx((2.0 * SKY06_TO_CANONICAL, 1.0 * SUN06_TO_CANONICAL))
    assert env.scale == 3.0
    o = scene.options
    assert (o.sampler.kind, o.filter.kind, o.film.kind, o.film.exposure) == ("halton", "lanczos", "ldr", 2.0)
    assert o.integrator.kind == "sppm" and d.by_code("approximated")
    assert not d.by_code("unused-parameter")


def test_substitution_follows_mitsuba_longest_name_and_escape(tmp_path):
    # parser.cpp: longest defined names first; '\$' is a literal dollar
    scene, _ = read_text(tmp_path, v3('<default name="r" value="2"/><default name="rr" value="5"/>'
                                      '<shape type="sphere" id="a\\$b"><float name="radius" value="$rr$r"/></shape>'))
    assert (scene.shapes[0].radius, scene.shapes[0].name) == (52.0, "a$b")


def test_06_three_sample_spectrum_is_rgb(tmp_path):
    scene, _ = read_text(tmp_path, v06('<bsdf type="diffuse" id="a"><spectrum name="reflectance" value="0.1 0.2 0.3"/></bsdf>'))
    assert scene.materials["a"].reflectance == RGB(0.1, 0.2, 0.3)


def test_shape_without_bsdf_gets_the_versions_default(tmp_path):
    """0.6 src/librender/shape.cpp Shape::configure: a medium transition gets
    the null bsdf, an emitter a black diffuse, any other shape diffuse 0.5.
    Mitsuba 3 gives every one of them diffuse 0.5 (asked of Mitsuba 3 itself)."""
    body = '''<medium type="homogeneous" id="fog"/>
      <shape type="rectangle" id="boundary"><ref name="interior" id="fog"/></shape>
      <shape type="rectangle" id="lamp"><emitter type="area"><rgb name="radiance" value="1"/></emitter></shape>
      <shape type="rectangle" id="plain"/>'''
    old, _ = read_text(tmp_path, v06(body))
    kinds = [old.materials[s.material] for s in old.shapes]
    assert isinstance(kinds[0], M.Interface)
    assert isinstance(kinds[1], M.Diffuse) and kinds[1].reflectance == 0.0
    assert isinstance(kinds[2], M.Diffuse) and kinds[2].reflectance == 0.5
    mi = _mitsuba()
    path = write(tmp_path, v3(body), "three.xml")
    loaded = {s.id(): s.bsdf() for s in mi.load_file(str(path)).shapes()}
    new = read(str(path), Diagnostics())
    for s in new.shapes:
        m = new.materials[s.material]
        assert isinstance(m, M.Diffuse) and m.reflectance == 0.5
        assert type(loaded[s.name]).__name__ == "SmoothDiffuse" or "Diffuse" in str(loaded[s.name])


def test_emitter_spectrum_keeps_its_brightness_through_the_writer(tmp_path):
    """Mitsuba's emitter spectra are absolute; the model's are luminance 1
    times scale (scene/lights.py). Read, written back and rendered by Mitsuba 3,
    a spectral area light is as bright as the original."""
    mi = _mitsuba()
    import sceneport
    xml = v3('''<integrator type="path"/><sensor type="perspective"><float name="fov" value="40"/>
      <transform name="to_world"><lookat origin="0,0,4" target="0,0,0" up="0,1,0"/></transform>
      <film type="hdrfilm"><integer name="width" value="8"/><integer name="height" value="8"/></film></sensor>
      <shape type="rectangle"><transform name="to_world"><scale value="10"/></transform><emitter type="area">
        <spectrum name="radiance" value="400:8, 500:6, 600:4, 700:2"/></emitter></shape>''')  # fills the view
    path = write(tmp_path, xml)
    scene = read(str(path), Diagnostics())
    em = scene.shapes[0].emission
    assert isinstance(em.radiance, SampledSpectrum) and em.scale == pytest.approx(5.0, rel=0.1)  # luminance ~5
    again = sceneport.write(scene, tmp_path / "out", "mitsuba-3").main_file
    a = np.asarray(mi.render(mi.load_file(str(path)), spp=4)).mean(axis=(0, 1))
    b = np.asarray(mi.render(mi.load_file(str(again)), spp=4)).mean(axis=(0, 1))
    assert b == pytest.approx(a, rel=1e-3)


@pytest.mark.parametrize("to_uv,drops", [('<scale x="2" y="3"/><translate x="0.25" y="0.5"/>', False),
                                         ('<matrix value="2 0 0.25 0 3 0.5 0 0 1"/>', True),
                                         ('<matrix value="2 0 0 0.25 0 3 0 0.5 0 0 1 0 0 0 0 1"/>', False)])
def test_to_uv_is_read_as_mitsuba_loads_it(tmp_path, to_uv, drops):
    """The canonical uv mapping equals the to_uv Mitsuba 3 itself loads
    (mi.traverse), with Mitsuba's v = 0 at the top: canonical v' = 1 - t_v(u, 1 - v).
    A 3x3 <matrix> is the upper-left of a 4x4 for Mitsuba 3 (measured): its
    third column does not translate uv, and the reader says it drops it."""
    mi = _mitsuba()
    from PIL import Image
    Image.new("RGB", (2, 2)).save(tmp_path / "tex.png")
    body = (f'<string name="filename" value="{tmp_path / "tex.png"}"/>'
            f'<transform name="to_uv">{to_uv}</transform>')
    scene, d = read_text(tmp_path, v3(f'<texture type="bitmap" id="b">{body}</texture>'))
    m = scene.textures["b"].mapping
    t = np.array(mi.traverse(mi.load_string(f'<texture version="3.0.0" type="bitmap">{body}</texture>'))["to_uv"].matrix)
    for u, v in ((0.1, 0.2), (0.7, 0.9)):
        tu, tv = t[0, 0] * u + t[0, 1] * (1 - v) + t[0, 2], t[1, 0] * u + t[1, 1] * (1 - v) + t[1, 2]
        assert (m.su * u + m.du, m.sv * v + m.dv) == pytest.approx((tu, 1 - tv))
    assert bool(d.by_code("dropped")) == drops


def test_texture_kind_follows_its_use(tmp_path):
    """A texture declared at the top level and used as a roughness (or a
    blend weight) is a float texture; as a reflectance a spectrum one."""
    from PIL import Image
    Image.new("RGB", (2, 2)).save(tmp_path / "t.png")
    scene, _ = read_text(tmp_path, v3('''
      <texture type="bitmap" id="rough"><string name="filename" value="t.png"/></texture>
      <texture type="bitmap" id="weight"><string name="filename" value="t.png"/></texture>
      <texture type="bitmap" id="colour"><string name="filename" value="t.png"/></texture>
      <texture type="bitmap" id="unused"><string name="filename" value="t.png"/></texture>
      <bsdf type="roughconductor" id="m"><ref name="alpha" id="rough"/></bsdf>
      <bsdf type="blendbsdf" id="b"><ref name="weight" id="weight"/>
        <bsdf type="diffuse"><ref name="reflectance" id="colour"/></bsdf><ref id="m"/></bsdf>'''))
    kinds = {n: t.kind for n, t in scene.textures.items()}
    assert kinds == {"rough": "float", "weight": "float", "colour": "spectrum", "unused": "spectrum"}


def test_rectangle_uv_is_canonical_and_survives_the_writer(tmp_path):
    """Mitsuba 3's own uv (si.uv of a ray hit, v = 0 at the image top) on a
    transformed rectangle equals the canonical rectangle uv of the model
    (scene/shapes.py: ((x+1)/2, (1-y)/2), v up) read back as (u, 1 - v); the
    same file written again by sceneport gives Mitsuba the same uv."""
    mi = _mitsuba()
    import sceneport
    xml = v3('''<shape type="rectangle"><transform name="to_world"><scale x="2" y="0.5"/>
      <rotate z="1" angle="30"/><rotate x="1" angle="-70"/><translate x="0.3" y="1" z="-2"/></transform></shape>''')
    path = write(tmp_path, xml)
    rect = read(str(path), Diagnostics()).shapes[0]
    again = sceneport.write(read(str(path), Diagnostics()), tmp_path / "out", "mitsuba-3").main_file
    for file in (path, again):
        scene = mi.load_file(str(file))
        for x, y in ((-0.8, -0.6), (0.5, 0.7), (0.9, -0.2)):
            world = rect.transform @ np.array([x, y, 0.0, 1.0])
            n = np.linalg.inv(rect.transform[:3, :3]).T @ [0, 0, 1.0]
            n /= np.linalg.norm(n)
            o = world[:3] + n
            si = scene.ray_intersect(mi.Ray3f(mi.Point3f(*o), mi.Vector3f(*(-n))))
            assert bool(si.is_valid())
            u, v = si.uv
            assert ((x + 1) / 2, (1 - y) / 2) == pytest.approx((u, 1 - v), abs=1e-4), (x, y)
