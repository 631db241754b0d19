"""Environment maps across renderers (issue 5, "Must show").

One physical scene, written by hand in four formats: a grey diffuse sphere
(albedo 0.5, radius 1, at the origin) seen from (0, -5, 0) with +z up, lit only
by an environment map that is black except one bright, smooth patch (a
Gaussian of 6 degrees, peak radiance 30) that comes from `LIGHT_DIR`, world
space: from +x, from above, a little toward the camera. Each source stores the
patch in its own light space, with its own light transform and (pbrt-v4) its
own mapping:

- pbrt-v3: equirect ``.hdr`` (rs_pbrt reads no other type), a turn of -30
  degrees about z as a ``Transform``;
- pbrt-v4: a square equal-area map, a rotation about an oblique axis;
- Mitsuba 3: equirect ``.exr`` in Mitsuba's +y-up frame, rows as Mitsuba 3
  reads them, a ``to_world`` matrix turning +y up into +z up;
- LuxCore: equirect ``.exr``, ``gamma 1``, a ``transformation`` matrix.

Every camera frame is set so that image right is world +x (pbrt gets
``Scale -1 1 1`` before ``LookAt``, FORMAT-FACTS "Camera"), so all the
renders are the same picture: the sphere lit on its right and top.

What is asserted, for each source render and each converted render: where
the lit side is (the luminance-weighted centroid of the image, in pixels from
the centre: about +4.8 px right, -4.8 px up at 40x40) and the mean
brightness. Measured here (40x40 px, 32 spp): every passing conversion keeps
the centroid within 0.10 px and the mean within 0.5% of its source (once
LuxCore's one-pixel-lower image is corrected, FORMAT-FACTS "Renderers as
references"); between seeds the mean varies by 0.17% (std, Mitsuba and
LuxCore) and the centroid by 0.01 px. Turning the light by 3 degrees moves
the centroid by 0.25 px and the mean by 5%. So the bounds are 0.3 px and 2%:
a mirrored map turns the sign of a centroid coordinate (a 9 px move), a dropped gain or LuxCore's
gamma-2.2 default (FORMAT-FACTS) changes the mean many times over, and
Mitsuba 3's row placement (assets/envmap.py) 12 degrees from the pole
changes it by 9-12%.

The `@pole` sources put the patch 12 degrees from the light-space pole
(pbrt +z, Mitsuba +y), where pbrt's and Mitsuba 3's row placements differ
most.

pbrt-v4 has no renderer here: a pbrt-v4 source is checked through its
conversions, against the pbrt-v3 source render of the same physical scene.
"""

from __future__ import annotations

import math
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from sceneport import api
from sceneport.assets.envmap import (equal_area_square_to_sphere, equirect_uv_to_direction,
                                     mitsuba_uv_to_direction)
from sceneport.assets.images import write_image
from sceneport.assets.ply import write_ply

from renderers import RS_PBRT, render_rs_pbrt


SIZE = 40  # pixels, square image
SPP = 32
LIGHT_DIR = np.array([1.0, -0.5, 1.0]) / 1.5  # world, toward the patch (unit: |(1,-.5,1)| = 1.5)
SIGMA = math.radians(6.0)
PEAK = 30.0
EQUIRECT = (64, 128)  # rows, columns
EQUAL_AREA = 128

CENTROID_TOL = 0.3  # px (see the module's docstring)
MEAN_TOL = 0.02  # relative
LUXCORE_DOWN = 1.0  # px: LuxCore's image sits one pixel lower (FORMAT-FACTS)


# ------------------------------------------------------------------ fixtures


def _rotation(axis, degrees) -> np.ndarray:
    """4x4 rotation about `axis` (right-handed, as pbrt's Rotate and Mitsuba's rotate)."""
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    c, s = math.cos(math.radians(degrees)), math.sin(math.radians(degrees))
    k = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    m = np.eye(4)
    m[:3, :3] = c * np.eye(3) + s * k + (1 - c) * np.outer(a, a)
    return m


def _patch(world_dirs: np.ndarray) -> np.ndarray:
    """RGB radiance of the environment for world directions (..., 3)."""
    ang = np.arccos(np.clip(world_dirs @ LIGHT_DIR, -1.0, 1.0))
    lum = PEAK * np.exp(-0.5 * (ang / SIGMA) ** 2)
    lum[lum < 1e-4 * PEAK] = 0.0  # black elsewhere
    return np.repeat(lum[..., None], 3, -1).astype(np.float32)


def _equirect_map(light_to_world: np.ndarray, uv_to_dir, rows_on_poles: bool = False) -> np.ndarray:
    """The patch as an equirect map; pbrt and LuxCore read row j at
    v = (j + 0.5)/h, Mitsuba 3 at v = j/(h - 1) (`rows_on_poles`;
    mitsuba3 src/emitters/envmap.cpp, see sceneport.assets.envmap)."""
    h, w = EQUIRECT
    v = np.arange(h) / (h - 1) if rows_on_poles else (np.arange(h) + 0.5) / h
    uu, vv = np.meshgrid((np.arange(w) + 0.5) / w, v)
    return _patch(uv_to_dir(uu, vv) @ light_to_world[:3, :3].T)


def _equal_area_map(light_to_world: np.ndarray) -> np.ndarray:
    n = EQUAL_AREA
    cols, rows = np.meshgrid((np.arange(n) + 0.5) / n, (np.arange(n) + 0.5) / n)
    d = equal_area_square_to_sphere(np.stack([cols, rows], -1))  # p = (column, row)
    return _patch(d @ light_to_world[:3, :3].T)


def _pbrt_matrix(m: np.ndarray) -> str:
    return " ".join(f"{x:.12g}" for x in m.T.reshape(-1))  # pbrt Transform: column-major


def _rotation_taking(a, b) -> np.ndarray:
    """The rotation about a x b that takes direction a to direction b."""
    a, b = (np.asarray(x, float) / np.linalg.norm(x) for x in (a, b))
    return _rotation(np.cross(a, b), math.degrees(math.acos(np.clip(a @ b, -1, 1))))


def _from_pole(pole, side, degrees: float) -> np.ndarray:
    """A light space in which the patch is `degrees` from the light-space
    `pole`, tilted toward `side`."""
    t = math.radians(degrees)
    return _rotation_taking(math.cos(t) * np.asarray(pole, float) + math.sin(t) * np.asarray(side, float),
                            LIGHT_DIR)


PBRT_V3_LIGHT = _rotation((0, 0, 1), -30)
PBRT_V4_LIGHT = _rotation((1, 2, 3), 50)
MITSUBA_LIGHT = _rotation((1, 0, 0), 90)  # Mitsuba's +y up -> world +z
LUXCORE_LIGHT = _rotation((0, 1, 1), -70)
# The patch 12 degrees from the light-space pole (pbrt +z, Mitsuba +y), where
# the row placements of pbrt and Mitsuba 3 differ most (assets/envmap.py).
PBRT_V3_POLE_LIGHT = _from_pole((0, 0, 1), (0.6, 0.8, 0), 12.0)
MITSUBA_POLE_LIGHT = _from_pole((0, 1, 0), (0.6, 0, 0.8), 12.0)

_PBRT_HEAD = f"""Scale -1 1 1
LookAt 0 -5 0  0 0 0  0 0 1
Camera "perspective" "float fov" [ 30 ]
Film "{{film}}" "integer xresolution" [ {SIZE} ] "integer yresolution" [ {SIZE} ]
PixelFilter "box" "float {{r}}width" [ 0.5 ] "float {{r2}}width" [ 0.5 ]
Sampler "halton" "integer pixelsamples" [ {SPP} ]
Integrator "path" "integer maxdepth" [ 1 ]
WorldBegin
"""


def write_pbrt_v3(folder: Path, light: np.ndarray = PBRT_V3_LIGHT) -> Path:
    write_image(folder / "env.hdr", _equirect_map(light, equirect_uv_to_direction))
    text = _PBRT_HEAD.format(film="image", r="x", r2="y") + f"""AttributeBegin
  Transform [ {_pbrt_matrix(light)} ]
  LightSource "infinite" "string mapname" "env.hdr"
AttributeEnd
Material "matte" "rgb Kd" [ 0.5 0.5 0.5 ]
Shape "sphere" "float radius" [ 1 ]
WorldEnd
"""
    (folder / "scene.pbrt").write_text(text)
    return folder / "scene.pbrt"


def write_pbrt_v4(folder: Path) -> Path:
    write_image(folder / "env.exr", _equal_area_map(PBRT_V4_LIGHT))
    text = _PBRT_HEAD.format(film="rgb", r="x", r2="y").replace("width", "radius") + f"""AttributeBegin
  Transform [ {_pbrt_matrix(PBRT_V4_LIGHT)} ]
  LightSource "infinite" "string filename" "env.exr"
AttributeEnd
Material "diffuse" "rgb reflectance" [ 0.5 0.5 0.5 ]
Shape "sphere" "float radius" [ 1 ]
"""
    (folder / "scene.pbrt").write_text(text)
    return folder / "scene.pbrt"


def write_mitsuba_3(folder: Path, light: np.ndarray = MITSUBA_LIGHT) -> Path:
    write_image(folder / "env.exr", _equirect_map(light, mitsuba_uv_to_direction, rows_on_poles=True))
    rotation = " ".join(f"{x:.12g}" for x in light.reshape(-1))  # Mitsuba <matrix>: row-major
    (folder / "scene.xml").write_text(f"""<scene version="3.0.0">
    <integrator type="path"><integer name="max_depth" value="2"/></integrator>
    <sensor type="perspective">
        <float name="fov" value="30"/>
        <string name="fov_axis" value="smaller"/>
        <transform name="to_world"><lookat origin="0, -5, 0" target="0, 0, 0" up="0, 0, 1"/></transform>
        <sampler type="independent"><integer name="sample_count" value="{SPP}"/></sampler>
        <film type="hdrfilm">
            <integer name="width" value="{SIZE}"/><integer name="height" value="{SIZE}"/>
            <rfilter type="box"/>
        </film>
    </sensor>
    <emitter type="envmap">
        <string name="filename" value="env.exr"/>
        <transform name="to_world"><matrix value="{rotation}"/></transform>
    </emitter>
    <shape type="sphere">
        <bsdf type="diffuse"><rgb name="reflectance" value="0.5, 0.5, 0.5"/></bsdf>
    </shape>
</scene>
""")
    return folder / "scene.xml"


def _uv_sphere(n_theta: int = 48, n_phi: int = 96):
    th, ph = np.meshgrid(np.linspace(0, math.pi, n_theta + 1), np.linspace(0, 2 * math.pi, n_phi + 1),
                         indexing="ij")
    n = np.stack([np.sin(th) * np.cos(ph), np.sin(th) * np.sin(ph), np.cos(th)], -1).reshape(-1, 3)
    w = n_phi + 1
    tris = []
    for i in range(n_theta):
        for j in range(n_phi):
            a, b, c, d = i * w + j, i * w + j + 1, (i + 1) * w + j, (i + 1) * w + j + 1
            tris += [(a, c, b), (b, c, d)]  # counter-clockwise seen from outside
    return n, np.array(tris), n


def write_luxcore(folder: Path) -> Path:
    write_image(folder / "env.exr", _equirect_map(LUXCORE_LIGHT, equirect_uv_to_direction))
    p, idx, nrm = _uv_sphere()
    write_ply(str(folder / "sphere.ply"), p.astype(np.float32), idx, normals=nrm.astype(np.float32))
    (folder / "scene.scn").write_text(f"""scene.camera.type = "perspective"
scene.camera.lookat.orig = 0 -5 0
scene.camera.lookat.target = 0 0 0
scene.camera.up = 0 0 1
scene.camera.fieldofview = 30
scene.materials.grey.type = "matte"
scene.materials.grey.kd = 0.5 0.5 0.5
scene.objects.sphere.ply = "sphere.ply"
scene.objects.sphere.material = "grey"
scene.lights.env.type = "infinite"
scene.lights.env.file = "env.exr"
scene.lights.env.gamma = 1
scene.lights.env.transformation = {_pbrt_matrix(LUXCORE_LIGHT)}
""")
    (folder / "scene.cfg").write_text(f"""scene.file = "scene.scn"
film.width = {SIZE}
film.height = {SIZE}
renderengine.type = "PATHCPU"
path.pathdepth.total = 1
batch.haltspp = {SPP}
""")
    return folder / "scene.cfg"


# source name -> (format, writer)
SOURCES = {
    "pbrt-v3": ("pbrt-v3", write_pbrt_v3),
    "pbrt-v4": ("pbrt-v4", write_pbrt_v4),
    "mitsuba-3": ("mitsuba-3", write_mitsuba_3),
    "luxcore": ("luxcore", write_luxcore),
    "pbrt-v3@pole": ("pbrt-v3", lambda f: write_pbrt_v3(f, PBRT_V3_POLE_LIGHT)),
    "mitsuba-3@pole": ("mitsuba-3", lambda f: write_mitsuba_3(f, MITSUBA_POLE_LIGHT)),
}


# ------------------------------------------------------------------ rendering


def render(fmt: str, path: Path, workdir: Path) -> np.ndarray:
    """The linear RGB image of `path` in `fmt`, SIZE x SIZE at SPP, or skip."""
    if fmt == "pbrt-v3":
        if RS_PBRT is None:
            pytest.skip("rs_pbrt not installed: cargo install rs_pbrt")
        # rs_pbrt's volpath renders this media-free scene 2.3% darker than its
        # path and directlighting (measured, maxdepth 1); the LuxCore reader
        # writes volpath, so every pbrt-v3 render here uses path.
        return render_rs_pbrt(path, workdir, integrator="path")
    if fmt == "mitsuba-3":
        from sceneport.verify.mitsuba import MitsubaUnavailable, render_mitsuba
        try:
            return render_mitsuba(path, width=SIZE, spp=SPP, seed=0).image
        except MitsubaUnavailable as e:
            pytest.skip(str(e))
    if fmt == "luxcore":
        return _render_luxcore(path, workdir)
    raise AssertionError(f"no renderer for {fmt}")


_LUXCORE_RENDER = """
import sys, numpy as np
from sceneport.verify.luxcore import LuxCoreUnavailable, render
try:
    img = render(sys.argv[1], width=int(sys.argv[2]), spp=int(sys.argv[3]), seed=1).image
except LuxCoreUnavailable as e:
    print(e)
    sys.exit(3)
np.save(sys.argv[4], img)
"""


def _render_luxcore(cfg: Path, workdir: Path) -> np.ndarray:
    """pyluxcore in a process of its own: after it has rendered, Mitsuba
    aborts the interpreter on its next render (measured here, pyluxcore
    2.11 and mitsuba 3.9, whatever the import order)."""
    workdir.mkdir(parents=True, exist_ok=True)
    out = workdir / "luxcore.npy"
    p = subprocess.run([sys.executable, "-c", _LUXCORE_RENDER, str(cfg), str(SIZE), str(SPP), str(out)],
                       capture_output=True, text=True, timeout=300)
    if p.returncode == 3:
        pytest.skip(p.stdout.strip())
    assert p.returncode == 0, f"LuxCore failed on {cfg}:\n{p.stderr[-3000:]}"
    return np.load(out)


def lighting(img: np.ndarray, fmt: str) -> tuple[float, float, float]:
    """(mean luminance, centroid x, centroid y): the centroid of the image's
    luminance in pixels from the image centre (x right, y down), LuxCore's
    one-pixel-lower image moved back up."""
    y = img.astype(np.float64) @ np.array([0.2126, 0.7152, 0.0722])
    h, w = y.shape
    rows, cols = np.mgrid[0:h, 0:w] + 0.5
    total = y.sum()
    assert total > 0, "the render is black"
    cx = (cols * y).sum() / total - w / 2
    cy = (rows * y).sum() / total - h / 2 - (LUXCORE_DOWN if fmt == "luxcore" else 0.0)
    return float(y.mean()), float(cx), float(cy)


@pytest.fixture(scope="module")
def workspace(tmp_path_factory):
    return tmp_path_factory.mktemp("envmap")


@pytest.fixture(scope="module")
def sources(workspace):
    paths = {}
    for name, (fmt, write) in SOURCES.items():
        folder = workspace / "src" / name
        folder.mkdir(parents=True)
        paths[name] = write(folder)
    return paths


_RENDERS: dict[str, tuple[float, float, float]] = {}


@pytest.fixture(scope="module")
def source_lighting(sources, workspace):
    """Lighting of each renderable source, rendered once; pbrt-v4's (no
    renderer here) is pbrt-v3's, the same physical scene."""
    def get(name: str):
        key = "pbrt-v3" if name == "pbrt-v4" else name
        if key not in _RENDERS:
            fmt = SOURCES[key][0]
            _RENDERS[key] = lighting(render(fmt, sources[key], workspace / f"render-src-{key}"), fmt)
        return _RENDERS[key]
    return get


def _assert_same_lighting(got, want, what: str) -> None:
    mean, cx, cy = got
    mean0, cx0, cy0 = want
    assert math.hypot(cx - cx0, cy - cy0) < CENTROID_TOL, (
        f"{what}: lit side moved: centroid ({cx:+.2f}, {cy:+.2f}) px, source ({cx0:+.2f}, {cy0:+.2f})")
    assert abs(mean / mean0 - 1) < MEAN_TOL, f"{what}: mean {mean:.4f}, source {mean0:.4f} ({mean / mean0:.3f}x)"


# ------------------------------------------------------------------ tests


@pytest.mark.parametrize("fmt", ["pbrt-v3", "mitsuba-3", "luxcore", "pbrt-v3@pole", "mitsuba-3@pole"])
def test_source_is_lit_from_the_known_direction(fmt, source_lighting):
    """Each hand-written source lights the sphere from +x (image right) and +z
    (image top), with the brightness of the analytic patch: the fixtures
    themselves are right, and the three renderers agree with each other."""
    mean, cx, cy = source_lighting(fmt)
    assert cx > 3.0 and cy < -3.0, f"{fmt}: lit side at ({cx:+.2f}, {cy:+.2f}) px"
    ref = source_lighting("pbrt-v3")
    _assert_same_lighting((mean, cx, cy), ref, f"{fmt} source against the pbrt-v3 source")


CHAINS = [
    ("pbrt-v3", "pbrt-v4", "pbrt-v3"),
    ("pbrt-v3", "mitsuba-3"),
    ("pbrt-v3", "luxcore"),
    ("pbrt-v4", "pbrt-v3"),
    ("pbrt-v4", "mitsuba-3"),
    ("pbrt-v4", "luxcore"),
    ("mitsuba-3", "pbrt-v3"),
    ("mitsuba-3", "pbrt-v4", "pbrt-v3"),
    ("mitsuba-3", "luxcore"),
    ("luxcore", "pbrt-v3"),
    ("luxcore", "mitsuba-3"),
    ("pbrt-v3@pole", "mitsuba-3"),
    ("pbrt-v3@pole", "luxcore"),
    ("mitsuba-3@pole", "pbrt-v3"),  # rows resampled by passes/envmap.py center_rows
    ("mitsuba-3@pole", "luxcore"),  # rows resampled by passes/envmap.py center_rows in the LuxCore writer
]


def _chain_id(chain) -> str:
    return "->".join(getattr(chain, "values", [chain])[0])


@pytest.mark.parametrize("chain", CHAINS, ids=[_chain_id(c) for c in CHAINS])
def test_conversion_lights_from_the_same_direction(chain, sources, source_lighting, workspace):
    path = sources[chain[0]]
    folder = workspace / ("conv-" + "-".join(chain).replace("@", "_"))
    formats = [SOURCES[chain[0]][0], *chain[1:]]
    for step, fmt in enumerate(chain[1:], 1):
        result = api.convert(str(path), str(folder / f"{step}-{fmt}"), fmt, from_format=formats[step - 1],
                             renderer="rs_pbrt" if fmt == "pbrt-v3" else None)
        # nothing of the environment is reported lost (other losses, e.g. of a
        # sampler setting, are not this test's matter)
        lost = [d for d in result.diagnostics if d.code == "missing-file" or (
            d.code in ("dropped", "unsupported", "approximated") and d.severity != "note"
            and re.search(r"environment|envmap|infinite", d.message))]
        assert not lost, f"{' -> '.join(chain)}: " + "; ".join(map(str, lost))
        path = Path(result.main_file)
    if chain[-1] == "pbrt-v3":
        mapname = re.search(r'"string mapname"\s*"([^"]+)"', path.read_text()).group(1)
        assert mapname.endswith(".hdr"), f"{mapname}: rs_pbrt reads only .hdr environment maps"
    got = lighting(render(chain[-1], path, folder / "render"), chain[-1])
    _assert_same_lighting(got, source_lighting(chain[0]), " -> ".join(chain))


# ------------------------------------------------------------------ constant environments


CONSTANT_PBRT = _PBRT_HEAD.format(film="image", r="x", r2="y") + """LightSource "infinite" "rgb L" [ 0.8 0.6 0.4 ]
Material "matte" "rgb Kd" [ 0.5 0.5 0.5 ]
Shape "sphere" "float radius" [ 1 ]
WorldEnd
"""
IMAGE_EXTS = (".exr", ".hdr", ".pfm", ".png", ".jpg", ".tga")


@pytest.mark.parametrize("target", ["pbrt-v4", "mitsuba-3", "luxcore", "pbrt-v3"])
def test_constant_environment_stays_constant(target, workspace):
    """A constant-colour environment is written as the target's constant
    light, with no image file, and renders as one: a diffuse sphere under a
    uniform sky of radiance L has radiance albedo * L everywhere (0.4, 0.3,
    0.2 here), the background is L."""
    folder = workspace / f"const-{target}"
    folder.mkdir()
    (folder / "scene.pbrt").write_text(CONSTANT_PBRT)
    result = api.convert(str(folder / "scene.pbrt"), str(folder / "out"), target, from_format="pbrt-v3",
                         renderer="rs_pbrt" if target == "pbrt-v3" else None)
    images = [f for f in result.write.files if f.lower().endswith(IMAGE_EXTS)]
    assert images == [], f"{target}: a constant environment wrote image files {images}"
    if target == "pbrt-v4":
        return  # no pbrt-v4 renderer here
    img = render(target, Path(result.main_file), folder / "render")
    centre = img[SIZE // 2 - 3:SIZE // 2 + 3, SIZE // 2 - 3:SIZE // 2 + 3].reshape(-1, 3).mean(0)
    corner = img[:4, :4].reshape(-1, 3).mean(0)
    np.testing.assert_allclose(corner, [0.8, 0.6, 0.4], rtol=0.03)  # 8-bit sRGB in rs_pbrt
    np.testing.assert_allclose(centre, [0.4, 0.3, 0.2], rtol=0.05)  # furnace: albedo * L
