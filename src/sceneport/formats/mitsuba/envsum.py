"""Several environment lights as the one environment Mitsuba takes.

Mitsuba 3 and 0.6 take one environment emitter per scene (mitsuba3
src/render/scene.cpp: "Only one environment emitter can be specified per
scene."; mitsuba 0.6 src/librender/scene.cpp: "The scene may only contain one
environment emitter"). Environment radiance adds, so several constant and
image environments are one environment whose radiance is their sum: a
constant plus a constant is a constant (written by write.py
`_one_environment`); anything with an image becomes one canonical equirect
image (`sum_environments`) in the light frame of the first image light, so
that light's own map is not resampled. Each other map is looked up through
its own light-to-world transform (the canonical light space,
scene/lights.py), times its tint and scale, and its resampled copy is scaled
to the power it had (assets/envmap.py `env_power`), so the sum keeps the
total power of its parts exactly.
"""

from __future__ import annotations

import os

import numpy as np

from ...assets import envmap as EM
from ...scene import lights as L
from ...scene.spectra import RGB

def summable(light: L.Light) -> bool:
    """An environment light whose radiance the sum can hold exactly."""
    return (isinstance(light, L.EnvironmentLight) and light.illuminance is None and light.power is None
            and isinstance(light.radiance, (int, float, RGB)))


def canonical_equirect(light: L.EnvironmentLight, base_dir: str) -> np.ndarray | None:
    """The light's image as a linear float32 canonical equirect map (rows at
    their centres, scene/lights.py), without tint or scale; None when its
    file does not exist."""
    from ...assets.images import read_image
    from ...passes.textures import EIGHT_BIT_EXTS, decode
    if light.filename is None:
        img = np.asarray(light.image, dtype=np.float32)
    else:
        src = light.filename if os.path.isabs(light.filename) else os.path.join(base_dir, light.filename)
        if not os.path.exists(src):
            return None
        img = read_image(src)
        if os.path.splitext(src)[1].lower() in EIGHT_BIT_EXTS:
            img = decode(img, light.encoding)
        img = np.asarray(img, dtype=np.float32)
    if img.ndim == 2:
        img = img[:, :, None]
    if img.shape[2] == 1:
        img = np.repeat(img, 3, axis=2)
    img = img[:, :, :3]
    if light.mapping != "equirect":
        img = EM.equal_area_to_equirect(img)
    elif light.rows == "poles":
        img = EM.mitsuba3_to_equirect(img)
    return img


def _factor(light: L.EnvironmentLight) -> np.ndarray:
    r = light.radiance
    rgb = np.array(r.as_tuple() if isinstance(r, RGB) else (r, r, r), dtype=np.float64)
    return rgb * light.scale




def sum_environments(lights: list[L.EnvironmentLight], base_dir: str) -> tuple[L.EnvironmentLight | None, list]:
    """(one light holding the sum of `lights`, the lights whose file is
    missing and are left out); `lights` are `summable`, one or more with
    an image."""
    images, missing = [], []
    for x in lights:
        if x.filename is None and x.image is None:
            continue
        img = canonical_equirect(x, base_dir)
        if img is None:
            missing.append(x)
        else:
            images.append((x, img))
    if not images:
        return None, missing
    first, base = images[0]
    height = max(img.shape[0] for _, img in images)
    width = max(max(img.shape[1] for _, img in images), 2 * height)
    height = width // 2
    frame = np.asarray(first.transform, np.float64)
    total = np.zeros((height, width, 3), dtype=np.float64)
    for x, img in images:
        same = x is first and img.shape[:2] == (height, width)
        part = img if same else EM.resample_equirect(img, x.transform, frame, height, width)
        total += part.astype(np.float64) * _factor(x)[None, None, :]
    for x in lights:
        if x.filename is None and x.image is None:
            total += _factor(x)[None, None, :]  # a constant adds to every direction
    out = L.EnvironmentLight(name=first.name, transform=frame.copy(), scale=1.0, radiance=1.0, filename=None,
                             mapping="equirect", rows="centers", image_name="environment-sum",
                             image=total.astype(np.float32), medium=first.medium, portal=first.portal)
    return out, missing
