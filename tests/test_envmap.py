"""Environment-map mappings, resampling and image I/O (sceneport.assets)."""

from __future__ import annotations

import math
import struct
import zlib

import numpy as np
import pytest

from sceneport.assets import envmap as E
from sceneport.assets.envmap import (
    default_equal_area_size,
    direction_to_equirect_uv,
    env_power,
    equal_area_sphere_to_square,
    equal_area_square_to_sphere,
    equal_area_to_equirect,
    equirect_to_equal_area,
    equirect_uv_to_direction,
    wrap_equal_area_square,
)
from sceneport.assets.images import read_image, write_image
from sceneport.diagnostics import SceneError

# ---------------------------------------------------------------------------
# helpers
# ---------------------------------------------------------------------------


def _equirect_centres(h, w):
    u = (np.arange(w) + 0.5) / w
    v = (np.arange(h) + 0.5) / h
    uu, vv = np.meshgrid(u, v)
    return equirect_uv_to_direction(uu, vv)


def _equal_area_centres(n):
    c = (np.arange(n) + 0.5) / n
    px, py = np.meshgrid(c, c)  # px along columns, py down the rows
    return equal_area_square_to_sphere(np.stack([px, py], axis=-1))


def _radiance(d):
    """A smooth, strictly positive, direction-dependent test radiance with no
    symmetry (any flip or rotation of the map changes it)."""
    x, y, z = d[..., 0], d[..., 1], d[..., 2]
    return np.stack([
        1.0 + 0.5 * x + 0.3 * y + 0.2 * z + 0.2 * x * y,
        2.0 - 0.4 * x + 0.6 * y * z + 0.3 * z * z,
        1.0 + 0.3 * z + 0.15 * np.sin(3 * x) + 0.1 * y,
    ], axis=-1)


@pytest.fixture(scope="module")
def smooth_equirect():
    return _radiance(_equirect_centres(128, 256)).astype(np.float32)


@pytest.fixture(scope="module")
def smooth_equal_area():
    return _radiance(_equal_area_centres(128)).astype(np.float32)


def _angle(a, b):
    a = a / np.linalg.norm(a, axis=-1, keepdims=True)
    b = b / np.linalg.norm(b, axis=-1, keepdims=True)
    return np.arccos(np.clip(np.sum(a * b, axis=-1), -1, 1))


# ---------------------------------------------------------------------------
# mappings
# ---------------------------------------------------------------------------


def test_equal_area_orientation_matches_pbrt_v4():
    # pbrt-v4 EqualAreaSquareToSphere: centre +z, corners -z, right edge +x,
    # bottom edge (v = 1, the last row) +y.
    cases = {(0.5, 0.5): (0, 0, 1), (1.0, 0.5): (1, 0, 0), (0.0, 0.5): (-1, 0, 0),
             (0.5, 1.0): (0, 1, 0), (0.5, 0.0): (0, -1, 0), (0.0, 0.0): (0, 0, -1),
             (1.0, 1.0): (0, 0, -1), (1.0, 0.0): (0, 0, -1)}
    for p, d in cases.items():
        np.testing.assert_allclose(equal_area_square_to_sphere(np.array(p)), d, atol=1e-12)
    for p, d in cases.items():
        if d[2] != -1:  # the corners are one direction, not invertible
            np.testing.assert_allclose(equal_area_sphere_to_square(np.array(d, float)), p,
                                       atol=1e-12)


def test_equirect_orientation_matches_pbrt_v3():
    # u = atan2(y, x) / 2pi in [0, 1), v = acos(z) / pi: v = 0 is the top row.
    d = np.array([[1, 0, 0], [0, 1, 0], [-1, 0, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1.0]])
    u, v = direction_to_equirect_uv(d)
    np.testing.assert_allclose(u[:4], [0, 0.25, 0.5, 0.75], atol=1e-12)
    np.testing.assert_allclose(v, [0.5, 0.5, 0.5, 0.5, 0, 1], atol=1e-12)
    # and the convention in sceneport.scene.lights' docstring
    uu, vv = 0.3, 0.2
    phi, theta = 2 * math.pi * uu, math.pi * vv
    np.testing.assert_allclose(
        equirect_uv_to_direction(uu, vv),
        [math.sin(theta) * math.cos(phi), math.sin(theta) * math.sin(phi), math.cos(theta)])


def test_mappings_invert_and_are_equal_area():
    rng = np.random.default_rng(7)
    p = rng.random((200_000, 2))
    d = equal_area_square_to_sphere(p)
    np.testing.assert_allclose(np.linalg.norm(d, axis=-1), 1, atol=1e-12)
    np.testing.assert_allclose(equal_area_sphere_to_square(d), p, atol=1e-12)
    # uniform in the square is uniform on the sphere: z uniform in [-1, 1],
    # phi uniform
    hist, _ = np.histogram(d[:, 2], bins=10, range=(-1, 1))
    assert np.all(np.abs(hist / len(d) - 0.1) < 0.005)
    u, v = direction_to_equirect_uv(d)
    hist, _ = np.histogram(u, bins=8, range=(0, 1))
    assert np.all(np.abs(hist / len(d) - 0.125) < 0.005)
    np.testing.assert_allclose(_angle(equirect_uv_to_direction(u, v), d), 0, atol=1e-7)


def test_pbrt_polynomial_atan_is_within_its_error():
    # pbrt-v4 uses a minimax polynomial for atan(b)*2/pi in EqualAreaSphereToSquare;
    # ours (exact arctan) agrees with it to 5e-6.
    t = [0.406758566246788489601959989e-5, 0.636226545274016134946890922156,
         0.61572017898280213493197203466e-2, -0.247333733281268944196501420480,
         0.881770664775316294736387951347e-1, 0.419038818029165735901852432784e-1,
         -0.251390972343483509333252996350e-1]
    b = np.linspace(0, 1, 10001)
    poly = sum(c * b ** i for i, c in enumerate(t))
    assert np.max(np.abs(poly - np.arctan(b) * 2 / np.pi)) < 5e-6


def test_wrap_is_continuous_across_edges():
    rng = np.random.default_rng(3)
    eps = 1e-4
    t = rng.random(500)
    for inside, outside in (
            (np.stack([np.full_like(t, eps), t], -1), np.stack([np.full_like(t, -eps), t], -1)),
            (np.stack([np.full_like(t, 1 - eps), t], -1), np.stack([np.full_like(t, 1 + eps), t], -1)),
            (np.stack([t, np.full_like(t, eps)], -1), np.stack([t, np.full_like(t, -eps)], -1)),
            (np.stack([t, np.full_like(t, 1 - eps)], -1), np.stack([t, np.full_like(t, 1 + eps)], -1))):
        w = wrap_equal_area_square(outside)
        assert np.all((w >= 0) & (w <= 1))
        assert np.all(_angle(equal_area_square_to_sphere(w),
                             equal_area_square_to_sphere(inside)) < 1e-3)


def test_octahedral_pixel_remap_holds_the_neighbouring_direction():
    n = 16
    for j in range(n):
        for xi, yi in ((-1, j), (n, j), (j, -1), (j, n)):
            centre = np.array([(xi + 0.5) / n, (yi + 0.5) / n])
            expect = np.floor(wrap_equal_area_square(centre) * n).astype(int)
            rx, ry = E._octahedral_remap(np.array(xi), np.array(yi), n)
            assert (int(rx), int(ry)) == (expect[0], expect[1])


def test_fast_paths_agree_with_the_public_mappings():
    rng = np.random.default_rng(11)
    p = rng.random((100_000, 2))
    u, v = E._square_to_equirect_uv(p[:, 0], p[:, 1])
    u2, v2 = direction_to_equirect_uv(equal_area_square_to_sphere(p))
    du = np.abs(u - u2)
    assert np.max(np.minimum(du, 1 - du)) < 1e-12 and np.max(np.abs(v - v2)) < 1e-12
    eu, z = rng.random(100_000), rng.uniform(-1, 1, 100_000)
    px, py = E._equirect_to_square(eu, z)
    s = np.sqrt(1 - z * z)
    d = np.stack([s * np.cos(2 * np.pi * eu), s * np.sin(2 * np.pi * eu), z], -1)
    np.testing.assert_allclose(np.stack([px, py], -1), equal_area_sphere_to_square(d), atol=1e-12)


# ---------------------------------------------------------------------------
# power and resampling
# ---------------------------------------------------------------------------


def test_env_power_of_constant_is_4pi():
    for img, mapping in ((np.full((30, 60, 3), 2.0), "equirect"),
                         (np.full((17, 17, 3), 2.0), "equal-area")):
        np.testing.assert_allclose(env_power(img, mapping), 8 * np.pi, rtol=1e-13)
    with pytest.raises(ValueError):
        env_power(np.ones((4, 4, 3)), "cubemap")


def test_default_sizes():
    assert default_equal_area_size(2048, 1024) == 2048  # = imgtool makeequiarea's default
    assert default_equal_area_size(1000, 500) == 1024
    assert equirect_to_equal_area(np.ones((16, 32, 3), np.float32)).shape == (32, 32, 3)
    assert equal_area_to_equirect(np.ones((32, 32, 3), np.float32)).shape == (16, 32, 3)


def test_constant_map_stays_constant():
    for c in (0.7, 3.25e4, 1e-3):
        er = np.full((32, 64, 3), c, np.float32)
        ea = equirect_to_equal_area(er)
        assert ea.dtype == np.float32
        assert np.max(np.abs(ea - np.float32(c))) <= np.spacing(np.float32(c))
        back = equal_area_to_equirect(ea)
        assert np.max(np.abs(back - np.float32(c))) <= np.spacing(np.float32(c))


def _rel_power(a, ma, b, mb):
    return env_power(a, ma) / env_power(b, mb) - 1


def test_power_preserved_smooth_map(smooth_equirect, smooth_equal_area):
    er, ea = smooth_equirect, smooth_equal_area
    # before the renormalisation the resampling alone is already within 0.1%
    raw = equirect_to_equal_area(er, renormalize=False)
    assert np.all(np.abs(_rel_power(raw, "equal-area", er, "equirect")) < 1e-3)
    raw = equal_area_to_equirect(ea, renormalize=False)
    assert np.all(np.abs(_rel_power(raw, "equirect", ea, "equal-area")) < 1e-3)
    # after it, to float precision (well under the 0.5% required)
    out = equirect_to_equal_area(er)
    assert np.all(np.abs(_rel_power(out, "equal-area", er, "equirect")) < 1e-6)
    out = equal_area_to_equirect(ea)
    assert np.all(np.abs(_rel_power(out, "equirect", ea, "equal-area")) < 1e-6)


def test_power_preserved_single_bright_texel():
    er = np.full((128, 256, 3), 0.01, np.float32)
    er[37, 81] = (1000.0, 500.0, 250.0)
    # a lone texel is met by ~160 jittered bilinear sub-samples: before the
    # renormalisation its power is off by the Monte-Carlo error of those
    # (measured over seeds 0-5: -2.0% to +1.0%, mean |error| 0.8%)
    errs = np.array([_rel_power(equirect_to_equal_area(er, renormalize=False, seed=s), "equal-area", er, "equirect")
                     for s in range(4)])
    assert np.abs(errs).max() < 0.03 and np.abs(errs).mean() < 0.015, errs
    out = equirect_to_equal_area(er)
    assert np.all(np.abs(_rel_power(out, "equal-area", er, "equirect")) < 1e-5)

    ea = np.full((128, 128, 3), 0.01, np.float32)
    ea[30, 100] = (1000.0, 500.0, 250.0)
    # downsampling a lone hot texel with 16 sub-samples per pixel misses a few
    # per cent of it (Monte-Carlo error); the renormalisation restores it.
    raw = equal_area_to_equirect(ea, renormalize=False)
    assert np.all(np.abs(_rel_power(raw, "equirect", ea, "equal-area")) < 0.1)
    out = equal_area_to_equirect(ea)
    assert np.all(np.abs(_rel_power(out, "equirect", ea, "equal-area")) < 1e-5)


@pytest.mark.parametrize("theta,phi", [(1.1, 2.3), (0.4, 5.5), (2.6, 0.9), (1.6, 4.0)])
def test_bright_texel_lands_in_the_same_direction(theta, phi):
    h, w = 128, 256
    d0 = np.array([math.sin(theta) * math.cos(phi), math.sin(theta) * math.sin(phi),
                   math.cos(theta)])
    u, v = direction_to_equirect_uv(d0)
    i, j = int(u * w), int(v * h)  # pbrt's LookupNearest pixel
    er = np.full((h, w, 3), 0.01, np.float32)
    er[j, i] = 1000.0
    texel = equirect_uv_to_direction((i + 0.5) / w, (j + 0.5) / h)
    tol = max(math.pi / h, 2 * math.pi / w)  # one equirect texel
    ea = equirect_to_equal_area(er)
    n = ea.shape[0]
    r, c = np.unravel_index(np.argmax(ea[:, :, 0]), ea.shape[:2])
    found = equal_area_square_to_sphere(np.array([(c + 0.5) / n, (r + 0.5) / n]))
    assert _angle(found, texel) < tol
    # and back: a hot texel of the equal-area map at d0
    p = equal_area_sphere_to_square(d0)
    ea = np.full((n, n, 3), 0.01, np.float32)
    ea[int(p[1] * n), int(p[0] * n)] = 1000.0  # row from v (p[1]), column from u
    centre = equal_area_square_to_sphere((np.floor(p * n) + 0.5) / n)
    er = equal_area_to_equirect(ea, width=w)
    r, c = np.unravel_index(np.argmax(er[:, :, 0]), er.shape[:2])
    found = equirect_uv_to_direction((c + 0.5) / w, (r + 0.5) / h)
    assert _angle(found, centre) < tol


def test_converted_map_lights_from_the_same_directions(smooth_equirect):
    """What pbrt-v4's ImageInfiniteLight::Le returns for a direction (nearest
    pixel at EqualAreaSphereToSquare(w)) matches what pbrt-v3's
    InfiniteAreaLight::Le returns for it (bilinear at (phi/2pi, theta/pi)),
    and both match the analytic radiance: no flip, no rotation."""
    ea = equirect_to_equal_area(smooth_equirect)
    n = ea.shape[0]
    np.testing.assert_allclose(ea, _radiance(_equal_area_centres(n)), atol=0.02)
    rng = np.random.default_rng(5)
    d = rng.normal(size=(20_000, 3))
    d /= np.linalg.norm(d, axis=-1, keepdims=True)
    p = equal_area_sphere_to_square(d)
    v4 = ea[np.minimum((p[:, 1] * n).astype(int), n - 1), np.minimum((p[:, 0] * n).astype(int), n - 1)]
    u, v = direction_to_equirect_uv(d)
    h, w = smooth_equirect.shape[:2]
    v3 = np.stack(E._bilerp_equirect(E._planes(smooth_equirect), h, w, u, v), -1)
    # nearest lookups of a 128x128 map are off by up to half a texel's slope
    assert np.mean(np.abs(v4 - v3)) < 0.01
    assert np.max(np.abs(v4 - v3)) < 0.06
    back = equal_area_to_equirect(ea, width=w)
    np.testing.assert_allclose(back, _radiance(_equirect_centres(h, w)), atol=0.02)


def test_round_trip_error(smooth_equirect):
    """equirect (256x128) -> equal-area (256^2, the default) -> equirect:
    mean relative error below 1e-3 on a smooth map (measured: 1.8e-4; 3.4e-5
    at 1024x512), max below 1% (measured 0.49%, in the row at the south
    pole, which the equal-area map splits over its four corners).  The
    bilinear reconstructions blur twice; that is all."""
    ea = equirect_to_equal_area(smooth_equirect)
    assert ea.shape == (256, 256, 3)
    back = equal_area_to_equirect(ea)
    assert back.shape == smooth_equirect.shape
    rel = np.abs(back - smooth_equirect) / np.abs(smooth_equirect)
    assert rel.mean() < 1e-3
    assert rel.max() < 1e-2


def test_resampling_is_reproducible_and_seeded(smooth_equirect):
    a = equirect_to_equal_area(smooth_equirect, seed=1)
    b = equirect_to_equal_area(smooth_equirect, seed=1)
    c = equirect_to_equal_area(smooth_equirect, seed=2)
    assert np.array_equal(a, b) and not np.array_equal(a, c)


def test_single_channel_and_integer_input():
    g = np.full((16, 32), 5, np.uint8)
    out = equirect_to_equal_area(g)
    assert out.shape == (32, 32, 1) and out.dtype == np.float32
    assert np.allclose(out, 5)


# ---------------------------------------------------------------------------
# image I/O
# ---------------------------------------------------------------------------


@pytest.fixture
def hdr_image():
    rng = np.random.default_rng(0)
    img = np.exp(rng.normal(0, 1.5, (23, 37, 3))).astype(np.float32)
    img[0, 0] = 0.0
    img[1, 1] = (1e-6, 2e4, 3.0)
    return img


def test_exr_round_trip_float_and_half(tmp_path, hdr_image):
    p = tmp_path / "a.exr"
    write_image(p, hdr_image)
    back = read_image(p)
    assert back.dtype == np.float32 and back.shape == hdr_image.shape
    assert np.array_equal(back, hdr_image)
    write_image(p, hdr_image, half=True)
    np.testing.assert_allclose(read_image(p), hdr_image.astype(np.float16), rtol=0)
    np.testing.assert_allclose(read_image(p), hdr_image, rtol=1e-3, atol=1e-7)  # subnormal halves


def test_exr_channel_layouts(tmp_path):
    import OpenEXR

    y = np.linspace(0, 2, 12, dtype=np.float32).reshape(3, 4)
    OpenEXR.File({}, {"Y": y}).write(str(tmp_path / "y.exr"))
    assert np.array_equal(read_image(tmp_path / "y.exr"), np.repeat(y[:, :, None], 3, 2))
    rgba = np.random.default_rng(1).random((3, 4, 4)).astype(np.float16)
    OpenEXR.File({}, {"RGBA": rgba}).write(str(tmp_path / "rgba.exr"))
    np.testing.assert_array_equal(read_image(tmp_path / "rgba.exr"), rgba[:, :, :3].astype(np.float32))
    OpenEXR.File({}, {"diffuse.R": y, "diffuse.G": 2 * y, "diffuse.B": 3 * y}).write(
        str(tmp_path / "layer.exr"))
    np.testing.assert_array_equal(read_image(tmp_path / "layer.exr"), np.stack([y, 2 * y, 3 * y], -1))


def _rgbe_tolerance(img):
    # RGBE keeps 8 mantissa bits of the pixel's largest channel
    return np.max(img, axis=-1, keepdims=True) / 128 + 1e-30


def test_hdr_round_trip(tmp_path, hdr_image):
    p = tmp_path / "a.hdr"
    write_image(p, hdr_image)
    back = read_image(p)
    assert back.shape == hdr_image.shape
    assert np.all(np.abs(back - hdr_image) <= _rgbe_tolerance(hdr_image))
    assert np.all(back[0, 0] == 0)


def _rle_channel(b: bytes) -> bytes:
    out, i, n = bytearray(), 0, len(b)
    while i < n:
        j = i
        while j < n and j - i < 127 and b[j] == b[i]:
            j += 1
        if j - i >= 3:
            out += bytes((128 + j - i, b[i]))
            i = j
            continue
        j = i
        while j < n and j - i < 128 and not (j + 2 < n and b[j] == b[j + 1] == b[j + 2]):
            j += 1
        out += bytes((j - i,)) + b[i:j]
        i = j
    return bytes(out)


def _rgbe_bytes(img):
    m = img.max(-1)
    mant, ex = np.frexp(m)
    scale = np.where(m > 0, mant * 256 / np.where(m > 0, m, 1), 0)
    rgb = np.floor(img * scale[..., None]).astype(np.uint8)
    e = np.where(m > 0, ex + 128, 0).astype(np.uint8)
    return np.concatenate([rgb, e[..., None]], -1)


def test_hdr_rle_and_orientation(tmp_path):
    h, w = 9, 40
    img = np.zeros((h, w, 3), np.float32)
    img[:, :20] = 1.5  # long runs
    img[:, 20:] = np.random.default_rng(2).random((h, 20, 3)) + 0.1  # literals
    img[4, 3] = 7.0
    px = _rgbe_bytes(img)
    body = bytearray()
    for y in range(h):
        body += bytes((2, 2, w >> 8, w & 255))
        for c in range(4):
            body += _rle_channel(px[y, :, c].tobytes())
    head = b"#?RADIANCE\n# a comment\nFORMAT=32-bit_rle_rgbe\nEXPOSURE=1.0\n\n"
    (tmp_path / "rle.hdr").write_bytes(head + f"-Y {h} +X {w}\n".encode() + body)
    back = read_image(tmp_path / "rle.hdr")
    assert np.all(np.abs(back - img) <= _rgbe_tolerance(img))
    # bottom-to-top (+Y) flat file
    flat = px[::-1].tobytes()
    (tmp_path / "up.hdr").write_bytes(b"#?RGBE\n\n" + f"+Y {h} +X {w}\n".encode() + flat)
    np.testing.assert_array_equal(read_image(tmp_path / "up.hdr"), back)
    # column-major (-X ... is not common, but legal): +X w -Y h stores columns
    cols = px.transpose(1, 0, 2).tobytes()
    (tmp_path / "cols.hdr").write_bytes(b"#?RGBE\n\n" + f"+X {w} -Y {h}\n".encode() + cols)
    np.testing.assert_array_equal(read_image(tmp_path / "cols.hdr"), back)


def test_pfm_round_trip_and_both_endiannesses(tmp_path, hdr_image):
    p = tmp_path / "a.pfm"
    write_image(p, hdr_image)
    assert np.array_equal(read_image(p), hdr_image)
    grey = hdr_image[:, :, 1]
    write_image(p, grey)
    assert p.read_bytes().startswith(b"Pf")
    assert np.array_equal(read_image(p), np.repeat(grey[:, :, None], 3, 2))
    # big-endian colour file with scale 2, written by hand, bottom row first
    img = np.arange(2 * 3 * 3, dtype=np.float32).reshape(2, 3, 3)
    data = b"PF\n3 2\n2.0\n" + img[::-1].astype(">f4").tobytes()
    (tmp_path / "be.pfm").write_bytes(data)
    assert np.array_equal(read_image(tmp_path / "be.pfm"), 2 * img)
    # top row is row 0
    assert read_image(tmp_path / "be.pfm")[0, 0, 0] == 0


def test_png8_write_read_is_linear_as_stored(tmp_path):
    img = np.array([[[0.0, 0.5, 1.0], [2.0, -1.0, 0.25]]], np.float32)
    write_image(tmp_path / "a.png", img)
    back = read_image(tmp_path / "a.png")
    np.testing.assert_allclose(back, np.round(np.clip(img, 0, 1) * 255) / 255, atol=1e-7)


def test_pillow_formats(tmp_path):
    from PIL import Image

    a = (np.arange(4 * 5 * 3) * 3 % 256).astype(np.uint8).reshape(4, 5, 3)
    for ext in ("tga", "bmp"):
        Image.fromarray(a).save(tmp_path / f"a.{ext}")
        np.testing.assert_allclose(read_image(tmp_path / f"a.{ext}"), a / 255.0, atol=1e-7)
    Image.fromarray(a).save(tmp_path / "a.jpg", quality=95)
    assert np.max(np.abs(read_image(tmp_path / "a.jpg") - a / 255.0)) < 0.2
    g16 = (np.arange(20, dtype=np.uint16) * 3000).reshape(4, 5)
    Image.fromarray(g16).save(tmp_path / "g16.png")
    np.testing.assert_allclose(read_image(tmp_path / "g16.png")[:, :, 0], g16 / 65535.0, atol=1e-7)


def _png_chunk(kind, data):
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))


def _png16(img16, ctype):
    """A 16-bit PNG using every filter type (row y gets filter y % 5)."""
    h, w, c = img16.shape
    raw = img16.astype(">u2").view(np.uint8).reshape(h, w * c * 2).astype(np.int32)
    bpp = 2 * c
    rows = []
    prior = np.zeros(w * c * 2, np.int32)
    for y in range(h):
        cur = raw[y]
        left = np.concatenate([np.zeros(bpp, np.int32), cur[:-bpp]])
        upleft = np.concatenate([np.zeros(bpp, np.int32), prior[:-bpp]])
        t = y % 5
        if t == 0:
            pred = 0
        elif t == 1:
            pred = left
        elif t == 2:
            pred = prior
        elif t == 3:
            pred = (left + prior) >> 1
        else:
            pa, pb, pc = np.abs(prior - upleft), np.abs(left - upleft), np.abs(left + prior - 2 * upleft)
            pred = np.where((pa <= pb) & (pa <= pc), left, np.where(pb <= pc, prior, upleft))
        rows.append(bytes((t,)) + ((cur - pred) & 255).astype(np.uint8).tobytes())
        prior = cur
    ihdr = struct.pack(">IIBBBBB", w, h, 16, ctype, 0, 0, 0)
    return (b"\x89PNG\r\n\x1a\n" + _png_chunk(b"IHDR", ihdr)
            + _png_chunk(b"IDAT", zlib.compress(b"".join(rows))) + _png_chunk(b"IEND", b""))


def test_png16_colour_keeps_16_bits(tmp_path):
    rng = np.random.default_rng(4)
    rgb = rng.integers(0, 65536, (11, 13, 3)).astype(np.uint16)
    rgb[:, :6] = 40000  # smooth part
    (tmp_path / "rgb16.png").write_bytes(_png16(rgb, 2))
    np.testing.assert_allclose(read_image(tmp_path / "rgb16.png"), rgb / 65535.0, atol=1e-7)
    rgba = np.concatenate([rgb, rgb[:, :, :1]], -1)
    (tmp_path / "rgba16.png").write_bytes(_png16(rgba, 6))
    np.testing.assert_allclose(read_image(tmp_path / "rgba16.png"), rgb / 65535.0, atol=1e-7)
    # cross-check with Pillow's 8-bit view of the same file
    from PIL import Image

    with Image.open(tmp_path / "rgb16.png") as im:
        eight = np.asarray(im.convert("RGB"), np.float32)
    assert np.max(np.abs(read_image(tmp_path / "rgb16.png") * 255 - eight)) <= 1.0


@pytest.mark.parametrize("name,content", [
    ("bad.exr", b"v/1\x01" + b"garbage" * 20),
    ("bad2.exr", b"not an exr at all"),
    ("bad.hdr", b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 10 +X 10\n\x01\x02"),
    ("rle.hdr", b"#?RADIANCE\n\n-Y 2 +X 10\n\x02\x02\x00\x0a\x8f\x01"),
    ("noheader.hdr", b"P6 garbage"),
    ("xyze.hdr", b"#?RADIANCE\nFORMAT=32-bit_rle_xyze\n\n-Y 1 +X 1\n\x80\x80\x80\x80"),
    ("bad.pfm", b"PF\n10 10\n-1\n\x00\x00"),
    ("bad2.pfm", b"P6\n1 1\n255\n\x00\x00\x00"),
    ("bad.png", b"not a png"),
    ("trunc.png", _png16(np.zeros((4, 4, 3), np.uint16), 2)[:60]),
    ("bad.jpg", b"\xff\xd8\xff garbage"),
    ("a.xyz", b""),
])
def test_bad_files_raise_scene_error(tmp_path, name, content):
    p = tmp_path / name
    p.write_bytes(content)
    with pytest.raises(SceneError) as info:
        read_image(p)
    assert info.value.loc is not None and info.value.loc.file == str(p)
    assert info.value.message


def test_missing_file_and_bad_writes(tmp_path):
    with pytest.raises(SceneError, match="not found"):
        read_image(tmp_path / "nope.exr")
    with pytest.raises(SceneError):
        write_image(tmp_path / "a.hdr", np.zeros((3, 3, 2)))
    with pytest.raises(SceneError):
        write_image(tmp_path / "a.tiff", np.zeros((3, 3, 3)))
    with pytest.raises(SceneError):
        write_image(tmp_path / "no" / "dir" / "a.exr", np.zeros((3, 3, 3)))


# ---------------------------------------------------------------------------
# orientations: the formats' light frames and Mitsuba 3's rows
# ---------------------------------------------------------------------------


def test_mitsuba_frame_is_an_exact_reflection():
    """FRAMES["mitsuba-3"] maps Mitsuba's light space to the canonical one
    with no resampling: the (u, v) Mitsuba computes (mitsuba3
    src/emitters/envmap.cpp direction_to_uv: atan2(x, -z)/2pi, acos(y)/pi)
    equal the canonical (u, v) of the mapped direction."""
    F = E.FRAMES["mitsuba-3"][:3, :3]
    assert np.array_equal(F @ F.T, np.eye(3)) and round(np.linalg.det(F)) == -1
    rng = np.random.default_rng(3)
    m = rng.normal(size=(5000, 3))
    m /= np.linalg.norm(m, axis=-1, keepdims=True)
    u_mi = np.mod(np.arctan2(m[:, 0], -m[:, 2]) / (2 * math.pi), 1.0)
    v_mi = np.arccos(m[:, 1]) / math.pi
    u, v = direction_to_equirect_uv(m @ F.T)
    np.testing.assert_allclose(np.stack([u, v]), np.stack([u_mi, v_mi]), atol=1e-12)
    np.testing.assert_allclose(E.mitsuba_uv_to_direction(u_mi, v_mi), m, atol=1e-12)
    R = np.eye(4)  # any light-to-world: `for` and `from` are inverse
    R[:3, :3] = np.linalg.qr(rng.normal(size=(3, 3)))[0]
    np.testing.assert_allclose(E.light_to_world_from("mitsuba-3", E.light_to_world_for("mitsuba-3", R)), R,
                               atol=1e-12)


def test_mitsuba_reader_and_writer_use_the_same_frame():
    from sceneport.formats.mitsuba import read as MR, write as MW
    np.testing.assert_array_equal(MW.ENV_A, E.FRAMES["mitsuba-3"])
    np.testing.assert_array_equal(MR.ENV_A, E.FRAMES["mitsuba-3"])


def _mitsuba():
    mi = pytest.importorskip("mitsuba", reason="Mitsuba 3 (pip install mitsuba) is the reference")
    mi.set_variant("scalar_rgb")
    return mi


def _mitsuba_eval(mi, path, directions, to_world=None):
    env = mi.load_dict({"type": "envmap", "filename": str(path),
                        **({"to_world": mi.ScalarTransform4f(to_world.tolist())} if to_world is not None else {})})
    out = []
    for d in directions:
        si = mi.SurfaceInteraction3f()
        si.wi = mi.Vector3f(*(-np.asarray(d, float)))
        out.append(env.eval(si)[0])
    return np.array(out)


def test_mitsuba3_reads_row_j_at_theta_pi_j_over_h_minus_1(tmp_path):
    """The fact `equirect_to_mitsuba3` rests on, asked of Mitsuba 3 itself: a
    map whose value is its row index reads theta/pi * (h - 1) at polar
    angle theta (pbrt would read theta/pi * h - 0.5)."""
    mi = _mitsuba()
    h, w = 16, 32
    write_image(tmp_path / "rows.exr", np.repeat(np.arange(h, dtype=np.float32)[:, None], w, 1))
    theta = np.radians([0.0, 5.0, 30.0, 60.0, 90.0, 150.0, 180.0])
    dirs = np.stack([np.sin(theta), np.cos(theta), np.zeros_like(theta)], -1)  # Mitsuba: +y up
    np.testing.assert_allclose(_mitsuba_eval(mi, tmp_path / "rows.exr", dirs), theta / math.pi * (h - 1),
                               atol=2e-3)


def test_converted_map_shows_the_canonical_radiance_in_mitsuba3(tmp_path):
    """A smooth canonical map (pbrt rows), converted with
    `equirect_to_mitsuba3` and given `light_to_world_for("mitsuba-3", I)`,
    evaluates in Mitsuba 3 to the canonical radiance in every direction
    (measured with 400 directions: mean error 0.10%, max 1.3% within 8
    degrees of a pole, where pbrt's reading is itself clamped to the first
    row's centre, 0.5% elsewhere); the map copied as it is: mean 0.70%, max
    2.7%."""
    mi = _mitsuba()
    h, w = 32, 64
    f = lambda p: 1.0 + 0.5 * p[..., 0] + 0.3 * p[..., 1] + 0.4 * p[..., 2] ** 2  # noqa: E731
    canonical = f(_equirect_centres(h, w))[..., None].repeat(3, -1).astype(np.float32)
    write_image(tmp_path / "m.exr", E.equirect_to_mitsuba3(canonical))
    write_image(tmp_path / "raw.exr", canonical)
    rng = np.random.default_rng(8)
    d = rng.normal(size=(400, 3))
    d /= np.linalg.norm(d, axis=-1, keepdims=True)
    to_world = E.light_to_world_for("mitsuba-3", np.eye(4))
    want = f(d)
    got = _mitsuba_eval(mi, tmp_path / "m.exr", d, to_world)
    raw = _mitsuba_eval(mi, tmp_path / "raw.exr", d, to_world)
    err, raw_err = np.abs(got / want - 1), np.abs(raw / want - 1)
    assert err.max() < 0.02 and err.mean() < 2e-3, (err.max(), err.mean())
    assert raw_err.mean() > 4 * err.mean()


def test_mitsuba3_rows_keep_power_constants_and_round_trip(smooth_equirect):
    """Both ways the power (as each renderer reads its map) is kept, a
    constant map stays the same constant, and the round trip of a smooth
    256x128 map loses less than 0.1% on average (measured 1e-4 mean, 0.5% max
    in the pole rows, where linear interpolation between rows cannot follow
    a function of theta exactly)."""
    c = np.full((16, 32, 3), (0.7, 1.5, 3.0), np.float32)
    assert np.array_equal(E.equirect_to_mitsuba3(c), c)
    assert np.array_equal(E.mitsuba3_to_equirect(c), c)
    mi_map = E.equirect_to_mitsuba3(smooth_equirect)
    np.testing.assert_allclose(env_power(mi_map, "mitsuba3"), env_power(smooth_equirect, "equirect"), rtol=1e-6)
    back = E.mitsuba3_to_equirect(mi_map)
    np.testing.assert_allclose(env_power(back, "equirect"), env_power(smooth_equirect, "equirect"), rtol=1e-6)
    rel = np.abs(back / smooth_equirect - 1)
    assert rel.mean() < 1e-3 and rel.max() < 1e-2, (rel.mean(), rel.max())
    assert np.allclose(env_power(np.ones((9, 18)), "mitsuba3"), 4 * math.pi)
    with pytest.raises(ValueError):
        E.equirect_to_mitsuba3(np.ones((2, 4, 3)))
