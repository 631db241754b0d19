"""Rendering pbrt-v3 scenes with rs_pbrt (`cargo install rs_pbrt`), and
pbrt-v4 scenes with `pbrt` when the user has one on the PATH.

rs_pbrt facts (0.9.12, docs/rs_pbrt-notes.md): it writes `pbrt.png` (8-bit,
sRGB, clamped) into its working directory whatever the Film says; relative
paths in the scene resolve against the folder of `-p` only when `-p` is
relative; `-s` does not override a `stratified` sampler. So a scene is run
from a folder of our own, holding links to the scene folder's entries and a
copy of the main file with the Film and Sampler rewritten to the size asked.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import time
from pathlib import Path

import numpy as np


class RendererMissing(Exception):
    """The renderer is not installed; the message says how to get it."""


class RenderFailed(Exception):
    """The renderer ran and failed; the message holds the end of its log."""


def rs_pbrt_path() -> str | None:
    cargo = Path.home() / ".cargo" / "bin" / "rs_pbrt"
    return shutil.which("rs_pbrt") or (str(cargo) if cargo.exists() else None)


def pbrt_v4_path() -> str | None:
    exe = shutil.which("pbrt")
    if exe is None:
        return None
    try:
        out = subprocess.run([exe, "--help"], capture_output=True, text=True, timeout=20)
    except (OSError, subprocess.TimeoutExpired):
        return None
    return exe if "--spp" in out.stdout + out.stderr else None  # v3 has no --spp


_NEXT_DIRECTIVE = r"(?=^[ \t]*[A-Z][A-Za-z]+\b|\Z)"


def _statement(text: str, name: str) -> re.Match | None:
    return re.search(rf"^[ \t]*{name}\b.*?{_NEXT_DIRECTIVE}", text, re.M | re.S)


def _uncomment(stmt: str) -> str:
    return re.sub(r"#[^\n]*", "", stmt)


def _int_param(stmt: str, name: str) -> int | None:
    m = re.search(rf'"integer\s+{name}"\s*\[?\s*(-?\d+)', stmt)
    return int(m.group(1)) if m else None


def _drop_param(stmt: str, name: str) -> str:
    return re.sub(rf'"\w+\s+{name}"\s*(\[[^\]]*\]|"[^"]*"|[-+.\deE]+)', "", stmt)


def set_film_and_sampler(text: str, width: int = 48, spp: int = 16, sampler: str | None = None,
                         film_type: str = "image") -> str:
    """The pbrt scene `text` with its Film `width` pixels wide (same aspect
    ratio; other Film parameters kept) and its Sampler set to `spp` samples
    (optionally another sampler type). Missing Film or Sampler statements are
    added before WorldBegin (rs_pbrt defaults: 1280x720, halton 16 spp).
    Every new statement is on a line of its own, as rs_pbrt requires."""
    world = re.search(r"^[ \t]*WorldBegin\b", text, re.M)
    if world is None:
        raise RenderFailed("no WorldBegin in the scene")
    head, rest = text[: world.start()], text[world.start():]

    film = _statement(head, "Film")
    film_params = _uncomment(film.group(0)) if film else ""
    xres = (film and _int_param(film_params, "xresolution")) or 1280
    yres = (film and _int_param(film_params, "yresolution")) or 720
    height = max(1, round(width * yres / xres))
    new_film = f'Film "{film_type}" "integer xresolution" [{width}] "integer yresolution" [{height}]'
    if film:
        kept = _drop_param(_drop_param(film_params, "xresolution"), "yresolution")
        kept = re.sub(r'^[ \t]*Film\s+"[^"]*"', "", kept.strip()).strip()
        head = head[: film.start()] + new_film + (" " + " ".join(kept.split()) if kept else "") \
            + "\n" + head[film.end():]
    else:
        head += new_film + "\n"

    samp = _statement(head, "Sampler")
    name = sampler or (re.match(r'[ \t]*Sampler\s+"([^"]+)"', samp.group(0)).group(1) if samp else "halton")
    if name == "stratified":  # stratified ignores pixelsamples and -s
        n = max(1, round(spp ** 0.5))
        new_samp = f'Sampler "stratified" "integer xsamples" [{n}] "integer ysamples" [{n}]'
    else:
        new_samp = f'Sampler "{name}" "integer pixelsamples" [{spp}]'
    if samp:
        head = head[: samp.start()] + new_samp + "\n" + head[samp.end():]
    else:
        head += new_samp + "\n"
    return head + rest


def stage(scene_file: Path, workdir: Path, text: str) -> Path:
    """`workdir/scene/` with links to every entry beside `scene_file` and the
    main file replaced by `text`; returns the new main file."""
    src = scene_file.resolve().parent
    dst = workdir / "scene"
    dst.mkdir(parents=True, exist_ok=True)
    for entry in os.listdir(src):
        link = dst / entry
        if not link.exists() and not link.is_symlink():
            os.symlink(src / entry, link)
    main = dst / scene_file.name
    if main.is_symlink():
        main.unlink()
    main.write_text(text, encoding="utf-8")
    return main


def _srgb_png_to_linear(path: Path) -> np.ndarray:
    from PIL import Image
    with Image.open(path) as im:
        c = np.asarray(im.convert("RGB"), dtype=np.float32) / 255.0
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4).astype(np.float32)


def _tail(text: str, n: int = 30) -> str:
    lines = [ln.rsplit("\r", 1)[-1] for ln in text.splitlines()]
    return "\n".join([ln for ln in lines if ln.strip()][-n:])


def render_rs_pbrt(scene_file: str | Path, workdir: str | Path, width: int = 64, spp: int = 16,
                   timeout: float = 600, threads: int = 0, sampler: str | None = None) -> tuple[np.ndarray, float]:
    """Render a pbrt-v3 scene at `width` pixels and `spp` (with the scene's
    sampler, or `sampler`); returns the linear image (h, w, 3), top row
    first, and the seconds rs_pbrt took."""
    exe = rs_pbrt_path()
    if exe is None:
        raise RendererMissing("rs_pbrt is not installed (cargo install rs_pbrt)")
    scene_file, workdir = Path(scene_file), Path(workdir)
    main = stage(scene_file, workdir, set_film_and_sampler(
        scene_file.read_text(encoding="utf-8", errors="replace"), width, spp, sampler))
    # Run in the staged scene folder: rs_pbrt opens "spectrum" files relative
    # to its working directory, everything else relative to -p's folder.
    out_png = main.parent / "pbrt.png"
    out_png.unlink(missing_ok=True)
    cmd = [exe, "-t", str(threads or os.cpu_count() or 1), "-p", main.name]
    start = time.perf_counter()
    try:
        p = subprocess.run(cmd, cwd=main.parent, capture_output=True, text=True, timeout=timeout,
                           env=dict(os.environ, RUST_BACKTRACE="0"))
    except subprocess.TimeoutExpired:
        raise RenderFailed(f"rs_pbrt timed out after {timeout:.0f} s") from None
    seconds = time.perf_counter() - start
    (workdir / "rs_pbrt.log").write_text(f"$ {' '.join(cmd)}\n{p.stdout}\n--- stderr ---\n{p.stderr}")
    if p.returncode != 0 or not out_png.exists():
        raise RenderFailed(f"rs_pbrt failed (exit {p.returncode}):\n{_tail(p.stderr + p.stdout)}")
    return _srgb_png_to_linear(out_png), seconds


def render_pbrt_v4(scene_file: str | Path, workdir: str | Path, width: int = 64, spp: int = 16,
                   timeout: float = 600, seed: int = 0) -> tuple[np.ndarray, float]:
    """Render a pbrt-v4 scene with the user's `pbrt` (v4) into an EXR."""
    exe = pbrt_v4_path()
    if exe is None:
        raise RendererMissing("pbrt-v4 is not on the PATH (build it from github.com/mmp/pbrt-v4)")
    from ..assets.images import read_image
    scene_file, workdir = Path(scene_file), Path(workdir)
    main = stage(scene_file, workdir, set_film_and_sampler(
        scene_file.read_text(encoding="utf-8", errors="replace"), width, spp, film_type="rgb"))
    out = workdir / "pbrt-v4.exr"
    cmd = [exe, "--spp", str(spp), "--seed", str(seed), "--outfile", str(out), str(main)]
    start = time.perf_counter()
    try:
        p = subprocess.run(cmd, cwd=workdir, capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        raise RenderFailed(f"pbrt timed out after {timeout:.0f} s") from None
    seconds = time.perf_counter() - start
    if p.returncode != 0 or not out.exists():
        raise RenderFailed(f"pbrt failed (exit {p.returncode}):\n{_tail(p.stderr + p.stdout)}")
    return np.asarray(read_image(str(out)), np.float32)[..., :3], seconds
