"""Grid (heterogeneous) media through every format: Mitsuba .vol files,
pbrt-v3 heterogeneous / pbrt-v4 uniformgrid, Mitsuba gridvolume, LuxCore
heterogeneous volumes with a densitygrid texture, and a rendering of one
grid in rs_pbrt, Mitsuba 3 and LuxCore."""

from __future__ import annotations

import os
import struct

import numpy as np
import pytest

import sceneport
from sceneport.assets.volgrid import read_vol, write_vol
from sceneport.diagnostics import SceneError
from sceneport.scene import media as MD

# --------------------------------------------------------------- fixtures


def _grid(nx=5, ny=4, nz=3, seed=7) -> np.ndarray:
    """A non-uniform (nz, ny, nx) grid whose axes have different sizes, so
    that a transposed or reversed axis cannot go unnoticed."""
    rng = np.random.default_rng(seed)
    return rng.uniform(0.0, 3.0, size=(nz, ny, nx)).astype(np.float32)


def _numbers(a) -> str:
    return " ".join(f"{float(v):.9g}" for v in np.ravel(a))


def _pbrt_v4_grid_scene(density: np.ndarray, p0=(-1, 0, 0.5), p1=(1, 2, 1.5)) -> str:
    nz, ny, nx = density.shape
    return f"""LookAt 0 -6 1  0 0 1  0 0 1
Camera "perspective" "float fov" [ 40 ]
Film "rgb" "integer xresolution" [ 16 ] "integer yresolution" [ 16 ] "string filename" "o.exr"
Integrator "volpath" "integer maxdepth" [ 4 ]
WorldBegin
AttributeBegin
Translate 0.25 -0.5 0.1
Rotate 30 0 0 1
Scale 1 2 0.5
MakeNamedMedium "smoke" "string type" "uniformgrid"
  "rgb sigma_a" [ 0.2 0.2 0.2 ] "rgb sigma_s" [ 0.6 0.6 0.6 ] "float scale" [ 2 ]
  "integer nx" [ {nx} ] "integer ny" [ {ny} ] "integer nz" [ {nz} ]
  "point3 p0" [ {_numbers(p0)} ] "point3 p1" [ {_numbers(p1)} ]
  "float density" [ {_numbers(density)} ]
AttributeEnd
AttributeBegin
LightSource "point" "rgb I" [ 5 5 5 ] "point3 from" [ 0 0 4 ]
AttributeEnd
AttributeBegin
MediumInterface "smoke" ""
Material "interface"
Shape "sphere" "float radius" [ 3 ]
AttributeEnd
"""


def _grey(v) -> float:
    return float(v.r) if hasattr(v, "r") else float(v)


def _extinction(m: MD.GridMedium) -> np.ndarray:
    """sigma_t times density: what a renderer integrates (grey media here)."""
    return np.asarray(m.density, dtype=np.float64) * m.scale * (_grey(m.sigma_a) + _grey(m.sigma_s))


def _albedo(m: MD.GridMedium) -> float:
    return _grey(m.sigma_s) / (_grey(m.sigma_a) + _grey(m.sigma_s))


def _grid_to_world(m: MD.GridMedium) -> np.ndarray:
    """The affine map from the grid's unit cube (cell-centred samples at
    (i + 0.5) / n) to world space: what places every voxel."""
    box = np.diag([*(np.asarray(m.p1, float) - np.asarray(m.p0, float)), 1.0])
    box[:3, 3] = m.p0
    return np.asarray(m.transform, dtype=np.float64) @ box


# --------------------------------------------------------------- .vol files


def test_vol_write_read_round_trip_is_exact(tmp_path):
    one = _grid()
    three = np.stack([one, one * 2, one + 1], axis=-1)
    for data, name in ((one, "one.vol"), (three, "three.vol")):
        path = str(tmp_path / name)
        write_vol(path, data, (-1, 0, 2), (1, 3, 5))
        got = read_vol(path)
        expect = data if data.ndim == 4 else data[..., None]
        assert got.data.shape == expect.shape
        assert np.array_equal(np.asarray(got.data), expect)
        assert (got.bbox_min, got.bbox_max) == ((-1, 0, 2), (1, 3, 5))


def test_mitsuba_and_we_read_each_others_vol_files(tmp_path):
    """Mitsuba 3's own VolumeGrid loader sees our file's values at the same
    (z, y, x) index and the same size, and we read a 3-channel file Mitsuba
    wrote: the layout is Mitsuba's, not ours."""
    mi = pytest.importorskip("mitsuba")
    mi.set_variant("scalar_rgb")
    data = _grid()
    path = str(tmp_path / "g.vol")
    write_vol(path, data)
    grid = mi.VolumeGrid(path)
    assert list(grid.size()) == [5, 4, 3]  # x, y, z
    assert np.array_equal(np.array(grid), data)
    rgb = np.stack([data, data * 2, data + 1], axis=-1)
    mi.VolumeGrid(rgb).write(str(tmp_path / "rgb.vol"))
    assert np.array_equal(np.asarray(read_vol(str(tmp_path / "rgb.vol")).data), rgb)


def test_vol_bad_input_is_a_scene_error_naming_the_file(tmp_path):
    bad = tmp_path / "bad.vol"
    bad.write_bytes(b"XYZ\x03" + bytes(44))
    with pytest.raises(SceneError, match="VOL"):
        read_vol(str(bad))
    short = tmp_path / "short.vol"
    header = b"VOL\x03" + struct.pack("<iiiii", 1, 4, 4, 4, 1) + struct.pack("<6f", 0, 0, 0, 1, 1, 1)
    short.write_bytes(header + bytes(16))
    with pytest.raises(SceneError, match="truncated") as e:
        read_vol(str(short))
    assert str(short) in str(e.value)


# --------------------------------------------------------------- Mitsuba


def _mitsuba3_scene(vol_line: str, albedo: str = '<float name="albedo" value="0.8"/>') -> str:
    return f"""<scene version="3.0.0">
    <integrator type="volpath"/>
    <medium type="heterogeneous" id="smoke">
        <volume type="gridvolume" name="sigma_t">
            <string name="filename" value="g.vol"/>
            {vol_line}
        </volume>
        {albedo}
        <float name="scale" value="3"/>
    </medium>
    <shape type="cube">
        <ref name="interior" id="smoke"/>
        <bsdf type="null"/>
    </shape>
</scene>
"""


def test_mitsuba3_gridvolume_box_follows_use_grid_bbox(tmp_path):
    """mitsuba3 src/volumes/grid.cpp: the grid fills the unit cube of
    to_world, or the file's bbox with use_grid_bbox."""
    data = _grid()
    write_vol(str(tmp_path / "g.vol"), data, (-2, -1, 0), (2, 1, 4))
    (tmp_path / "unit.xml").write_text(_mitsuba3_scene(
        '<transform name="to_world"><translate x="1" y="2" z="3"/></transform>'))
    (tmp_path / "bbox.xml").write_text(_mitsuba3_scene('<boolean name="use_grid_bbox" value="true"/>'))
    unit = sceneport.read(tmp_path / "unit.xml").media["smoke"]
    bbox = sceneport.read(tmp_path / "bbox.xml").media["smoke"]
    assert isinstance(unit, MD.GridMedium) and np.array_equal(unit.density, data)
    assert unit.p0 == (0, 0, 0) and unit.p1 == (1, 1, 1)
    assert np.allclose(unit.transform[:3, 3], (1, 2, 3))
    assert bbox.p0 == (-2, -1, 0) and bbox.p1 == (2, 1, 4)
    assert np.allclose(_extinction(unit), data * 3.0, rtol=1e-6)
    assert _albedo(unit) == pytest.approx(0.8)


def test_mitsuba3_albedo_grid_is_read_as_its_mean_and_said(tmp_path):
    data = _grid()
    write_vol(str(tmp_path / "g.vol"), data)
    albedo = np.full((2, 2, 2, 3), (0.2, 0.4, 0.6), dtype=np.float32)
    albedo[0] = (0.4, 0.6, 0.8)
    write_vol(str(tmp_path / "a.vol"), albedo)
    (tmp_path / "s.xml").write_text(_mitsuba3_scene(
        "", '<volume type="gridvolume" name="albedo"><string name="filename" value="a.vol"/></volume>'))
    scene = sceneport.read(tmp_path / "s.xml")
    m = scene.media["smoke"]
    st = m.sigma_a.r + m.sigma_s.r
    assert [c / st for c in m.sigma_s.as_tuple()] == pytest.approx([0.3, 0.5, 0.7], rel=1e-5)
    assert any(d.code == "approximated" and "albedo grid" in d.message for d in scene.diagnostics)


def test_mitsuba06_grid_samples_sit_on_the_box_corners(tmp_path):
    """0.6 src/volume/gridvolume.cpp: sample i at min + i (max - min) / (res - 1)
    (corner-centred); canonical grids are cell-centred, so the canonical box
    is half a cell larger; and the `min`/`max` properties replace the file's bbox."""
    data = _grid()
    write_vol(str(tmp_path / "g.vol"), data, (0, 0, 0), (4, 3, 2))
    text = """<scene version="0.6.0">
    <medium type="heterogeneous" id="smoke">
        <volume type="gridvolume" name="density"><string name="filename" value="g.vol"/>{extra}</volume>
        <volume type="constvolume" name="albedo"><spectrum name="value" value="0.5"/></volume>
    </medium>
</scene>
"""
    (tmp_path / "a.xml").write_text(text.format(extra=""))
    (tmp_path / "b.xml").write_text(text.format(extra='<point name="min" x="0" y="0" z="0"/>'
                                                     '<point name="max" x="8" y="6" z="4"/>'))
    a = sceneport.read(tmp_path / "a.xml").media["smoke"]
    b = sceneport.read(tmp_path / "b.xml").media["smoke"]
    # cells: x 4/(5-1) = 1, y 3/(4-1) = 1, z 2/(3-1) = 1
    assert np.allclose(a.p0, (-0.5, -0.5, -0.5)) and np.allclose(a.p1, (4.5, 3.5, 2.5))
    assert np.allclose(b.p0, (-1, -1, -1)) and np.allclose(b.p1, (9, 7, 5))


def test_mitsuba06_grid_to_mitsuba3_keeps_the_field(tmp_path):
    """A 0.6 density grid (0.6 src/volume/gridvolume.cpp lookupFloat:
    trilinear over samples at min + i (max - min) / (res - 1)) written for
    Mitsuba 3 and read back: the same density at every point of the data box."""
    data = _grid()
    write_vol(str(tmp_path / "g.vol"), data, (0, 0, 0), (4, 3, 2))
    (tmp_path / "s.xml").write_text("""<scene version="0.6.0">
    <medium type="heterogeneous" id="smoke">
        <volume type="gridvolume" name="density"><string name="filename" value="g.vol"/></volume>
        <volume type="constvolume" name="albedo"><spectrum name="value" value="0.5"/></volume>
        <float name="scale" value="3"/>
    </medium>
</scene>
""")
    out = sceneport.write(sceneport.read(tmp_path / "s.xml"), tmp_path / "m3", "mitsuba-3")
    back = sceneport.read(out.main_file).media["smoke"]
    rng = np.random.default_rng(5)
    points = rng.uniform((0, 0, 0), (4, 3, 2), size=(300, 3))
    # corner-sampled lookup of the 0.6 grid, cell (1, 1, 1) in world units here
    lo = np.minimum(np.floor(points).astype(int), np.array([4, 3, 2]) - 1)
    f = points - lo
    expect = np.zeros(len(points))
    for corner in range(8):
        pick = [(corner >> k) & 1 for k in range(3)]
        w = np.prod([np.where(pick[k], f[:, k], 1 - f[:, k]) for k in range(3)], axis=0)
        expect += w * data[lo[:, 2] + pick[2], lo[:, 1] + pick[1], lo[:, 0] + pick[0]]
    world = np.column_stack([points, np.ones(len(points))])
    assert np.allclose(_field(back, world), expect * 3.0, rtol=1e-5, atol=1e-5)


@pytest.mark.parametrize("via", ["mitsuba-3", "mitsuba-0.6"])
def test_pbrt_v4_grid_through_mitsuba_and_back(via, tmp_path):
    """pbrt-v4 uniformgrid -> Mitsuba (heterogeneous + .vol) -> pbrt-v4: the
    extinction of every voxel equal to float32 precision, the albedo equal,
    every voxel in the same place."""
    data = _grid()
    (tmp_path / "g.pbrt").write_text(_pbrt_v4_grid_scene(data))
    src = sceneport.read(tmp_path / "g.pbrt")
    res = sceneport.write(src, tmp_path / "mi", via)
    assert os.path.exists(tmp_path / "mi" / "volumes" / "smoke.vol")
    mid = sceneport.read(res.main_file)
    back_file = sceneport.write(mid, tmp_path / "back", "pbrt-v4").main_file
    back = sceneport.read(back_file).media["smoke"]
    a = src.media["smoke"]
    assert isinstance(back, MD.GridMedium)
    assert _albedo(back) == pytest.approx(_albedo(a), rel=1e-6)
    if via == "mitsuba-3":
        assert back.density.shape == data.shape
        assert np.allclose(_extinction(back), _extinction(a), rtol=2e-6, atol=1e-6)
        assert np.allclose(_grid_to_world(back), _grid_to_world(a), atol=1e-6)
    else:
        # 0.6 samples sit on the box's corners: the writer pads the grid by one
        # cell of border values, so compare the field itself inside the box
        rng = np.random.default_rng(3)
        unit = np.column_stack([rng.uniform(0, 1, (500, 3)), np.ones(500)])
        world = unit @ _grid_to_world(a).T
        assert np.allclose(_field(back, world), _field(a, world), rtol=1e-5, atol=1e-5)


def _field(m: MD.GridMedium, world: np.ndarray) -> np.ndarray:
    """The extinction at world points (n, 4): cell-centred trilinear lookup,
    clamped at the border (mitsuba3 src/volumes/grid.cpp)."""
    ext = _extinction(m)
    n = np.array(ext.shape[::-1], dtype=np.float64)
    u = (world @ np.linalg.inv(_grid_to_world(m)).T)[:, :3] * n - 0.5
    lo = np.clip(np.floor(u), 0, n - 1).astype(int)
    hi = np.minimum(lo + 1, n - 1).astype(int)
    f = np.clip(u - lo, 0, 1)
    out = np.zeros(len(u))
    for corner in range(8):
        pick = [(corner >> k) & 1 for k in range(3)]
        idx = [np.where(pick[k], hi[:, k], lo[:, k]) for k in range(3)]
        w = np.prod([np.where(pick[k], f[:, k], 1 - f[:, k]) for k in range(3)], axis=0)
        out += w * ext[idx[2], idx[1], idx[0]]
    return out


def test_mitsuba3_loads_and_renders_the_written_grid(tmp_path):
    """The written heterogeneous medium is one Mitsuba 3 accepts (strict about
    unused properties) and renders."""
    pytest.importorskip("mitsuba")
    from sceneport.verify.mitsuba import render_mitsuba
    (tmp_path / "g.pbrt").write_text(_pbrt_v4_grid_scene(_grid()))
    res = sceneport.write(sceneport.read(tmp_path / "g.pbrt"), tmp_path / "mi", "mitsuba-3")
    img = render_mitsuba(res.main_file, width=8, spp=4).image
    assert np.isfinite(img).all() and img.mean() > 0


def test_mitsuba3_grid_round_trip_copies_the_vol_file(tmp_path):
    """Mitsuba 3 -> model -> Mitsuba 3: the .vol file copied byte for byte
    (not re-encoded), every voxel in the same place and the same extinction."""
    data = _grid()
    write_vol(str(tmp_path / "g.vol"), data, (-2, -1, 0), (2, 1, 4))
    (tmp_path / "s.xml").write_text(_mitsuba3_scene(
        '<boolean name="use_grid_bbox" value="true"/>'
        '<transform name="to_world"><rotate z="1" angle="20"/><translate x="1"/></transform>'))
    src = sceneport.read(tmp_path / "s.xml")
    res = sceneport.write(src, tmp_path / "out", "mitsuba-3")
    assert (tmp_path / "out" / "volumes" / "smoke.vol").read_bytes() == (tmp_path / "g.vol").read_bytes()
    assert any(d.code == "asset" and "copied" in d.message for d in res.diagnostics)
    a, b = src.media["smoke"], sceneport.read(res.main_file).media["smoke"]
    assert np.allclose(_grid_to_world(b), _grid_to_world(a), atol=1e-6)
    assert np.allclose(_extinction(b), _extinction(a)) and _albedo(b) == pytest.approx(_albedo(a))


@pytest.mark.parametrize("target", ["pbrt-v3", "pbrt-v4"])
def test_a_grid_known_by_its_vol_file_is_written_inline_for_pbrt(target, tmp_path):
    data = _grid()
    write_vol(str(tmp_path / "g.vol"), data)
    (tmp_path / "s.xml").write_text(_mitsuba3_scene(""))
    scene = sceneport.read(tmp_path / "s.xml")
    scene.media["smoke"].density = None  # as a reader that keeps only the file name would leave it
    out = sceneport.write(scene, tmp_path / target, target)
    assert not [d for d in out.diagnostics if d.code == "dropped" and "smoke" in d.message]
    back = sceneport.read(out.main_file).media["smoke"]
    assert np.allclose(back.density, data)


def test_pbrt_v4_nanovdb_stays_for_pbrt_v4_and_is_reported_elsewhere(tmp_path):
    (tmp_path / "cloud.nvdb").write_bytes(b"not really a grid")
    (tmp_path / "v.pbrt").write_text("""LookAt 0 -5 0  0 0 0  0 0 1
Camera "perspective"
WorldBegin
MakeNamedMedium "cloud" "string type" "nanovdb" "string filename" "cloud.nvdb" "float scale" [ 4 ]
AttributeBegin
MediumInterface "cloud" ""
Material "interface"
Shape "sphere"
AttributeEnd
""")
    scene = sceneport.read(tmp_path / "v.pbrt")
    assert isinstance(scene.media["cloud"], MD.UnknownMedium)
    out = sceneport.write(scene, tmp_path / "v4", "pbrt-v4")
    assert (tmp_path / "v4" / "cloud.nvdb").exists()
    assert '"nanovdb"' in open(out.main_file).read()
    mi = sceneport.write(scene, tmp_path / "mi", "mitsuba-3")
    assert any(d.code == "approximated" and "VDB" in d.message for d in mi.diagnostics)


# --------------------------------------------------------------- LuxCore


def _luxcore_grid_scene(dims, data: str, wrap: str, mapping: str = "1 0 0 0  0 1 0 0  0 0 1 0  0 0 0 1",
                        absorb: float = 0.75, scatter: float = 0.25) -> str:
    """The backlit box of the tests above in LuxCore's own terms: a
    densitygrid of `dims` (nx, ny, nz) samples, its texture space placed by
    `mapping` (world to texture, column by column; default: texture = world,
    the unit cube), absorption and scattering `absorb` and `scatter` times it."""
    nx, ny, nz = dims
    cube = "0 0 0  1 0 0  1 1 0  0 1 0  0 0 1  1 0 1  1 1 1  0 1 1"
    faces = "0 2 1 0 3 2  4 5 6 4 6 7  0 1 5 0 5 4  2 3 7 2 7 6  1 2 6 1 6 5  0 4 7 0 7 3"
    return f"""scene.camera.lookat.orig = 0.5 -2.5 0.5
scene.camera.lookat.target = 0.5 0.5 0.5
scene.camera.up = 0 0 1
scene.camera.fieldofview = 30
scene.textures.dens.type = densitygrid
scene.textures.dens.nx = {nx}
scene.textures.dens.ny = {ny}
scene.textures.dens.nz = {nz}
scene.textures.dens.wrap = {wrap}
scene.textures.dens.{data}
scene.textures.dens.mapping.type = globalmapping3d
scene.textures.dens.mapping.transformation = {mapping}
scene.textures.absorb.type = scale
scene.textures.absorb.texture1 = dens
scene.textures.absorb.texture2 = {absorb}
scene.textures.scatter.type = scale
scene.textures.scatter.texture1 = dens
scene.textures.scatter.texture2 = {scatter}
scene.volumes.vol.type = heterogeneous
scene.volumes.vol.absorption = absorb
scene.volumes.vol.scattering = scatter
scene.volumes.vol.steps.size = 0.02
scene.volumes.vol.steps.maxcount = 200
scene.volumes.vol.multiscattering = 1
scene.materials.box.type = null
scene.materials.box.volume.interior = vol
scene.materials.lamp.type = matte
scene.materials.lamp.kd = 0 0 0
scene.materials.lamp.emission = 0.8 0.8 0.8
scene.shapes.box.type = inlinedmesh
scene.shapes.box.vertices = {cube}
scene.shapes.box.faces = {faces}
scene.shapes.lamp.type = inlinedmesh
scene.shapes.lamp.vertices = -1 1.5 -1  2 1.5 -1  2 1.5 2  -1 1.5 2
scene.shapes.lamp.faces = 0 1 2  0 2 3
scene.objects.box.shape = box
scene.objects.box.material = box
scene.objects.lamp.shape = lamp
scene.objects.lamp.material = lamp
"""


_HALF_CUBE_MAPPING = "0.5 0 0 0  0 0.5 0 0  0 0 0.5 0  0.5 0.5 0.5 1"  # world -1..1 -> texture 0..1


def _luxcore_grid(data: str = "data = 0 1 2  3 4 5  6 7 8  9 10 11") -> str:
    """A 3x2x2 densitygrid (wrap clamp) on the cube -1..1, scattering 2 times it."""
    return _luxcore_grid_scene((3, 2, 2), data, "clamp", _HALF_CUBE_MAPPING, absorb=0.0, scatter=2.0)


def test_luxcore_densitygrid_volume_is_read_as_a_grid_medium(tmp_path):
    """slg/textures/densitygrid.cpp: data x fastest; sample i at texture
    coordinate i / n (the cell's low corner), texture = world_to_texture * p."""
    (tmp_path / "s.scn").write_text(_luxcore_grid())
    scene = sceneport.read(tmp_path / "s.scn")
    m = scene.media["vol"]
    assert isinstance(m, MD.GridMedium)
    assert m.density.shape == (2, 2, 3)
    assert m.density[1, 0, 2] == 8.0  # z 1, y 0, x 2
    assert np.allclose(_extinction(m), m.density * 2.0)
    assert _albedo(m) == pytest.approx(1.0)
    # sample (x=1, y=0, z=1) sits at texture (1/3, 0, 1/2) -> world 2 t - 1
    world = _grid_to_world(m) @ np.array([(1 + 0.5) / 3, (0 + 0.5) / 2, (1 + 0.5) / 2, 1.0])
    assert np.allclose(world[:3], (2 / 3 - 1, -1, 0))
    unused = [d for d in scene.diagnostics if d.code == "unused-parameter"]
    assert not unused, unused


@pytest.mark.parametrize("via", ["luxcore", "luxrender"])
def test_pbrt_v4_grid_through_luxcore_or_luxrender_and_back(via, tmp_path):
    """densitygrid texture + heterogeneous volume and back: every voxel's
    extinction, the albedo and every voxel's place kept."""
    data = _grid()
    (tmp_path / "g.pbrt").write_text(_pbrt_v4_grid_scene(data))
    src = sceneport.read(tmp_path / "g.pbrt")
    res = sceneport.write(src, tmp_path / via, via)
    text = open(res.main_file.replace(".cfg", ".scn")).read()
    assert "densitygrid" in text and "heterogeneous" in text
    mid = sceneport.read(res.main_file)
    m, a = mid.media["smoke"], src.media["smoke"]
    assert isinstance(m, MD.GridMedium)
    assert np.allclose(_extinction(m), _extinction(a), rtol=1e-6)
    assert _albedo(m) == pytest.approx(_albedo(a))
    assert np.allclose(_grid_to_world(m), _grid_to_world(a), atol=1e-6)
    assert not mid.textures  # the grid's textures are the medium's, not the scene's
    # written again from what was read: the same volume
    again = sceneport.write(mid, tmp_path / f"{via}-2", via)
    assert sceneport.read(again.main_file).media["smoke"].transform == pytest.approx(m.transform)


# --------------------------------------------------------------- rendering

def _ramp(n: int = 10) -> np.ndarray:
    """Density 5 x at the cell centres (rising along +x), constant in y and z, with an
    empty border: there pbrt's grid fades to 0 and Mitsuba's and LuxCore's
    hold the border value (`border_is_empty`), a real difference of the
    renderers that a conversion cannot remove without resizing the grid."""
    x = (np.arange(n) + 0.5) / n
    d = np.zeros((n, n, n), dtype=np.float32)
    d[1:-1, 1:-1, 1:-1] = (5.0 * x)[1:-1]
    return d


def _backlit_grid_scene_v3(density: np.ndarray, spp: int, sampler: str) -> str:
    """A unit box of grid medium in front of an area light that faces the
    camera: each pixel sees the light through the medium (transmittance plus
    a little in-scattering), so the image maps the density. World +x is
    image left (pbrt's LookAt: camera +x = cross(up, dir))."""
    nz, ny, nx = density.shape
    return f"""LookAt 0.5 -2.5 0.5  0.5 0.5 0.5  0 0 1
Camera "perspective" "float fov" [ 30 ]
Film "image" "integer xresolution" [ 32 ] "integer yresolution" [ 32 ] "string filename" "o.exr"
Sampler "{sampler}" "integer pixelsamples" [ {spp} ]
Integrator "volpath" "integer maxdepth" [ 4 ]
WorldBegin
AttributeBegin
MakeNamedMedium "smoke" "string type" "heterogeneous" "rgb sigma_a" [ 0.75 0.75 0.75 ] "rgb sigma_s" [ 0.25 0.25 0.25 ]
  "integer nx" [ {nx} ] "integer ny" [ {ny} ] "integer nz" [ {nz} ] "point p0" [ 0 0 0 ] "point p1" [ 1 1 1 ]
  "float density" [ {_numbers(density)} ]
AttributeEnd
AttributeBegin
AreaLightSource "area" "rgb L" [ 0.8 0.8 0.8 ]
Shape "trianglemesh" "integer indices" [ 0 1 2 0 2 3 ] "point P" [ -1 1.5 -1  2 1.5 -1  2 1.5 2  -1 1.5 2 ]
AttributeEnd
AttributeBegin
MediumInterface "smoke" ""
Material ""
Shape "trianglemesh" "integer indices" [ 0 2 1 0 3 2  4 5 6 4 6 7  0 1 5 0 5 4  2 3 7 2 7 6  1 2 6 1 6 5  0 4 7 0 7 3 ]
  "point P" [ 0 0 0 1 0 0 1 1 0 0 1 0  0 0 1 1 0 1 1 1 1 0 1 1 ]
AttributeEnd
WorldEnd
"""


def _profile(img: np.ndarray) -> np.ndarray:
    """Mean brightness of each image column across the box, over rows that
    see the box's front and back faces (rows 10-21 of 32; LuxCore's image
    sits one row lower, which this average does not feel), columns 6-26."""
    return np.asarray(img, dtype=np.float64)[10:22, 6:27, :].mean(axis=(0, 2))


def _profile_diff(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.mean(np.abs(_profile(a) - _profile(b))))


def test_grid_medium_renders_alike_in_rs_pbrt_mitsuba3_and_luxcore(tmp_path):
    """pbrt-v3 heterogeneous rendered by rs_pbrt (volpath), and its conversion
    to Mitsuba 3 (volpath) and LuxCore (path, heterogeneous volume): the
    column profile of the box agrees within twice the larger two-seed noise
    of the pair (each difference of two renders is sqrt(2) times a render's
    noise; the sum of two independent noises at most sqrt(2) times the larger:
    2x leaves room). Measured at 32 px, 32 spp: noise rs_pbrt 0.015,
    Mitsuba 0.016, LuxCore 0.004; rs_pbrt vs Mitsuba 0.011, vs LuxCore 0.009;
    at 128 spp all five 0.004-0.009 (the differences at noise level, image
    means within 0.3%). A LuxCore grid placed half a cell off gives 0.063.
    And the dense side (world +x, image left) is dark: a transposed or
    mirrored grid fails."""
    from renderers import render_rs_pbrt, require_rs_pbrt
    from test_luxcore_helpers import require_pyluxcore
    pytest.importorskip("mitsuba")
    require_rs_pbrt()
    lux = require_pyluxcore()
    from sceneport.verify.mitsuba import render_mitsuba

    spp = 32
    rs = {}
    for sampler in ("halton", "random"):  # rs_pbrt has no seed: two samplers
        path = tmp_path / f"grid-{sampler}.pbrt"
        path.write_text(_backlit_grid_scene_v3(_ramp(), spp, sampler))
        rs[sampler] = render_rs_pbrt(path, tmp_path / f"rs-{sampler}")
    scene = sceneport.read(tmp_path / "grid-halton.pbrt")
    assert isinstance(scene.media["smoke"], MD.GridMedium)
    mi_file = sceneport.write(scene, tmp_path / "mi", "mitsuba-3").main_file
    mi = [render_mitsuba(mi_file, spp=spp, seed=s).image for s in (0, 1)]
    lc_file = sceneport.write(scene, tmp_path / "lc", "luxcore").main_file
    lc = [lux.render(lc_file, spp=spp, seed=s).image for s in (1, 2)]

    noise = {"rs_pbrt": _profile_diff(rs["halton"], rs["random"]),
             "mitsuba-3": _profile_diff(*mi), "luxcore": _profile_diff(*lc)}
    for name, img in (("rs_pbrt", rs["halton"]), ("mitsuba-3", mi[0]), ("luxcore", lc[0])):
        p = _profile(img)
        dense, thin = p[2:7].mean(), p[14:19].mean()  # image left = world +x = dense
        assert dense < 0.25 * thin, f"{name}: dense side {dense:.3f} vs thin side {thin:.3f}"
        assert np.all(np.diff(p[3:19]) > -0.03), f"{name}: the ramp is not monotonic: {np.round(p, 3)}"
    for name, imgs in (("mitsuba-3", mi), ("luxcore", lc)):
        d = _profile_diff(rs["halton"], imgs[0])
        bound = 2 * max(noise["rs_pbrt"], noise[name])
        assert d <= bound, f"rs_pbrt vs {name}: profile difference {d:.4f} > {bound:.4f} (noise {noise})"


@pytest.mark.parametrize("target", ["mitsuba-3", "luxcore"])
def test_a_grid_whose_border_is_not_empty_is_reported(target, tmp_path):
    """pbrt fades a grid to 0 over its outer half cell, Mitsuba 3 and LuxCore
    hold the border value: measured 3% brighter in rs_pbrt for an 8-cell ramp
    seen through two faces; said only when the border holds density."""
    full, empty = _grid(), _ramp()
    said = {}
    for name, density in (("full", full), ("empty", empty)):
        (tmp_path / f"{name}.pbrt").write_text(_pbrt_v4_grid_scene(density))
        res = sceneport.write(sceneport.read(tmp_path / f"{name}.pbrt"), tmp_path / name, target)
        said[name] = any("border cells" in d.message for d in res.diagnostics)
    assert said == {"full": True, "empty": False}


# --------------------------------------------------------------- LuxRender v1


def test_luxrender_densitygrid_mapping_options(tmp_path):
    """LuxRender v1 core/texture.cpp: WorldToTexture = CTM * Scale(1/scale) *
    Rotate * Translate(-translate); with the identity CTM, scale 2 and
    translate (1, 0, 0), texture = (p - (1, 0, 0)) / 2, so sample i of an
    n-cell axis (at texture i / n) sits at world 1 + 2 i / n along x."""
    (tmp_path / "g.lxs").write_text("""LookAt 0 -5 0  0 0 0  0 0 1
Camera "perspective"
WorldBegin
Texture "d" "float" "densitygrid" "integer nx" [4] "integer ny" [1] "integer nz" [1]
    "float density" [1 2 3 4] "string wrap" ["clamp"] "vector scale" [2 2 2] "vector translate" [1 0 0]
Texture "s" "color" "mix" "texture amount" ["d"] "color tex1" [0 0 0] "color tex2" [0.5 0.5 0.5]
MakeNamedVolume "v" "heterogeneous" "texture sigma_s" ["s"] "float stepsize" [0.1]
WorldEnd
""")
    scene = sceneport.read(tmp_path / "g.lxs")
    m = scene.media["v"]
    assert isinstance(m, MD.GridMedium)
    sample2 = _grid_to_world(m) @ np.array([(2 + 0.5) / 4, 0.5, 0.5, 1.0])
    assert sample2[0] == pytest.approx(1 + 2 * 2 / 4)
    assert np.allclose(_extinction(m)[0, 0], [0.5, 1, 1.5, 2])
    assert not [d for d in scene.diagnostics if d.code == "unused-parameter"]


_MITSUBA3_GRID = """<scene version="3.0.0">
    <integrator type="volpath"><integer name="max_depth" value="5"/></integrator>
    <sensor type="perspective">
        <float name="fov" value="30"/>
        <string name="fov_axis" value="smaller"/>
        <transform name="to_world"><lookat origin="0.5, -2.5, 0.5" target="0.5, 0.5, 0.5" up="0, 0, 1"/></transform>
        <film type="hdrfilm">
            <integer name="width" value="32"/><integer name="height" value="32"/>
            <rfilter type="box"/>
        </film>
        <sampler type="independent"><integer name="sample_count" value="32"/></sampler>
    </sensor>
    <shape type="rectangle">
        <transform name="to_world">
            <scale value="1.5"/><rotate x="1" angle="90"/><translate x="0.5" y="1.5" z="0.5"/>
        </transform>
        <emitter type="area"><rgb name="radiance" value="0.8"/></emitter>
    </shape>
    <medium type="heterogeneous" id="smoke">
        <volume type="gridvolume" name="sigma_t">
            <string name="filename" value="ramp.vol"/>
            <boolean name="use_grid_bbox" value="true"/>
            <transform name="to_world"><translate x="0.5" y="0.5" z="0.5"/></transform>
        </volume>
        <float name="albedo" value="0.25"/>
    </medium>
    <shape type="cube">
        <transform name="to_world"><scale value="0.5"/><translate x="0.5" y="0.5" z="0.5"/></transform>
        <ref name="interior" id="smoke"/>
        <bsdf type="null"/>
    </shape>
</scene>
"""


def test_mitsuba3_gridvolume_scene_renders_alike_converted(tmp_path):
    """A Mitsuba 3 heterogeneous medium from a .vol file (use_grid_bbox, the
    file's box -0.5..0.5 moved by to_world onto the cube 0..1) rendered by
    Mitsuba 3, and converted to LuxCore and to pbrt-v3 (rs_pbrt): the box's
    column profiles agree within twice the larger two-seed noise (see
    above), and the dense side (world +x: image right in Mitsuba's camera)
    is dark in all three. Measured at 32 px, 32 spp: noise Mitsuba 0.015,
    LuxCore 0.006, rs_pbrt 0.011; Mitsuba vs LuxCore 0.009, vs rs_pbrt 0.011;
    at 128 spp 0.010, 0.002, 0.005 and 0.006, 0.007; image means within 0.3%."""
    from renderers import render_rs_pbrt, require_rs_pbrt
    from test_luxcore_helpers import require_pyluxcore
    from sceneport.verify.rs_pbrt import set_film_and_sampler
    pytest.importorskip("mitsuba")
    require_rs_pbrt()
    lux = require_pyluxcore()
    from sceneport.verify.mitsuba import render_mitsuba

    write_vol(str(tmp_path / "ramp.vol"), _ramp(), (-0.5, -0.5, -0.5), (0.5, 0.5, 0.5))
    (tmp_path / "grid.xml").write_text(_MITSUBA3_GRID)
    mi = [render_mitsuba(tmp_path / "grid.xml", spp=32, seed=s).image for s in (0, 1)]
    scene = sceneport.read(tmp_path / "grid.xml")
    assert isinstance(scene.media["smoke"], MD.GridMedium)
    lc_file = sceneport.write(scene, tmp_path / "lc", "luxcore").main_file
    lc = [lux.render(lc_file, spp=32, seed=s).image for s in (1, 2)]
    v3_file = sceneport.write(scene, tmp_path / "v3", "pbrt-v3", renderer="rs_pbrt").main_file
    rs = []
    for sampler in ("halton", "random"):
        path = tmp_path / "v3" / f"grid-{sampler}.pbrt"
        path.write_text(set_film_and_sampler(open(v3_file).read(), 32, 32, sampler=sampler))
        rs.append(render_rs_pbrt(path, tmp_path / f"rs-{sampler}"))

    noise = {"mitsuba-3": _profile_diff(*mi), "luxcore": _profile_diff(*lc), "rs_pbrt": _profile_diff(*rs)}
    for name, img in (("mitsuba-3", mi[0]), ("luxcore", lc[0]), ("rs_pbrt", rs[0])):
        p = _profile(img[:, ::-1])  # mirrored: dense side first, as in the pbrt camera
        dense, thin = p[2:7].mean(), p[14:19].mean()
        assert dense < 0.25 * thin, f"{name}: dense side {dense:.3f} vs thin side {thin:.3f}"
    for name, imgs in (("luxcore", lc), ("rs_pbrt", rs)):
        d = _profile_diff(mi[0], imgs[0])
        bound = 2 * max(noise["mitsuba-3"], noise[name])
        assert d <= bound, f"Mitsuba 3 vs {name}: profile difference {d:.4f} > {bound:.4f} (noise {noise})"


@pytest.mark.parametrize("case", ["ramp", "one-cell"])
def test_luxcore_densitygrid_scene_renders_alike_in_mitsuba3(case, tmp_path):
    """A LuxCore heterogeneous volume (densitygrid, wrap black: the grid fills
    texture space 0..1, sample i at i / n, the last cell holding the last
    sample) rendered by LuxCore and converted to Mitsuba 3: the box's column
    profiles agree within twice the larger two-seed noise. "one-cell" is
    LuxCore's own scenes/media/vol-densitygrid.scn case, one RGB sample: it
    must fill the whole cube (a grid placed by cell centres alone fills half
    of it). The ramp's dense side (world +x: image right) is dark.
    Measured at 32 px, 32 spp: ramp noise LuxCore 0.005, Mitsuba 0.008,
    difference 0.008 (read with the clamp-mode placement: 0.038); one-cell
    0.010, 0.016, 0.011 (with the clamp-mode placement: 0.40); image means
    within 0.1%."""
    from test_luxcore_helpers import require_pyluxcore
    pytest.importorskip("mitsuba")
    lux = require_pyluxcore()
    from sceneport.verify.mitsuba import render_mitsuba

    if case == "ramp":
        n = 10
        values = np.broadcast_to(5.0 * np.arange(n) / n, (n, n, n))
        text = _luxcore_grid_scene((n, n, n), f"data = {_numbers(values)}", "black")
    else:
        text = _luxcore_grid_scene((1, 1, 1), "data3 = 0.5 1.5 1.5", "black")
    (tmp_path / "g.scn").write_text(text)
    (tmp_path / "g.cfg").write_text("scene.file = g.scn\nfilm.width = 32\nfilm.height = 32\n")
    lc = [lux.render(str(tmp_path / "g.cfg"), spp=32, seed=s).image for s in (1, 2)]
    scene = sceneport.read(tmp_path / "g.cfg")
    assert isinstance(scene.media["vol"], MD.GridMedium)
    mi_file = sceneport.write(scene, tmp_path / "mi", "mitsuba-3").main_file
    mi = [render_mitsuba(mi_file, spp=32, seed=s).image for s in (0, 1)]
    noise = {"luxcore": _profile_diff(*lc), "mitsuba-3": _profile_diff(*mi)}
    d = _profile_diff(lc[0], mi[0])
    assert d <= 2 * max(noise.values()), f"LuxCore vs Mitsuba 3: profile difference {d:.4f} (noise {noise})"
    if case == "ramp":
        for name, img in (("luxcore", lc[0]), ("mitsuba-3", mi[0])):
            p = _profile(img[:, ::-1])
            assert p[2:7].mean() < 0.25 * p[14:19].mean(), f"{name}: {np.round(p, 3)}"


def test_luxcore_rgb_densitygrid_becomes_a_tinted_grid_and_openvdb_is_said(tmp_path):
    """data3 of one colour: that colour times a scalar grid, exactly;
    an `openvdb.file` grid is not read, and the reader says so."""
    rgb = _luxcore_grid("data3 = " + " ".join(f"{v} {2 * v} {3 * v}" for v in range(12)))
    (tmp_path / "rgb.scn").write_text(rgb)
    scene = sceneport.read(tmp_path / "rgb.scn")
    m = scene.media["vol"]
    field = np.asarray(m.density)[..., None] * np.asarray(m.sigma_s.as_tuple())
    assert np.allclose(field[1, 0, 2], np.array([8, 16, 24]) * 2.0)  # (z 1, y 0, x 2) = sample 8, scale 2
    assert not [d for d in scene.diagnostics if "varying colour" in d.message]
    vdb = _luxcore_grid('openvdb.file = "smoke.vdb"\nscene.textures.dens.openvdb.grid = "density"')
    (tmp_path / "vdb.scn").write_text(vdb)
    scene = sceneport.read(tmp_path / "vdb.scn")
    assert any(d.code == "unsupported" and "OpenVDB" in d.message for d in scene.diagnostics)
