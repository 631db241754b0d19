"""Media sides of meshes whose triangles disagree with their vertex normals.

pbrt turns each triangle's face normal toward its vertex normals, and that
normal picks the medium (pbrt-v4 shapes.h Triangle, pbrt-v3 triangle.cpp
Intersect); Mitsuba 3 keeps the winding's face normal and picks the medium
by it (mitsuba3 interaction.h target_medium uses si.n). A mesh with half its
triangles wound against their normals must therefore be written with
exactly those triangles turned (Mitsuba 3 writer) and read as two shapes,
one with the media swapped (Mitsuba 3 reader).

The scene: an open-ended view through a box [-1, 1]^3 with an absorbing ink
inside (sigma_a 0.5, no scattering) and a null surface, in front of a white
environment. Seen from (0, 0, -5) with a 10 degree field of view every
camera ray crosses the front and back faces (2 units along z), so each pixel
is exp(-0.5 * 2 / cos(theta)) of white: the analytic reference. A triangle
read or written on the wrong side shows as 1 (no ink) or 0 (ink out to
infinity), far outside the tolerance.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

import sceneport

mi = pytest.importorskip("mitsuba", reason="Mitsuba 3 not installed: pip install mitsuba")
from sceneport.verify.mitsuba import render_mitsuba  # noqa: E402

SIGMA = 0.5
SIZE = 12
FOV = 10.0
SPP = 256
# Per-pixel tolerance: the absorbing ink is estimated with a yes/no
# transmittance per sample, sd sqrt(T(1-T)/256) = 0.03 at T = 0.37.
PIXEL_TOL = 0.15
MEAN_TOL = 0.03


def box_triangles() -> tuple[np.ndarray, np.ndarray]:
    """The 12 triangles of [-1, 1]^3, each with its own 3 corners (36
    vertices), wound outward; and each corner's outward face normal."""
    pos, nrm = [], []
    for axis in range(3):
        for sign in (-1.0, 1.0):
            n = np.zeros(3)
            n[axis] = sign
            u, v = np.zeros(3), np.zeros(3)
            u[(axis + 1) % 3], v[(axis + 2) % 3] = 1.0, 1.0
            if sign < 0:
                u, v = v, u  # cross(u, v) = n: outward
            c = [n + a * u + b * v for a, b in ((-1, -1), (1, -1), (1, 1), (-1, 1))]
            for tri in ((c[0], c[1], c[2]), (c[0], c[2], c[3])):
                pos += tri
                nrm += [n] * 3
    pos, nrm = np.array(pos), np.array(nrm)
    face = np.cross(pos[1::3] - pos[0::3], pos[2::3] - pos[0::3])
    assert (np.einsum("ij,ij->i", face, nrm[0::3]) > 0).all()
    return pos, nrm


def half_turned(pos: np.ndarray) -> np.ndarray:
    """Indices winding every second triangle (one of each face) the other way."""
    idx = np.arange(len(pos)).reshape(-1, 3)
    idx[1::2] = idx[1::2, ::-1]
    return idx


def analytic() -> np.ndarray:
    """exp(-sigma L) through each pixel centre: L = 2 / cos(theta) (the
    ray's z component), as every ray crosses the front and back faces."""
    t = math.tan(math.radians(FOV / 2))
    s = (np.arange(SIZE) + 0.5) / SIZE * 2 - 1
    x, y = np.meshgrid(s * t, s * t)
    return np.exp(-SIGMA * 2 * np.sqrt(1 + x * x + y * y))


def assert_matches_analytic(img: np.ndarray, label: str) -> None:
    grey = np.asarray(img, np.float64)[..., :3].mean(-1)
    ref = analytic()
    worst = float(np.abs(grey - ref).max())
    ratio = float(grey.mean() / ref.mean())
    print(f"{label}: mean / analytic {ratio:.4f}, worst pixel off by {worst:.3f}")
    assert worst < PIXEL_TOL, (label, worst)
    assert abs(ratio - 1) < MEAN_TOL, (label, ratio)


def _floats(a) -> str:
    return " ".join(f"{v:.9g}" for v in np.asarray(a, np.float64).ravel())


def pbrt_scene(path: Path, pos, nrm, idx, v3: bool = False) -> Path:
    """The box in pbrt: outward normals, half the windings inward."""
    material = 'Material ""' if v3 else 'Material "interface"'
    path.write_text(
        f'LookAt 0 0 -5  0 0 0  0 1 0\nCamera "perspective" "float fov" [{FOV}]\n'
        f'Film "{"image" if v3 else "rgb"}" "integer xresolution" [{SIZE}] "integer yresolution" [{SIZE}] '
        f'"string filename" "out.exr"\nPixelFilter "box"\nSampler "{"random" if v3 else "independent"}" '
        f'"integer pixelsamples" [{SPP}]\nIntegrator "volpath" "integer maxdepth" [5]\nWorldBegin\n'
        f'LightSource "infinite" "rgb L" [1 1 1]\n'
        f'MakeNamedMedium "ink" "string type" "homogeneous" "rgb sigma_a" [{SIGMA} {SIGMA} {SIGMA}] '
        f'"rgb sigma_s" [0 0 0]\n'
        f'AttributeBegin\nMediumInterface "ink" ""\n{material}\n'
        f'Shape "trianglemesh" "point{"" if v3 else "3"} P" [{_floats(pos)}] "normal N" [{_floats(nrm)}] '
        f'"integer indices" [{" ".join(str(int(i)) for i in np.ravel(idx))}]\nAttributeEnd\n'
        + ("WorldEnd\n" if v3 else ""))
    return path


def mitsuba_scene(path: Path, ply: str) -> Path:
    path.write_text(
        '<scene version="3.0.0"><integrator type="volpath"><integer name="max_depth" value="5"/></integrator>'
        f'<sensor type="perspective"><float name="fov" value="{FOV}"/><transform name="to_world">'
        '<lookat origin="0, 0, -5" target="0, 0, 0" up="0, 1, 0"/></transform>'
        f'<sampler type="independent"><integer name="sample_count" value="{SPP}"/></sampler>'
        f'<film type="hdrfilm"><integer name="width" value="{SIZE}"/><integer name="height" value="{SIZE}"/>'
        '<rfilter type="box"/></film></sensor><emitter type="constant"/>'
        '<medium type="homogeneous" id="ink"><float name="sigma_t" value="0.5"/><rgb name="albedo" value="0"/>'
        f'</medium><shape type="ply"><string name="filename" value="{ply}"/><bsdf type="null"/>'
        '<ref name="interior" id="ink"/></shape></scene>\n')
    return path


def render(path) -> np.ndarray:
    return render_mitsuba(path, None, SPP, seed=1).image


# ---------------------------------------------------------------- pbrt -> Mitsuba 3

def test_pbrt_v4_box_with_half_its_windings_turned_renders_the_ink_inside_in_mitsuba3(tmp_path):
    """pbrt-v4 -> Mitsuba 3: the writer turns exactly the 6 triangles that
    face away from their normals (the PLY it writes has every winding
    outward), and Mitsuba 3 renders the analytic transmittance."""
    pos, nrm = box_triangles()
    src = pbrt_scene(tmp_path / "box.pbrt", pos, nrm, half_turned(pos))
    out = sceneport.convert(str(src), str(tmp_path / "m3"), "mitsuba-3")
    shape = next(s for s in ET.parse(out.main_file).getroot().iter("shape"))
    from sceneport.assets.ply import read_ply
    mesh = read_ply(Path(out.main_file).parent / shape.find("string[@name='filename']").get("value"))
    p, i = np.asarray(mesh["positions"]), np.asarray(mesh["indices"])
    face = np.cross(p[i[:, 1]] - p[i[:, 0]], p[i[:, 2]] - p[i[:, 0]])
    centre = p[i].mean(axis=1)
    assert (np.einsum("ij,ij->i", face, centre) > 0).all()  # all outward now
    assert_matches_analytic(render(out.main_file), "pbrt-v4 -> Mitsuba 3")


def test_the_scene_needs_the_per_triangle_turn(tmp_path, monkeypatch):
    """The same conversion with no triangle turned (what a whole-mesh
    choice gives for 6 of 12) is far from the analytic image: the test
    above can fail."""
    from sceneport.formats.mitsuba.write import _Writer
    monkeypatch.setattr(_Writer, "turned_triangles", lambda self, s, m: (None, False))
    pos, nrm = box_triangles()
    src = pbrt_scene(tmp_path / "box.pbrt", pos, nrm, half_turned(pos))
    out = sceneport.convert(str(src), str(tmp_path / "m3"), "mitsuba-3")
    grey = np.asarray(render(out.main_file), np.float64)[..., :3].mean(-1)
    assert float(np.abs(grey - analytic()).max()) > 0.5


def test_rs_pbrt_renders_the_pbrt_v3_box_as_the_analytic_transmittance(tmp_path):
    """The scene means what the tests above assume: rs_pbrt (pbrt-v3
    triangle.cpp turns the face normal toward the shading normal) renders
    the pbrt-v3 file with half the windings turned as the analytic image."""
    from renderers import render_rs_pbrt, require_rs_pbrt
    require_rs_pbrt()
    pos, nrm = box_triangles()
    src = pbrt_scene(tmp_path / "box.pbrt", pos, nrm, half_turned(pos), v3=True)
    img = render_rs_pbrt(src, tmp_path / "rs", integrator="volpath")
    # 8-bit sRGB output: steps of about 0.002 near 0.37
    assert_matches_analytic(img, "rs_pbrt, pbrt-v3 file")


# ---------------------------------------------------------------- Mitsuba 3 -> pbrt -> Mitsuba 3

def mitsuba_box(tmp_path: Path) -> Path:
    """The box in Mitsuba 3: every winding outward (the ink inside, for
    Mitsuba), the vertex normals of every second triangle turned inward."""
    from sceneport.assets.ply import write_ply
    pos, nrm = box_triangles()
    nrm = nrm.copy()
    nrm.reshape(-1, 3, 3)[1::2] *= -1
    write_ply(tmp_path / "box.ply", pos.astype(np.float32), np.arange(len(pos)).reshape(-1, 3),
              normals=nrm.astype(np.float32))
    return mitsuba_scene(tmp_path / "box.xml", "box.ply")


def test_mitsuba3_box_is_read_as_two_shapes_with_the_media_on_mitsubas_sides(tmp_path):
    """The reader splits the mesh: the 6 triangles whose normals agree with
    the winding keep the ink inside; the 6 others (normals inward) are a
    shape of their own with the ink outside, which is the box's interior
    seen from their normals."""
    scene = sceneport.read(mitsuba_box(tmp_path))
    assert len(scene.shapes) == 2
    for shape in scene.shapes:
        mesh = shape.mesh
        p, i, n = np.asarray(mesh.positions), np.asarray(mesh.indices), np.asarray(mesh.normals)
        assert len(i) == 6
        centre = p[i].mean(axis=1)
        normal_outward = np.einsum("ij,ij->i", n[i[:, 0]], centre) > 0
        assert normal_outward.all() or not normal_outward.any()
        ink_behind_normal = shape.media.inside == "ink" and shape.media.outside is None
        ink_in_front = shape.media.outside == "ink" and shape.media.inside is None
        assert ink_behind_normal if normal_outward.all() else ink_in_front, shape.media


def test_mitsuba3_box_round_trips_through_pbrt_v4(tmp_path):
    """Mitsuba 3 -> pbrt-v4 -> Mitsuba 3: the original (the oracle) and the
    round trip both render the analytic transmittance."""
    src = mitsuba_box(tmp_path)
    assert_matches_analytic(render(src), "Mitsuba 3 original")
    v4 = sceneport.convert(str(src), str(tmp_path / "v4"), "pbrt-v4")
    text = Path(v4.main_file).read_text()
    assert text.count('MediumInterface "ink" ""') == 1 and text.count('MediumInterface "" "ink"') == 1, text
    back = sceneport.convert(v4.main_file, str(tmp_path / "m3"), "mitsuba-3")
    assert_matches_analytic(render(back.main_file), "Mitsuba 3 -> pbrt-v4 -> Mitsuba 3")


def test_mitsuba3_box_converted_to_pbrt_v3_renders_in_rs_pbrt(tmp_path):
    """Mitsuba 3 -> pbrt-v3, rendered by rs_pbrt: the analytic image too."""
    from renderers import render_rs_pbrt, require_rs_pbrt
    require_rs_pbrt()
    out = sceneport.convert(str(mitsuba_box(tmp_path)), str(tmp_path / "v3"), "pbrt-v3", renderer="rs_pbrt")
    assert_matches_analytic(render_rs_pbrt(Path(out.main_file), tmp_path / "rs", integrator="volpath"),
                            "Mitsuba 3 -> pbrt-v3, rs_pbrt")


# ---------------------------------------------------------------- one-sided emission of turned triangles

def emitter_grid() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A 2x2-cell quad over [-0.5, 0.5]^2 at z = -1, 8 triangles with their
    own corners, normals +z; every second triangle wound toward -z."""
    pos = []
    for i in range(2):
        for j in range(2):
            x0, y0 = -0.5 + 0.5 * i, -0.5 + 0.5 * j
            c = [(x0, y0), (x0 + 0.5, y0), (x0 + 0.5, y0 + 0.5), (x0, y0 + 0.5)]
            for tri in ((c[0], c[1], c[2]), (c[0], c[2], c[3])):
                pos += [(x, y, -1.0) for x, y in tri]
    pos = np.array(pos)
    return pos, np.tile([0.0, 0.0, 1.0], (len(pos), 1)), half_turned(pos)


def test_turned_triangles_of_a_one_sided_emitter_light_the_same_side(tmp_path, monkeypatch):
    """A one-sided emitter whose normals face a diffuse wall (+z), half its
    triangles wound the other way, with a medium interface (so the writer
    turns them): Mitsuba 3 lights the wall as rs_pbrt does (emission on the
    normals' side: mitsuba3 area.cpp uses the shading normal, which a turn
    leaves alone) and both see the emitter's back black. Written without
    the turn, Mitsuba 3 lights the wall the same: its emitting side does not
    depend on the winding of a mesh with normals."""
    from renderers import render_rs_pbrt, require_rs_pbrt
    require_rs_pbrt()
    pos, nrm, idx = emitter_grid()
    src = tmp_path / "emitter.pbrt"
    src.write_text(
        'LookAt 0 0 -5  0 0 0  0 1 0\nCamera "perspective" "float fov" [30]\n'
        f'Film "rgb" "integer xresolution" [16] "integer yresolution" [16] "string filename" "out.exr"\n'
        'PixelFilter "box"\nSampler "independent" "integer pixelsamples" [64]\n'
        'Integrator "volpath" "integer maxdepth" [2]\nWorldBegin\n'
        'MakeNamedMedium "ink" "string type" "homogeneous" "rgb sigma_a" [1 1 1] "rgb sigma_s" [0 0 0]\n'
        'AttributeBegin\nMaterial "diffuse" "rgb reflectance" [0.8 0.8 0.8]\n'
        'Shape "trianglemesh" "point3 P" [-3 -3 1  3 -3 1  3 3 1  -3 3 1] "integer indices" [0 2 1 0 3 2]\n'
        'AttributeEnd\nAttributeBegin\nMediumInterface "ink" ""\nMaterial "diffuse" "rgb reflectance" [0 0 0]\n'
        'AreaLightSource "diffuse" "rgb L" [4 4 4]\n'
        f'Shape "trianglemesh" "point3 P" [{_floats(pos)}] "normal N" [{_floats(nrm)}] '
        f'"integer indices" [{" ".join(str(int(i)) for i in idx.ravel())}]\nAttributeEnd\n')
    m3 = sceneport.convert(str(src), str(tmp_path / "m3"), "mitsuba-3")
    mitsuba = np.asarray(render_mitsuba(m3.main_file, None, 64, seed=1).image, np.float64)[..., :3].mean(-1)
    v3 = sceneport.convert(str(src), str(tmp_path / "v3"), "pbrt-v3", renderer="rs_pbrt")
    rs = render_rs_pbrt(Path(v3.main_file), tmp_path / "rs").mean(-1)
    emitter = np.zeros((16, 16), bool)  # the emitter's back: |x|, |y| < 0.5 at distance 4, fov 30
    half = 0.5 / 4 / math.tan(math.radians(15)) * 8
    emitter[round(8 - half) + 1:round(8 + half) - 1, round(8 - half) + 1:round(8 + half) - 1] = True
    wall = ~np.zeros((16, 16), bool)
    wall[round(8 - half) - 1:round(8 + half) + 1, round(8 - half) - 1:round(8 + half) + 1] = False
    ratio = float(mitsuba[wall].mean() / rs[wall].mean())
    print(f"wall: Mitsuba 3 {mitsuba[wall].mean():.4f}, rs_pbrt {rs[wall].mean():.4f} (ratio {ratio:.4f}); "
          f"emitter's back: {mitsuba[emitter].max():.4f}, {rs[emitter].max():.4f}")
    assert rs[wall].mean() > 0.05
    assert abs(ratio - 1) < 0.05
    assert mitsuba[emitter].max() < 0.01 and rs[emitter].max() < 0.01
    ply = next(Path(m3.main_file).parent.glob("meshes/*.ply"))
    from sceneport.assets.ply import read_ply
    p, i = (np.asarray(read_ply(ply)[k]) for k in ("positions", "indices"))
    assert len(i) == 8 and (np.cross(p[i[:, 1]] - p[i[:, 0]], p[i[:, 2]] - p[i[:, 0]])[:, 2] > 0).all()  # turned
    from sceneport.formats.mitsuba.write import _Writer
    monkeypatch.setattr(_Writer, "turned_triangles", lambda self, s, m: (None, False))
    unturned = sceneport.convert(str(src), str(tmp_path / "m3-unturned"), "mitsuba-3")
    plain = np.asarray(render_mitsuba(unturned.main_file, None, 64, seed=1).image, np.float64)[..., :3].mean(-1)
    assert abs(plain[wall].mean() / mitsuba[wall].mean() - 1) < 0.03


# ---------------------------------------------------------------- what cannot be exact, and Mitsuba 0.6

def straddling_quad(tmp_path: Path) -> Path:
    """One triangle whose vertex normals lie on both sides of its face."""
    from sceneport.assets.ply import write_ply
    pos = np.array([[-1, -1, 0], [1, -1, 0], [0, 1, 0]], np.float32)
    nrm = np.array([[0, 0, 1], [0, 0, 1], [0, 0, -1]], np.float32)
    write_ply(tmp_path / "tri.ply", pos, np.array([[0, 1, 2]]), normals=nrm)
    return mitsuba_scene(tmp_path / "tri.xml", "tri.ply")


def test_a_triangle_with_normals_on_both_sides_is_reported_both_ways(tmp_path):
    """pbrt's medium side changes inside such a triangle, Mitsuba's does
    not: reading and writing say so."""
    src = straddling_quad(tmp_path)
    scene = sceneport.read(src)
    assert [d for d in scene.diagnostics if d.code == "approximated" and "both sides" in d.message]
    out = sceneport.write(scene, tmp_path / "m3", "mitsuba-3")
    assert [d for d in out.diagnostics if d.code == "approximated" and "both sides" in d.message]


def test_mitsuba06_media_follow_the_vertex_normals(tmp_path):
    """Mitsuba 0.6 turns the geometric normal toward the interpolated one
    (0.6 include/mitsuba/render/skdtree.h), as pbrt does: a mirrored 0.6
    mesh with normals keeps its media where they are written, and the 0.6
    writer turns nothing (its file is the source copied)."""
    from sceneport.assets.ply import write_ply
    pos, nrm = box_triangles()
    write_ply(tmp_path / "box.ply", pos.astype(np.float32), np.arange(len(pos)).reshape(-1, 3),
              normals=nrm.astype(np.float32))
    src = tmp_path / "box06.xml"
    src.write_text('<scene version="0.6.0"><medium type="homogeneous" id="ink"><spectrum name="sigmaA" value="0.5"/>'
                   '<spectrum name="sigmaS" value="0"/></medium><shape type="ply">'
                   '<string name="filename" value="box.ply"/><transform name="toWorld"><scale x="-1"/></transform>'
                   '<ref name="interior" id="ink"/></shape></scene>')
    scene = sceneport.read(src)
    assert len(scene.shapes) == 1 and scene.shapes[0].media.inside == "ink" and scene.shapes[0].media.outside is None
    out = sceneport.write(scene, tmp_path / "m06", "mitsuba-0.6")
    root = ET.parse(out.main_file).getroot()
    assert [r.get("name") for r in root.iter("ref") if r.get("name") in ("interior", "exterior")] == ["interior"]
    written = Path(out.main_file).parent / root.find(".//shape/string[@name='filename']").get("value")
    assert written.read_bytes() == (tmp_path / "box.ply").read_bytes()
