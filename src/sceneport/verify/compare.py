"""Image differences between a reference render and a converted scene's render.

Images are linear float RGB arrays (h, w, 3), top row first. Metrics:
- `mae`: mean absolute difference over pixels and channels;
- `relmse`: mean of (a - r)^2 / (r^2 + 0.01), r the reference (the 0.01 keeps
  black pixels from dominating, as in the denoising literature);
- `mean_ratio`: mean of the image over mean of the reference, per channel
  (an exposure or light-normalisation error shows here first);
- `flip`: mean HDR-FLIP (NVIDIA's `flip-evaluator` package) when installed.
"""

from __future__ import annotations

import numpy as np


def align(reference: np.ndarray, image: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The two images at one size: the larger is box-filtered down when the
    sizes differ by an integer factor, resampled bilinearly otherwise."""
    reference = np.asarray(reference, np.float32)[..., :3]
    image = np.asarray(image, np.float32)[..., :3]
    if reference.shape == image.shape:
        return reference, image
    (rh, rw), (ih, iw) = reference.shape[:2], image.shape[:2]
    if rh * rw >= ih * iw:
        return resize(reference, ih, iw), image
    return reference, resize(image, rh, rw)


def resize(a: np.ndarray, h: int, w: int) -> np.ndarray:
    ah, aw = a.shape[:2]
    if ah % h == 0 and aw % w == 0 and ah // h == aw // w:
        f = ah // h
        return a.reshape(h, f, w, f, a.shape[2]).mean(axis=(1, 3))
    ys = (np.arange(h) + 0.5) * ah / h - 0.5
    xs = (np.arange(w) + 0.5) * aw / w - 0.5
    y0 = np.clip(np.floor(ys).astype(int), 0, ah - 1)
    x0 = np.clip(np.floor(xs).astype(int), 0, aw - 1)
    y1, x1 = np.minimum(y0 + 1, ah - 1), np.minimum(x0 + 1, aw - 1)
    fy = np.clip(ys - y0, 0, 1)[:, None, None]
    fx = np.clip(xs - x0, 0, 1)[None, :, None]
    top = a[y0][:, x0] * (1 - fx) + a[y0][:, x1] * fx
    bottom = a[y1][:, x0] * (1 - fx) + a[y1][:, x1] * fx
    return (top * (1 - fy) + bottom * fy).astype(np.float32)


def mae(reference: np.ndarray, image: np.ndarray) -> float:
    return float(np.mean(np.abs(image.astype(np.float64) - reference)))


def relmse(reference: np.ndarray, image: np.ndarray, eps: float = 1e-2) -> float:
    r = reference.astype(np.float64)
    return float(np.mean((image - r) ** 2 / (r * r + eps)))


def mean_ratio(reference: np.ndarray, image: np.ndarray) -> list[float]:
    r = reference.reshape(-1, 3).mean(axis=0)
    i = image.reshape(-1, 3).mean(axis=0)
    return [float(x / y) if y > 0 else (1.0 if x == 0 else float("inf")) for x, y in zip(i, r)]


def flip(reference: np.ndarray, image: np.ndarray) -> tuple[float | None, np.ndarray | None]:
    """Mean HDR-FLIP and its error map, or (None, None) without flip-evaluator."""
    try:
        import flip_evaluator
    except ImportError:
        return None, None
    # HDR-FLIP picks its exposure range from the reference's luminance: for a
    # black image (or one with a black median) that range is empty and the
    # library throws a C++ exception that aborts the whole process ("Start
    # exposure must be smaller than stop exposure!"). No FLIP for those.
    lum = reference.reshape(-1, 3) @ np.array([0.2126, 0.7152, 0.0722], np.float32)
    median = float(np.median(lum)) if lum.size else 0.0
    if not (median > 1e-8 and float(lum.max()) > median and float(image.max()) > 0):
        return None, None
    emap, mean, _ = flip_evaluator.evaluate(np.ascontiguousarray(np.maximum(reference, 0)),
                                            np.ascontiguousarray(np.maximum(image, 0)), "HDR",
                                            applyMagma=False)
    return float(mean), np.asarray(emap, np.float32)


def compare(reference: np.ndarray, image: np.ndarray) -> dict:
    """Every metric of `image` against `reference` (aligned first)."""
    reference, image = align(reference, image)
    flip_mean, _ = flip(reference, image)
    return {"mae": mae(reference, image), "relmse": relmse(reference, image),
            "mean_ratio": mean_ratio(reference, image), "flip": flip_mean,
            "reference_mean": float(reference.mean()), "size": list(reference.shape[:2])}


def error_map(reference: np.ndarray, image: np.ndarray) -> np.ndarray:
    """Per-pixel relative error in [0, 1] (|a - r| / (r + 0.05), luminance-like
    mean over channels, clipped at 1), for the heat map."""
    reference, image = align(reference, image)
    e = np.abs(image - reference).mean(axis=2) / (reference.mean(axis=2) + 0.05)
    return np.clip(e, 0, 1).astype(np.float32)
