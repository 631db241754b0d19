"""The side-by-side picture of a verification: the source render, each
target's render, and an error heat map for each target.

All renders are shown with one exposure (chosen from the source render, so a
brightness error stays visible), sRGB-encoded, enlarged with nearest-neighbour
so that small test renders stay readable."""

from __future__ import annotations

import numpy as np

from .compare import align, error_map

_MIN_TILE_WIDTH = 192


def _exposure(reference: np.ndarray) -> float:
    p = float(np.percentile(reference, 99.5)) if reference.size else 0.0
    return 1.0 / p if p > 0 else 1.0


def _srgb8(linear: np.ndarray, exposure: float) -> np.ndarray:
    c = np.clip(linear * exposure, 0.0, 1.0)
    c = np.where(c <= 0.0031308, 12.92 * c, 1.055 * np.power(c, 1 / 2.4) - 0.055)
    return (c * 255 + 0.5).astype(np.uint8)


def _hot(e: np.ndarray) -> np.ndarray:
    """Black -> red -> yellow -> white."""
    r = np.clip(3 * e, 0, 1)
    g = np.clip(3 * e - 1, 0, 1)
    b = np.clip(3 * e - 2, 0, 1)
    return (np.stack([r, g, b], axis=-1) * 255 + 0.5).astype(np.uint8)


def side_by_side(path: str, reference: np.ndarray | None, reference_label: str,
                 renders: list[tuple[str, np.ndarray | None]]) -> None:
    """Write a PNG: a top row of renders (reference first), a bottom row of
    error maps under each target. A missing image leaves a grey tile."""
    from PIL import Image, ImageDraw

    base = reference if reference is not None else next((im for _, im in renders if im is not None), None)
    if base is None:
        base = np.zeros((32, 32, 3), np.float32)
    h, w = base.shape[:2]
    scale = max(1, -(-_MIN_TILE_WIDTH // w))
    th, tw, label_h = h * scale, w * scale, 16
    exposure = _exposure(base)
    columns = [(reference_label, reference, None)] + [
        (label, im, error_map(reference, im) if reference is not None and im is not None else None)
        for label, im in renders]
    sheet = Image.new("RGB", (tw * len(columns), 2 * (th + label_h)), (40, 40, 40))
    draw = ImageDraw.Draw(sheet)
    for i, (label, im, err) in enumerate(columns):
        x = i * tw
        draw.text((x + 4, 2), label[: tw // 7], fill=(230, 230, 230))
        if im is not None:
            _, im = align(base, im)
            tile = Image.fromarray(_srgb8(im, exposure)).resize((tw, th), Image.NEAREST)
            sheet.paste(tile, (x, label_h))
        if err is not None:
            draw.text((x + 4, th + label_h + 2), f"error {label}"[: tw // 7], fill=(230, 230, 230))
            tile = Image.fromarray(_hot(err)).resize((tw, th), Image.NEAREST)
            sheet.paste(tile, (x, th + 2 * label_h))
    sheet.save(path)
