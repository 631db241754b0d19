"""Mitsuba meshes: flat stays flat, smooth stays smooth, media keep their sides.

- A `.serialized` file's own face-normals flag, and vertex colours the
  canonical mesh cannot hold (reported, not lost silently).
- Normal-less Mitsuba meshes are smooth in Mitsuba (it computes
  angle-weighted normals); the reader stores those normals (oracle: Mitsuba
  3's own vertex_normals_buffer), and a flat mesh (the model's normals None)
  is written with face_normals so that Mitsuba 3 renders it flat (oracle:
  rs_pbrt's render of the same pbrt scene).
- Media sides of mirrored and flipped shapes as Mitsuba 3 renders them.
"""

from __future__ import annotations

import numpy as np
import pytest

import sceneport
from sceneport.assets.serialized import write_serialized

mi = pytest.importorskip("mitsuba", reason="Mitsuba 3 not installed: pip install mitsuba")
mi.set_variant("scalar_rgb")

POS = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], np.float32)
IDX = np.array([[0, 1, 2], [0, 2, 3]], np.uint32)
NRM = np.array([[0, 0, 1], [0, 0.6, 0.8], [0, 0, 1], [0.6, 0, 0.8]], np.float32)
COL = np.array([[1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 1]], np.float32)


def scene_xml(tmp_path, shape: str):
    p = tmp_path / "scene.xml"
    p.write_text('<scene version="3.0.0"><integrator type="path"/><sensor type="perspective">'
                 '<film type="hdrfilm"><integer name="width" value="4"/><integer name="height" value="4"/>'
                 f'</film></sensor>{shape}</scene>\n')
    return p


def serialized(tmp_path, **extra):
    path = tmp_path / "quad.serialized"
    write_serialized(path, [dict(positions=POS, indices=IDX, normals=NRM, **extra)])
    return path


@pytest.mark.parametrize("xml_param", [None, "true", "false"])
def test_serialized_face_normals_flag_is_honoured_like_mitsuba3(tmp_path, xml_param):
    serialized(tmp_path, face_normals=True)
    param = "" if xml_param is None else f'<boolean name="face_normals" value="{xml_param}"/>'
    src = scene_xml(tmp_path, f'<shape type="serialized"><string name="filename" value="quad.serialized"/>'
                    f'{param}</shape>')
    # mitsuba3 master src/shapes/serialized.cpp: "The stored FaceNormals flag
    # applies when the scene description leaves the property unset". The
    # installed 3.9.1 ignores the flag (measured), so the expectation is the
    # source's rule, and the converted scene must say it explicitly.
    mitsuba_smooth = xml_param == "false"
    if xml_param is not None:  # where both versions agree, Mitsuba 3.9.1 is the oracle
        assert mi.load_file(str(src)).shapes()[0].has_vertex_normals() == mitsuba_smooth
    scene = sceneport.read(src)
    ours_smooth = scene.shapes[0].mesh.normals is not None
    assert ours_smooth == mitsuba_smooth
    if mitsuba_smooth:  # the flat case: test_flat_mesh_stays_flat_in_mitsuba3
        out = sceneport.write(scene, tmp_path / "out", "mitsuba-3")
        assert mi.load_file(str(out.main_file)).shapes()[0].has_vertex_normals()


BENT = np.array([[0, 0, 0], [1, 0, 0.3], [1, 1, 0], [0, 1, 0.3]], np.float32)  # not planar: no rectangle


@pytest.mark.parametrize("source", ["serialized-flagged", "pbrt-v4"])
def test_flat_mesh_stays_flat_in_mitsuba3(tmp_path, source):
    """A flat mesh (the model's normals None: a .serialized file flagged
    FaceNormals, or a pbrt-v4 trianglemesh without N) is flat in Mitsuba 3:
    the written shape has no vertex normals for Mitsuba to smooth."""
    if source == "pbrt-v4":
        src = tmp_path / "scene.pbrt"
        src.write_text('Film "rgb" "integer xresolution" 4 "integer yresolution" 4\nCamera "perspective"\n'
                       'WorldBegin\nShape "trianglemesh" "integer indices" [0 1 2 0 2 3] "point3 P" ['
                       + " ".join(f"{v:g}" for v in BENT.ravel()) + "]\n")
    else:
        path = tmp_path / "quad.serialized"
        write_serialized(path, [dict(positions=BENT, indices=IDX, normals=NRM, face_normals=True)])
        src = scene_xml(tmp_path, '<shape type="serialized"><string name="filename" value="quad.serialized"/>'
                        '</shape>')
    scene = sceneport.read(src)
    assert scene.shapes[0].mesh.normals is None
    out = sceneport.write(scene, tmp_path / "out", "mitsuba-3")
    shape = mi.load_file(str(out.main_file)).shapes()[0]
    assert shape.face_count() == 2 and not shape.has_vertex_normals()


# ---------------------------------------------------------------- smooth normals Mitsuba computes

def bumpy_grid(n=9):
    """A wavy (n x n)-vertex grid: smooth normals differ from face normals."""
    x, y = np.meshgrid(np.linspace(-1, 1, n), np.linspace(-1, 1, n))
    z = 0.3 * np.sin(3 * x) * np.cos(2 * y) + 0.05 * np.cos(7 * x * y)
    pos = np.column_stack([x.ravel(), y.ravel(), z.ravel()])
    i, j = np.meshgrid(np.arange(n - 1), np.arange(n - 1), indexing="ij")
    a = (i * n + j).ravel()  # each quad (a, a+1, a+n+1, a+n) as two triangles
    idx = np.stack([np.stack([a, a + 1, a + n + 1], 1), np.stack([a, a + n + 1, a + n], 1)], 1).reshape(-1, 3)
    return pos.astype(np.float32), idx


def mesh_file(tmp_path, kind, pos, idx) -> str:
    if kind == "ply":
        from sceneport.assets.ply import write_ply
        write_ply(tmp_path / "grid.ply", pos, idx)
    elif kind == "obj":  # positions only, listed in reverse so that Mitsuba's first-use order differs
        order = np.arange(len(pos))[::-1]
        where = np.argsort(order)
        (tmp_path / "grid.obj").write_text("".join(f"v {x:.7g} {y:.7g} {z:.7g}\n" for x, y, z in pos[order])
                                           + "".join(f"f {a + 1} {b + 1} {c + 1}\n" for a, b, c in where[idx]))
    else:
        write_serialized(tmp_path / "grid.serialized", [dict(positions=pos, indices=idx)])
    return f"grid.{kind}"


def world_normals(shape, positions=None):
    """(world positions, unit world normals) of a canonical mesh shape."""
    m = np.asarray(shape.transform, dtype=np.float64)
    p = shape.mesh.positions @ m[:3, :3].T + m[:3, 3]
    n = np.asarray(shape.mesh.normals, dtype=np.float64) @ np.linalg.inv(m[:3, :3])  # normals: inverse transpose
    return p, n / np.linalg.norm(n, axis=1)[:, None]


def by_position(p, values):
    """`values` ordered by the lexicographic order of positions `p`."""
    order = np.lexsort(np.round(p, 4).T[::-1])
    return values[order]


TO_WORLD = np.array([[1.5, 0.4, 0, 0.2], [0, 0.6, 0.3, 0], [0.2, 0, -2.0, 1.0], [0, 0, 0, 1]])  # skewed, mirroring


@pytest.mark.parametrize("kind", ["ply", "obj", "serialized"])
@pytest.mark.parametrize("to_world", ["identity", "skewed-mirror"])
def test_smooth_mitsuba_mesh_keeps_mitsubas_normals_in_pbrt_v4(tmp_path, kind, to_world):
    """A normal-less Mitsuba mesh is smooth in Mitsuba 3 (it computes
    angle-weighted vertex normals on the world-space vertices); converted to
    pbrt-v4 and read back, it has those normals, within 1e-5 of Mitsuba's
    own vertex_normals_buffer (the oracle), under a non-uniform, mirroring
    to_world too."""
    pos, idx = bumpy_grid()
    name = mesh_file(tmp_path, kind, pos, idx)
    m = np.eye(4) if to_world == "identity" else TO_WORLD
    matrix = " ".join(f"{v:g}" for v in m.ravel())
    src = scene_xml(tmp_path, f'<shape type="{kind}"><string name="filename" value="{name}"/>'
                    f'<transform name="to_world"><matrix value="{matrix}"/></transform></shape>')
    oracle = mi.load_file(str(src)).shapes()[0]
    ref_p = np.array(oracle.vertex_positions_buffer()).reshape(-1, 3)
    ref_n = np.array(oracle.vertex_normals_buffer()).reshape(-1, 3)
    v4 = sceneport.write(sceneport.read(src), tmp_path / "v4", "pbrt-v4")
    back = sceneport.read(v4.main_file)
    p, n = world_normals(back.shapes[0])
    assert len(p) == len(ref_p)
    assert np.abs(by_position(p, p) - by_position(ref_p, ref_p)).max() < 1e-4
    assert np.abs(by_position(p, n) - by_position(ref_p, ref_n)).max() < 1e-5


def test_face_normals_mesh_stays_flat_in_pbrt(tmp_path):
    pos, idx = bumpy_grid(4)
    name = mesh_file(tmp_path, "ply", pos, idx)
    src = scene_xml(tmp_path, f'<shape type="ply"><string name="filename" value="{name}"/>'
                    '<boolean name="face_normals" value="true"/></shape>')
    assert sceneport.read(src).shapes[0].mesh.normals is None


def test_obj_with_normals_on_some_faces_says_so(tmp_path):
    """Mitsuba 3 leaves the normals of vertices without `vn` unset when a
    file has some (obj.cpp computes none then): the reader computes all of
    them smooth and says so."""
    (tmp_path / "part.obj").write_text("v 0 0 0\nv 1 0 0\nv 1 1 0.3\nv 0 1 0\nvn 0 0 1\n"
                                       "f 1//1 2//1 3//1\nf 1 3 4\n")
    src = scene_xml(tmp_path, '<shape type="obj"><string name="filename" value="part.obj"/></shape>')
    result = sceneport.convert(str(src), str(tmp_path / "out"), "pbrt-v4")
    assert any(d.code == "approximated" and "only some faces have normals" in d.message
               for d in result.diagnostics), [str(d) for d in result.diagnostics]


def test_normals_of_a_big_mesh_are_fast():
    """The helper is vectorised: 300k triangles well under the time a
    Python loop over them takes (tens of seconds); measured here: about
    0.3 s, and 10M triangles in about 6.5 s (see assets/normals.py)."""
    import time
    from sceneport.assets.normals import angle_weighted_normals
    pos, idx = bumpy_grid(388)  # 299,538 triangles
    t0 = time.perf_counter()
    n = angle_weighted_normals(pos, idx)
    seconds = time.perf_counter() - t0
    print(f"{len(idx)} triangles: {seconds:.2f} s")
    assert n.shape == pos.shape and np.allclose(np.linalg.norm(n, axis=1), 1.0)
    assert seconds < 10.0


def _dropped(result):
    return [d for d in result.diagnostics if d.code == "dropped" and "colour" in d.message]


def test_serialized_vertex_colours_are_reported(tmp_path):
    serialized(tmp_path, colors=COL)
    src = scene_xml(tmp_path, '<shape type="serialized"><string name="filename" value="quad.serialized"/></shape>')
    result = sceneport.convert(str(src), str(tmp_path / "out"), "pbrt-v4")  # pbrt: the mesh is converted
    lost = _dropped(result)
    assert len(lost) == 1 and "quad.serialized" in lost[0].message and lost[0].loc is not None


def test_ply_vertex_colours_are_reported(tmp_path):
    rows = "\n".join(f"{x} {y} {z} {int(r * 255)} {int(g * 255)} {int(b * 255)}"
                     for (x, y, z), (r, g, b) in zip(POS, COL))
    (tmp_path / "quad.ply").write_text(
        "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n"
        "property uchar red\nproperty uchar green\nproperty uchar blue\nelement face 2\n"
        f"property list uchar int vertex_indices\nend_header\n{rows}\n3 0 1 2\n3 0 2 3\n")
    src = scene_xml(tmp_path, '<shape type="ply"><string name="filename" value="quad.ply"/></shape>')
    result = sceneport.convert(str(src), str(tmp_path / "out"), "pbrt-v4")
    lost = _dropped(result)
    assert len(lost) == 1 and "vertex.red" in lost[0].message, [str(d) for d in result.diagnostics]


def test_obj_vertex_colours_are_reported(tmp_path):
    rows = "\n".join(f"v {x} {y} {z} {r} {g} {b}" for (x, y, z), (r, g, b) in zip(POS, COL))
    (tmp_path / "quad.obj").write_text(f"{rows}\nf 1 2 3\nf 1 3 4\n")
    src = scene_xml(tmp_path, '<shape type="obj"><string name="filename" value="quad.obj"/></shape>')
    result = sceneport.convert(str(src), str(tmp_path / "out"), "pbrt-v4")
    assert len(_dropped(result)) == 1, [str(d) for d in result.diagnostics]


def test_a_mesh_without_colours_reports_nothing(tmp_path):
    serialized(tmp_path)
    src = scene_xml(tmp_path, '<shape type="serialized"><string name="filename" value="quad.serialized"/></shape>')
    assert _dropped(sceneport.convert(str(src), str(tmp_path / "out"), "pbrt-v4")) == []


# ---------------------------------------------------------------- media sides

INK = ('<medium type="homogeneous" id="ink"><float name="sigma_t" value="0.5"/><rgb name="albedo" value="0"/>'
       '</medium>')


def grid_quad(normals: bool):
    """A planar 3x3-vertex grid over [-1,1]^2 in z = 0, wound about +z
    (no exact rectangle: 9 vertices)."""
    x, y = np.meshgrid(np.linspace(-1, 1, 3), np.linspace(-1, 1, 3))
    pos = np.column_stack([x.ravel(), y.ravel(), np.zeros(9)]).astype(np.float32)
    idx = np.array([t for i in range(2) for j in range(2)
                    for t in ((3 * i + j, 3 * i + j + 1, 3 * i + j + 4), (3 * i + j, 3 * i + j + 4, 3 * i + j + 3))])
    return pos, idx, (np.tile([0, 0, 1.0], (9, 1)).astype(np.float32) if normals else None)


def centre_is_dark(path) -> bool:
    """Whether the rays through the image centre end in the ink, which
    extends to infinity beyond the shape: black. A ray through the ink
    inside a cube (1.6 long, sigma_t 0.5) keeps e^-0.8 = 0.45 of the light."""
    from sceneport.verify.mitsuba import render_mitsuba
    img = render_mitsuba(path, None, 4, seed=1).image
    centre = img[3:5, 3:5].mean()
    assert centre < 0.05 or centre > 0.3, centre
    return centre < 0.05


@pytest.mark.parametrize("kind", ["rectangle", "cube", "ply-computed", "ply-given", "ply-face-normals"])
@pytest.mark.parametrize("mirrored", [False, True])
@pytest.mark.parametrize("flip", [False, True])
def test_media_of_a_mirrored_shape_are_read_on_mitsubas_sides(tmp_path, kind, mirrored, flip):
    """A null shape with an absorbing interior, seen from -z against a white
    environment: Mitsuba 3 renders the original (the oracle: black exactly
    where its rays end in the ink beyond the shape). In the model the ink
    must be on the side Mitsuba put it: behind a planar shape exactly when
    the canonical normal faces the camera and the ink is inside, or faces
    away and the ink is outside; around a cube when its normals face
    inward and the ink is inside, or outward and the ink is outside."""
    from sceneport.assets.ply import write_ply
    mirror = "<scale z=\"-1\"/>" if mirrored else ""
    extra = ""
    if kind.startswith("ply"):
        pos, idx, nrm = grid_quad(kind == "ply-given")
        write_ply(tmp_path / "grid.ply", pos, idx, normals=nrm)
        extra = '<string name="filename" value="grid.ply"/>' + (
            '<boolean name="face_normals" value="true"/>' if kind == "ply-face-normals" else "")
    flip_xml = '<boolean name="flip_normals" value="true"/>' if flip else ""
    plugin = "ply" if kind.startswith("ply") else kind
    src = tmp_path / "scene.xml"
    src.write_text(f'<scene version="3.0.0"><integrator type="volpath"/>'
                   '<sensor type="perspective"><float name="fov" value="40"/><transform name="to_world">'
                   '<lookat origin="0, 0, -4" target="0, 0, 0" up="0, 1, 0"/></transform>'
                   '<film type="hdrfilm"><integer name="width" value="8"/><integer name="height" value="8"/></film>'
                   f'</sensor><emitter type="constant"/>{INK}<shape type="{plugin}">{extra}{flip_xml}'
                   f'<transform name="to_world"><scale value="0.8"/>{mirror}</transform><bsdf type="null"/>'
                   '<ref name="interior" id="ink"/></shape></scene>\n')
    dark = centre_is_dark(src)
    shape = sceneport.read(src).shapes[0]
    ink_inside = shape.media.inside is not None
    assert (shape.media.inside or shape.media.outside) and not (shape.media.inside and shape.media.outside)
    if kind == "cube":
        outward = not shape.reverse_orientation
        assert dark == (ink_inside != outward)
        return
    m = np.asarray(shape.transform)
    if kind == "rectangle" or shape.mesh.normals is None:
        normal = np.linalg.inv(m[:3, :3]).T @ [0, 0, 1]  # the object's +z side (the grid's winding too)
    else:
        normal = np.linalg.inv(m[:3, :3]).T @ shape.mesh.normals[4]
    if shape.reverse_orientation:
        normal = -normal
    faces_camera = normal[2] < 0
    assert dark == (faces_camera == ink_inside)


# ---------------------------------------------------------------- flat meshes render flat

def low_poly_sphere(rings=5, segments=8):
    """A UV sphere of radius 1 with few facets, wound outward."""
    pos = [(0.0, 0.0, 1.0)]
    for i in range(1, rings):
        t = np.pi * i / rings
        pos += [(np.sin(t) * np.cos(2 * np.pi * j / segments), np.sin(t) * np.sin(2 * np.pi * j / segments), np.cos(t))
                for j in range(segments)]
    pos.append((0.0, 0.0, -1.0))
    ring = lambda i, j: 1 + (i - 1) * segments + j % segments  # noqa: E731
    idx = [(0, ring(1, j), ring(1, j + 1)) for j in range(segments)]
    for i in range(1, rings - 1):
        for j in range(segments):
            idx += [(ring(i, j), ring(i + 1, j), ring(i + 1, j + 1)), (ring(i, j), ring(i + 1, j + 1), ring(i, j + 1))]
    last = len(pos) - 1
    idx += [(ring(rings - 1, j), last, ring(rings - 1, j + 1)) for j in range(segments)]
    return np.array(pos), np.array(idx)


def test_flat_low_poly_sphere_from_pbrt_v4_shows_its_facets_in_mitsuba3(tmp_path):
    """A pbrt-v4 trianglemesh without normals is flat-shaded in pbrt. Converted
    to Mitsuba 3 it must render like rs_pbrt renders the same scene as
    pbrt-v3 (facets), much closer than the smooth render Mitsuba would make
    of it without face_normals."""
    from renderers import mean_abs_diff, render_rs_pbrt, require_rs_pbrt
    from sceneport.verify.mitsuba import render_mitsuba
    require_rs_pbrt()
    pos, idx = low_poly_sphere()
    src = tmp_path / "sphere.pbrt"
    src.write_text(
        'LookAt 0 -4 1.5  0 0 0  0 0 1\nCamera "perspective" "float fov" 35\n'
        'Film "rgb" "integer xresolution" 32 "integer yresolution" 32\nSampler "halton" "integer pixelsamples" 16\n'
        'Integrator "path" "integer maxdepth" 2\nPixelFilter "box" "float xradius" 0.5 "float yradius" 0.5\n'
        'WorldBegin\nLightSource "distant" "point3 from" [1 -1 1.5] "point3 to" [0 0 0] "rgb L" [2 2 2]\n'
        'Material "diffuse" "rgb reflectance" [0.6 0.6 0.6]\n'
        'Shape "trianglemesh" "integer indices" [' + " ".join(map(str, idx.ravel())) + '] "point3 P" ['
        + " ".join(f"{v:.6f}" for v in pos.ravel()) + "]\n")
    scene = sceneport.read(src)
    assert scene.shapes[0].mesh.normals is None
    v3 = sceneport.write(scene, tmp_path / "v3", "pbrt-v3", renderer="rs_pbrt")
    reference = render_rs_pbrt(v3.main_file, tmp_path / "rs")
    m3 = sceneport.write(scene, tmp_path / "m3", "mitsuba-3")
    text = open(m3.main_file).read()
    assert text.count('name="face_normals" value="true"') == 1
    smooth_file = tmp_path / "m3" / "smooth.xml"
    smooth_file.write_text(text.replace('<boolean name="face_normals" value="true"/>', ""))
    clip = lambda a: np.clip(a, 0, 1)  # noqa: E731  rs_pbrt's PNG is clamped
    flat = clip(render_mitsuba(m3.main_file, None, 16, seed=1).image)
    flat2 = clip(render_mitsuba(m3.main_file, None, 16, seed=2).image)
    smooth = clip(render_mitsuba(smooth_file, None, 16, seed=1).image)
    floor = mean_abs_diff(flat, flat2)
    err_flat, err_smooth = mean_abs_diff(flat, reference), mean_abs_diff(smooth, reference)
    print(f"flat vs rs_pbrt {err_flat:.4f}, smooth vs rs_pbrt {err_smooth:.4f}, seed-to-seed {floor:.4f}")
    assert reference.mean() > 0.05
    assert err_flat < 0.5 * err_smooth
    assert err_flat <= 2 * floor + 5e-3  # rs_pbrt's 8-bit output and its own sampler
