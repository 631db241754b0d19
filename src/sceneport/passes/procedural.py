"""Procedural textures across pbrt-v3/v4, LuxCore and LuxRender v1: one table.

A `T.ProceduralTexture` keeps its source's type name and parameter names; its
values are parsed (ints, floats, `RGB`, `TextureRef`). This module translates
between the three vocabularies through canonical names (`SPECS`), and writes
a constant (the texture's computed mean) for targets with no noise textures.

Facts, checked in the renderers' sources:

- Noise is the same everywhere: Perlin's improved noise with the same 256-entry
  permutation table (compared entry by entry: pbrt-v3 core/texture.cpp,
  pbrt-v4 util/noise.cpp, LuxCore slg/textures/texture.cpp), the weight
  6t^5 - 15t^4 + 10t^3, the same gradient choice. FBm and Turbulence sum
  octaves with lambda *= 1.99 and o *= omega (roughness) in all of them.
- One difference: pbrt-v3/v4 and LuxRender v1 band-limit the octaves by the
  pixel footprint (pbrt-v3 FBm: n = clamp(-1 - log2(len2)/2, 0, octaves);
  Turbulence adds 0.2 for each clamped octave); LuxCore sums every octave
  (texture.cpp FBm). Same pattern; LuxCore keeps detail pbrt filters out.
- The solid (3D) textures look up p_tex = W @ p_world, with W:
  pbrt-v3: the CTM at the Texture directive itself (api.cpp pbrtTexture gives
  curTransform[0] to IdentityMapping3D as its WorldToTexture);
  pbrt-v4: the inverse of the CTM (textures.cpp TextureMapping3D::Create);
  LuxCore `globalmapping3d`: `transformation` (mapping.cpp); its default
  mapping is `uvmapping3d`, p_tex = (u, v, 0) (parsetextures.cpp);
  LuxRender v1 "global": CTM . S(1/scale) . Rx Ry Rz(rotate) . T(-translate)
  (core/texture.cpp Apply3DTextureMappingOptions).
  The model keeps W in `mapping.transform` with `mapping.kind == "3d"`.
- marble: mmp/pbrt-v3 clamps the spline segment with `min(1, floor(t*6))`
  (textures/marble.h), so its colours differ from rs_pbrt, pbrt-v4
  (`min(floor(t*6), 5)`), LuxCore and LuxRender v1 for t > 1/3.
- dots: pbrt and LuxRender v1 swap "inside" and "outside" (see SPECS).
- bilerp: LuxCore's has no mapping and weights texture01 at its own v = 1,
  which is the model's v = 0 (LuxCore's v runs top-down; slg/textures/bilerp.cpp).
- pbrt-v4 has no `uv` texture; `directionmix` (v4) and `ptex` have no
  equivalent elsewhere.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..scene import textures as T
from ..scene.spectra import RGB

@dataclass(frozen=True)
class Param:
    canon: str
    kind: str  # "int", "float", or "value" (a float/colour or a texture)
    defaults: tuple  # its default in pbrt, LuxCore, LuxRender v1
    names: tuple[str, str, str]  # its name in pbrt, LuxCore, LuxRender v1


def _same(canon, kind, default):
    return Param(canon, kind, (default,) * 3, (canon,) * 3)


_OCTAVES = (_same("octaves", "int", 8), _same("roughness", "float", 0.5))


@dataclass(frozen=True)
class Spec:
    canon: str
    solid: bool  # looked up in 3D space (else through a 2D uv mapping)
    names: tuple  # its type name in pbrt-v3, pbrt-v4, LuxCore, LuxRender v1 (None: absent)
    params: tuple = ()
    colour: bool = False  # a colour texture only (marble, uv)


SPECS = {s.canon: s for s in (
    # pbrt-v3 textures/fbm.cpp, wrinkled.cpp, windy.cpp, marble.cpp, dots.cpp,
    # bilerp.cpp, uv.cpp; pbrt-v4 textures.cpp; LuxCore parsetextures.cpp;
    # LuxRender v1 textures/*.cpp: the same names and defaults, except bilerp's.
    Spec("fbm", True, ("fbm", "fbm", "fbm", "fbm"), _OCTAVES),
    Spec("wrinkled", True, ("wrinkled", "wrinkled", "wrinkled", "wrinkled"), _OCTAVES),
    Spec("windy", True, ("windy", "windy", "windy", "windy")),
    Spec("marble", True, ("marble", "marble", "marble", "marble"),
         _OCTAVES + (_same("scale", "float", 1.0), _same("variation", "float", 0.2)), colour=True),
    # dots: pbrt-v3 and v4 (textures/dots.cpp, textures.cpp) and LuxRender v1
    # (textures/dots.h) pass "inside" to the constructor's outsideDot: their
    # "inside" colours the ground, "outside" the dots (rendered so by rs_pbrt).
    # LuxCore (parsetextures.cpp) means what it says. Canonical: what is inside the dots.
    Spec("dots", False, ("dots", "dots", "dots", "dots"),
         (Param("inside", "value", (0.0, 1.0, 0.0), ("outside", "inside", "outside")),
          Param("outside", "value", (1.0, 0.0, 1.0), ("inside", "outside", "inside")))),
    Spec("bilerp", False, ("bilerp", "bilerp", "bilerp", "bilerp"), tuple(
        Param(f"v{c}", "value", (d,) * 3, (f"v{c}", f"texture{c}", f"v{c}"))
        for c, d in (("00", 0.0), ("01", 1.0), ("10", 0.0), ("11", 1.0)))),
    Spec("uv", False, ("uv", None, "uv", "uv"), colour=True),
)}

_COLUMN = {"pbrt-v3": 0, "pbrt-v4": 1, "luxcore": 2, "luxrender": 3}
_PARAM_COLUMN = {"pbrt-v3": 0, "pbrt-v4": 0, "luxcore": 1, "luxrender": 2}

# LuxCore's bilerp corners are named in its own v direction: model corner -> LuxCore corner.
_LUXCORE_CORNER = {"v00": "v01", "v01": "v00", "v10": "v11", "v11": "v10"}


def spec_of(fmt: str, type_name: str) -> Spec | None:
    col = _COLUMN.get(fmt)
    if col is None:
        return None
    for s in SPECS.values():
        if s.names[col] == type_name:
            return s
    return None


def type_name(spec: Spec, fmt: str) -> str | None:
    return spec.names[_COLUMN[fmt]]


def param_name(p: Param, fmt: str) -> str:
    return p.names[_PARAM_COLUMN[fmt]]


def param_default(p: Param, fmt: str):
    return p.defaults[_PARAM_COLUMN[fmt]]


@dataclass
class Neutral:
    """A procedural texture in canonical names, every parameter present."""

    spec: Spec
    params: dict
    mapping: T.UVMapping  # kind "3d" with W in `transform` for solid textures


def neutral(tex: T.ProceduralTexture) -> Neutral | None:
    """`tex` in canonical terms, or None when this table does not know it."""
    spec = spec_of(tex.source_format, tex.type)
    if spec is None:
        return None
    params = {}
    for p in spec.params:
        name = param_name(p, tex.source_format)
        if tex.source_format == "luxcore" and spec.canon == "bilerp":
            name = param_name(next(q for q in spec.params if q.canon == _LUXCORE_CORNER[p.canon]), "luxcore")
        params[p.canon] = tex.params.get(name, param_default(p, tex.source_format))
    return Neutral(spec, params, tex.mapping)


def translate(tex: T.ProceduralTexture, fmt: str) -> tuple[str, dict, T.UVMapping] | None:
    """(type name, {parameter name in `fmt`: value}, mapping) of `tex` for the
    format `fmt`, or None when `fmt` has no such texture."""
    if tex.source_format == fmt:
        return tex.type, dict(tex.params), tex.mapping
    n = neutral(tex)
    if n is None or type_name(n.spec, fmt) is None:
        return None
    params = {}
    for p in n.spec.params:
        canon = _LUXCORE_CORNER[p.canon] if fmt == "luxcore" and n.spec.canon == "bilerp" else p.canon
        q = next(q for q in n.spec.params if q.canon == canon)
        params[param_name(q, fmt)] = n.params[p.canon]
    return type_name(n.spec, fmt), params, n.mapping


def solid_w2t(mapping: T.UVMapping) -> np.ndarray:
    """W (p_tex = W @ p_world) of a solid texture's mapping."""
    w = getattr(mapping, "transform", None)
    return np.eye(4) if w is None else np.asarray(w, dtype=np.float64)


def solid_mapping(w2t) -> T.UVMapping:
    return T.UVMapping(kind="3d", transform=np.asarray(w2t, dtype=np.float64))


def luxcore_uv_mapping(m: T.UVMapping) -> tuple[tuple[float, float], tuple[float, float]]:
    """LuxCore `uvmapping2d` (uvscale, uvdelta) giving the model's mapped
    (s, t) from LuxCore's uv, whose v = 1 - the model's v (the mesh readers
    and writers flip it): t = sv*(1 - v_lux) + dv."""
    return (m.su, -m.sv), (m.du, m.sv + m.dv)


def model_uv_mapping(uvscale, uvdelta) -> T.UVMapping:
    """The inverse of `luxcore_uv_mapping`."""
    return T.UVMapping(su=uvscale[0], sv=-uvscale[1], du=uvdelta[0], dv=uvdelta[1] + uvscale[1])


# ------------------------------------------------------------------ evaluation
# Used to compute the mean a target with no noise texture gets; a float
# implementation of the definitions above (all octaves, as LuxCore).

_PERM = np.array([
    151, 160, 137, 91, 90, 15, 131, 13, 201, 95, 96, 53, 194, 233, 7, 225, 140, 36, 103, 30, 69, 142, 8, 99,
    37, 240, 21, 10, 23, 190, 6, 148, 247, 120, 234, 75, 0, 26, 197, 62, 94, 252, 219, 203, 117, 35, 11, 32,
    57, 177, 33, 88, 237, 149, 56, 87, 174, 20, 125, 136, 171, 168, 68, 175, 74, 165, 71, 134, 139, 48, 27,
    166, 77, 146, 158, 231, 83, 111, 229, 122, 60, 211, 133, 230, 220, 105, 92, 41, 55, 46, 245, 40, 244,
    102, 143, 54, 65, 25, 63, 161, 1, 216, 80, 73, 209, 76, 132, 187, 208, 89, 18, 169, 200, 196, 135, 130,
    116, 188, 159, 86, 164, 100, 109, 198, 173, 186, 3, 64, 52, 217, 226, 250, 124, 123, 5, 202, 38, 147,
    118, 126, 255, 82, 85, 212, 207, 206, 59, 227, 47, 16, 58, 17, 182, 189, 28, 42, 223, 183, 170, 213,
    119, 248, 152, 2, 44, 154, 163, 70, 221, 153, 101, 155, 167, 43, 172, 9, 129, 22, 39, 253, 19, 98, 108,
    110, 79, 113, 224, 232, 178, 185, 112, 104, 218, 246, 97, 228, 251, 34, 242, 193, 238, 210, 144, 12,
    191, 179, 162, 241, 81, 51, 145, 235, 249, 14, 239, 107, 49, 192, 214, 31, 181, 199, 106, 157, 184, 84,
    204, 176, 115, 121, 50, 45, 127, 4, 150, 254, 138, 236, 205, 93, 222, 114, 67, 29, 24, 72, 243, 141,
    128, 195, 78, 66, 215, 61, 156, 180], dtype=np.int64)  # Perlin's table, as in every renderer above
_PERM2 = np.concatenate([_PERM, _PERM])


def _grad(h, dx, dy, dz):
    h = h & 15
    u = np.where((h < 8) | (h == 12) | (h == 13), dx, dy)
    v = np.where((h < 4) | (h == 12) | (h == 13), dy, dz)
    return np.where(h & 1, -u, u) + np.where(h & 2, -v, v)


def noise(p: np.ndarray) -> np.ndarray:
    """Perlin noise at points p (..., 3)."""
    p = np.asarray(p, dtype=np.float64)
    i = np.floor(p).astype(np.int64)
    d = p - i
    i &= 255
    ix, iy, iz = i[..., 0], i[..., 1], i[..., 2]
    dx, dy, dz = d[..., 0], d[..., 1], d[..., 2]

    def g(a, b, c):
        return _grad(_PERM2[_PERM2[_PERM2[ix + a] + iy + b] + iz + c], dx - a, dy - b, dz - c)

    w = 6 * d ** 5 - 15 * d ** 4 + 10 * d ** 3
    wx, wy, wz = w[..., 0], w[..., 1], w[..., 2]
    lerp = lambda t, a, b: (1 - t) * a + t * b  # noqa: E731
    y0 = lerp(wy, lerp(wx, g(0, 0, 0), g(1, 0, 0)), lerp(wx, g(0, 1, 0), g(1, 1, 0)))
    y1 = lerp(wy, lerp(wx, g(0, 0, 1), g(1, 0, 1)), lerp(wx, g(0, 1, 1), g(1, 1, 1)))
    return lerp(wz, y0, y1)


def fbm(p, omega: float, octaves: int, turbulence: bool = False) -> np.ndarray:
    total, lam, o = 0.0, 1.0, 1.0
    for _ in range(int(octaves)):
        n = noise(lam * np.asarray(p))
        total = total + o * (np.abs(n) if turbulence else n)
        lam *= 1.99
        o *= omega
    return total


_MARBLE = np.array([[.58, .58, .6], [.58, .58, .6], [.58, .58, .6], [.5, .5, .5], [.6, .59, .58],
                    [.58, .58, .6], [.58, .58, .6], [.2, .2, .33], [.58, .58, .6]])


def marble(p, octaves: int, omega: float, scale: float, variation: float) -> np.ndarray:
    """Marble colours (..., 3): a cubic Bezier through the colour table
    (LuxCore marble.cpp, pbrt-v4 textures.cpp)."""
    p = np.asarray(p) * scale
    t = 0.5 + 0.5 * np.sin(p[..., 1] + variation * fbm(p, omega, octaves))
    nseg = len(_MARBLE) - 3
    first = np.clip(np.floor(t * nseg).astype(int), 0, nseg - 1)
    t = (t * nseg - first)[..., None]
    c = [_MARBLE[first + k] for k in range(4)]
    bez = ((1 - t) ** 3 * c[0] + 3 * (1 - t) ** 2 * t * c[1] + 3 * (1 - t) * t ** 2 * c[2] + t ** 3 * c[3])
    return 1.5 * bez


def windy(p) -> np.ndarray:
    p = np.asarray(p)
    return np.abs(fbm(0.1 * p, 0.5, 3)) * fbm(p, 0.5, 6)


def solid_value(n: Neutral, p) -> np.ndarray:
    """A solid texture's value at texture-space points p (..., 3): float
    textures (...,), marble (..., 3)."""
    c = n.spec.canon
    if c == "fbm":
        return fbm(p, n.params["roughness"], n.params["octaves"])
    if c == "wrinkled":
        return fbm(p, n.params["roughness"], n.params["octaves"], turbulence=True)
    if c == "windy":
        return windy(p)
    if c == "marble":
        return marble(p, n.params["octaves"], n.params["roughness"], n.params["scale"], n.params["variation"])
    raise ValueError(c)


def mean_value(n: Neutral, samples: int = 20000) -> float | RGB:
    """The mean of a solid texture's non-negative part over texture space
    (fixed points in a 64^3 box, so that output is reproducible). fbm is
    negative half the time; materials clamp reflectances at 0 (pbrt-v3
    materials/matte.cpp `Kd->Evaluate(*si).Clamp()`, LuxCore matte.cpp
    `Clamp(0, 1)`), so the clamped mean is what a surface shows."""
    p = np.random.default_rng(1).uniform(0.0, 64.0, (samples, 3))
    v = np.maximum(solid_value(n, p), 0.0)
    if v.ndim == 2:
        m = v.mean(axis=0)
        return RGB(*(round(float(x), 4) for x in m))
    return round(float(v.mean()), 4)


# ------------------------------------------------------------------ fallbacks

def _kept_value(params: dict, name: str, default):
    """A value kept verbatim as ``"type name" -> values`` (pbrt, LuxRender)."""
    for key, vals in params.items():
        parts = key.split()
        if len(parts) == 2 and parts[1] == name:
            if parts[0] == "texture":
                return T.TextureRef(str(vals[0]))
            if parts[0] in ("rgb", "color") and len(vals) == 3:
                return RGB(*(float(x) for x in vals))
            if parts[0] == "float":
                return float(vals[0])
    return params.get(name, default)


def fallback(tex: T.ProceduralTexture, fmt: str) -> tuple[T.Texture, str, str] | None:
    """What a target `fmt` (a format name, e.g. ``mitsuba-3``) that cannot
    hold `tex` gets instead: (texture, diagnostic code, message), or None when
    there is nothing better than the writer's own fallback."""
    what = f"{tex.source_format} procedural '{tex.type}'"
    if tex.type == "directionmix" and tex.source_format == "pbrt-v4":
        # pbrt-v4 textures.cpp DirectionMixTexture: |dot(n, dir)| * tex1 + (1 - |dot|) * tex2;
        # |dot| averages 1/2 over the directions of a hemisphere.
        t1 = _kept_value(tex.params, "tex1", 0.0)
        t2 = _kept_value(tex.params, "tex2", 1.0)
        return (T.MixTexture(tex.name, tex.kind, tex1=t2, tex2=t1, amount=0.5), "approximated",
                f"{what} (weighted by the normal's direction) written as an even mix of its two textures")
    n = neutral(tex)
    if n is None:
        return None
    if n.spec.canon == "uv" and fmt == "pbrt-v4":
        corners = {"v00": RGB(0, 0, 0), "v01": RGB(0, 1, 0), "v10": RGB(1, 0, 0), "v11": RGB(1, 1, 0)}
        return (T.ProceduralTexture(tex.name, tex.kind, type="bilerp", source_format="pbrt-v4", params=corners,
                                    mapping=n.mapping), "approximated",
                f"{what} written as pbrt-v4 bilerp (r = u, g = v): exact for uv in [0, 1), it does not repeat")
    if n.spec.solid:
        mean = mean_value(n)
        if tex.kind == "float" and isinstance(mean, RGB):
            mean = round((mean.r + mean.g + mean.b) / 3, 4)
        return (T.ConstantTexture(tex.name, tex.kind, value=mean), "approximated",
                f"{what}: {fmt} has no solid noise texture, and 3D noise cannot be baked into uv exactly; "
                f"its mean {mean} (of its non-negative part) is written")
    return None


# ------------------------------------------------------------------ baking

def _constant_rgb(v) -> np.ndarray | None:
    if isinstance(v, (int, float)):
        return np.full(3, float(v))
    if isinstance(v, RGB):
        return np.array(v.as_tuple(), dtype=np.float64)
    return None  # a texture: not baked


def dots_inside(s: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Whether mapped (s, t) is inside a dot (pbrt-v3 textures/dots.h, LuxCore
    dots.cpp: the same cells, radius 0.35, shifts from 2D noise at z = 0.5)."""
    sc, tc = np.floor(s + 0.5), np.floor(t + 0.5)

    def n2(x, y):
        return noise(np.stack([x, y, np.full_like(x, 0.5)], -1))

    radius, shift = 0.35, 0.5 - 0.35
    s0 = sc + shift * n2(sc + 1.5, tc + 2.8)
    t0 = tc + shift * n2(sc + 4.5, tc + 9.8)
    return (n2(sc + 0.5, tc + 0.5) > 0) & ((s - s0) ** 2 + (t - t0) ** 2 < radius * radius)


def bake_planar(tex: T.ProceduralTexture, size: int = 256) -> np.ndarray | None:
    """A uv-mapped procedural (dots, bilerp, uv) with constant parameters as
    an image (size, size, 3) over the shape's uv square, row 0 at v = 1 (the
    model's uv (0, 0) is an image's bottom left); None when it cannot be."""
    n = neutral(tex)
    if n is None or n.spec.solid:
        return None
    m = n.mapping
    if m.kind != "uv":
        return None
    c = (np.arange(size) + 0.5) / size
    u, v = np.meshgrid(c, c[::-1])
    s, t = m.su * u + m.du, m.sv * v + m.dv  # LuxCore's bilerp has no mapping: the identity
    if n.spec.canon == "uv":  # pbrt-v3 textures/uv.cpp, LuxCore uv.cpp: (frac s, frac t, 0)
        return np.stack([s - np.floor(s), t - np.floor(t), np.zeros_like(s)], -1).astype(np.float32)
    vals = {k: _constant_rgb(x) for k, x in n.params.items()}
    if any(x is None for x in vals.values()):
        return None
    if n.spec.canon == "dots":
        inside = dots_inside(s, t)[..., None]
        return np.where(inside, vals["inside"], vals["outside"]).astype(np.float32)
    # bilerp (pbrt-v3 textures/bilerp.h): (1-s)(1-t) v00 + (1-s)t v01 + s(1-t) v10 + st v11
    if tex.source_format == "luxcore":  # LuxCore bilerp.cpp wraps uv into [0, 1)
        s, t = s - np.floor(s), t - np.floor(t)
    s, t = s[..., None], t[..., None]
    out = ((1 - s) * (1 - t) * vals["v00"] + (1 - s) * t * vals["v01"] + s * (1 - t) * vals["v10"]
           + s * t * vals["v11"])
    return out.astype(np.float32)
