"""Pass: sun and sky lights baked for a target with no sky (pbrt).

A `SkyLight` becomes an `EnvironmentLight` whose in-memory image
(`EnvironmentLight.image`; equirect, or pbrt-v4's equal-area square for
pbrt-v4, evaluated there directly) is the same model over the sphere (sun
disk excluded); a `SunLight` becomes a `DistantLight` toward the sun whose
irradiance is the sun disk's (assets/sky.py has the models, their data and
their units). Brightness is kept: the baked sky radiance is the model's,
pixel by pixel (2x2 samples per pixel, averaged), and the distant light
carries the disk's total irradiance.

What changes, and is reported: the sun's disk becomes a delta light (hard
shadows; the disk is not visible to camera rays or in mirrors), and the sky
becomes a finite-resolution image (`width` x `width/2`, or `width`^2).
Models: Hosek-Wilkie and Preetham (assets/sky.py; the Preetham sky takes
LuxRender's five Perez multipliers from `params` ``luxrender:horizonbrightness``
etc.); another model is reported `unsupported` and not written; the model's
data missing (no mitsuba wheel, Hosek-Wilkie only) is reported `dropped`.
`models` limits the bake to some models: the Mitsuba 3 writer bakes only
Preetham and writes Hosek-Wilkie as its own ``sunsky``.
"""

from __future__ import annotations

import copy
import math

import numpy as np

from ..assets import envmap as EM
from ..assets import sky as SKY
from ..diagnostics import Diagnostics, SceneError
from ..scene import lights as L
from ..scene.scene import Scene
from ..scene.spectra import RGB

DEFAULT_WIDTH = 512


def _unit(v) -> np.ndarray:
    a = np.asarray(v, dtype=np.float64)
    return a / np.linalg.norm(a)


def _albedo(value):
    if isinstance(value, RGB):
        return value.as_tuple()
    if isinstance(value, (int, float)):
        return float(value)
    return None


def _pixel_directions(mapping: str, width: int, height: int, ox: float, oy: float) -> np.ndarray:
    """Light-space directions through the point (ox, oy) of each pixel, in
    the canonical mappings (scene/lights.py, assets/envmap.py)."""
    u = (np.arange(width) + ox) / width
    v = (np.arange(height) + oy) / height
    if mapping == "equal-area":
        uu, vv = np.meshgrid(u, v)
        return EM.equal_area_square_to_sphere(np.stack([uu, vv], axis=-1))
    theta, phi = v[:, None] * math.pi, u[None, :] * 2.0 * math.pi
    st = np.sin(theta)
    return np.stack([st * np.cos(phi), st * np.sin(phi), np.broadcast_to(np.cos(theta), (height, width))], axis=-1)


def _preetham_multipliers(sky: L.SkyLight) -> tuple[float, ...]:
    return tuple(float(sky.params.get(f"luxrender:{n}", 1.0)) for n in SKY.PREETHAM_MULTIPLIERS)


def _sky_radiance(sky: L.SkyLight, directions: np.ndarray, sun_local: np.ndarray, albedo) -> np.ndarray:
    if sky.model == "preetham":
        return SKY.preetham_sky(directions, sun_local, sky.turbidity, _preetham_multipliers(sky),
                                sky.below_horizon)
    return SKY.hosek_wilkie_sky(directions, sun_local, sky.turbidity, albedo, sky.below_horizon)


def bake_sky_image(sky: L.SkyLight, width: int = DEFAULT_WIDTH, samples: int = 2,
                   mapping: str = "equirect") -> tuple[np.ndarray, np.ndarray]:
    """(image, light-to-world transform) of a Hosek-Wilkie or Preetham `sky`: a float32
    image in the canonical light space, whose +z is the sky's `up`, either
    equirect (`width` x `width/2`; the horizon falls on a row boundary, so
    no pixel mixes sky and what is below it) or pbrt-v4's equal-area
    square (`width` x `width`, evaluated there directly rather than
    resampled). Each pixel is the mean of `samples` x `samples` points."""
    height = width if mapping == "equal-area" else max(2, (width // 2) // 2 * 2)
    frame = SKY.sky_frame(sky.up)
    sun_local = frame[:3, :3].T @ _unit(sky.direction)
    albedo = _albedo(sky.albedo)
    acc = np.zeros((height, width, 3))
    offsets = (np.arange(samples) + 0.5) / samples
    for oy in offsets:
        for ox in offsets:
            d = _pixel_directions(mapping, width, height, ox, oy)
            acc += _sky_radiance(sky, d, sun_local, albedo)
    return (acc / samples ** 2).astype(np.float32), frame


def sun_as_distant(sun: L.SunLight) -> L.DistantLight | None:
    """The sun as a distant light travelling away from it, or None when it is
    below the horizon (it emits nothing in the model)."""
    s = _unit(sun.direction)
    up = _unit(sun.up)
    elevation = math.asin(max(-1.0, min(1.0, float(s @ up))))
    if sun.model == "preetham":  # LuxRender's sun keeps its irradiance whatever relsize (sun.cpp)
        e = SKY.preetham_sun_irradiance(elevation, sun.turbidity)
    else:
        e = SKY.hosek_wilkie_sun_irradiance(elevation, sun.turbidity)
    if not np.any(e > 0):
        return None
    return L.DistantLight(name=sun.name, transform=SKY.sky_frame(-s), scale=sun.scale,
                          medium=sun.medium, irradiance=RGB(*(float(c) for c in e)))


BAKED_MODELS = ("hosek-wilkie", "preetham")


def bake_sky_lights(scene: Scene, diagnostics: Diagnostics, width: int = DEFAULT_WIDTH,
                    target: str = "pbrt", models=None, kinds=(L.SunLight, L.SkyLight)) -> Scene:
    """The scene with its SunLight/SkyLight replaced (a shallow copy; the
    input scene is not changed). Other lights, and suns and skies whose
    model is not in `models` (when given) or whose class is not in `kinds`,
    are kept as they are (LuxCore has the Preetham sun but no Preetham sky:
    its writer can bake the sky alone)."""
    def wanted(x):
        return isinstance(x, kinds) and (models is None or x.model in models)
    if not any(wanted(x) for x in scene.lights):
        return scene
    formats = (scene.source_format, target)
    out = copy.copy(scene)
    out.lights = []
    for light in scene.lights:
        if not wanted(light):
            out.lights.append(light)
            continue
        kind = "sun" if isinstance(light, L.SunLight) else "sky"
        if light.model not in BAKED_MODELS:
            diagnostics.add("unsupported", f"{kind} model '{light.model}' cannot be baked "
                            f"(only {', '.join(BAKED_MODELS)}); the {kind} light was not written", formats=formats)
            continue
        if light.power is not None:
            diagnostics.add("approximated", f"{kind} light: 'power' ignored by the bake; the model's "
                            "own brightness times 'scale' is used", formats=formats)
        used = {f"luxrender:{n}" for n in SKY.PREETHAM_MULTIPLIERS} if light.model == "preetham" else set()
        unused = sorted(k for k in light.params if k not in used or isinstance(light, L.SunLight))
        if unused:
            diagnostics.add("dropped", f"{kind} light: source parameters {unused} have no "
                            "effect on the baked light", formats=formats)
        try:
            baked = _bake_one(light, target, width, diagnostics, formats)
        except SceneError as e:  # e.g. the model's data is not installed
            diagnostics.add("dropped", f"{kind} light not baked: {e.message}", formats=formats)
            continue
        out.lights.extend(baked)
    return out


def _bake_one(light, target: str, width: int, diagnostics: Diagnostics, formats) -> list[L.Light]:
    """The lights that replace one Hosek-Wilkie or Preetham sun or sky."""
    name = {"hosek-wilkie": "Hosek-Wilkie", "preetham": "Preetham"}[light.model]
    if isinstance(light, L.SkyLight):
        if light.model == "preetham" and not (isinstance(light.albedo, (int, float)) and light.albedo == 0):
            diagnostics.add("dropped", "the Preetham sky has no ground albedo; the albedo is not used",
                            formats=formats)
        elif light.model == "hosek-wilkie" and _albedo(light.albedo) is None:
            diagnostics.add("approximated", "sky albedo is not a constant or RGB; 0.3 used", formats=formats)
            light = copy.copy(light)
            light.albedo = 0.3
        mapping = "equal-area" if target == "pbrt-v4" else "equirect"  # what the target reads
        image, frame = bake_sky_image(light, width, mapping=mapping)
        diagnostics.add("asset", f"{name} sky (turbidity {light.turbidity:g}) baked to a "
                        f"{image.shape[1]}x{image.shape[0]} {mapping} environment map",
                        severity="note", formats=formats)
        return [L.EnvironmentLight(name=light.name, transform=frame, scale=light.scale,
                                   medium=light.medium, image=image, mapping=mapping)]
    sun = sun_as_distant(light)
    if sun is None:
        diagnostics.add("dropped", "the sun is below the horizon: it emits nothing and was not written",
                        severity="note", formats=formats)
        return []
    diagnostics.add("approximated", f"the sun disk became a distant light of the same irradiance "
                    f"{tuple(round(c, 4) for c in sun.irradiance.as_tuple())} "
                    "(hard shadows; the disk itself is not visible)", formats=formats)
    return [sun]
