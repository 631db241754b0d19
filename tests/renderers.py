"""Helpers for tests that render with real renderers (a plain module, not a test file).

rs_pbrt (``cargo install rs_pbrt``, a Rust port of pbrt-v3; facts checked with 0.9.12,
see docs/rs_pbrt-notes.md):

- CLI: ``rs_pbrt [-t THREADS] [-s SPP] [-i INTEGRATOR] [--cropx0 ..] -p SCENE``.
- It always writes ``pbrt.png`` into the *current working directory* (Film "filename"
  is ignored), an 8-bit sRGB-encoded PNG clamped to [0, 1].
- It resolves Include, plymesh and imagemap paths against the directory of ``-p``
  only when ``-p`` is a *relative* path; with an absolute path, plymesh panics
  ("No search directory for plymesh") and textures resolve against the cwd.
  So we run with ``cwd=workdir`` and pass the scene as a path relative to workdir.
  (Exception: ``"spectrum X" "file.spd"`` files are opened relative to the cwd.)
- ``-s`` only overrides an explicit ``"integer pixelsamples"`` of the Sampler, and
  never works with ``stratified``: use :func:`shrink_pbrt_scene` to set the count.
- It has no seed: the same scene gives the same image on every run and with any
  thread count. See :func:`noise_floor` for a noise estimate.
- It silently drops what it cannot parse (unquoted bools, inline spectra, ``point3``,
  two directives on one line ...), printing at most a line on *stdout*:
  :func:`rs_pbrt_unsupported` checks a scene file, :func:`rs_pbrt_ignored` a log.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
from pathlib import Path
from typing import Callable

import numpy as np
import pytest
from PIL import Image

_CARGO_BIN = Path.home() / ".cargo" / "bin" / "rs_pbrt"
RS_PBRT: str | None = shutil.which("rs_pbrt") or (str(_CARGO_BIN) if _CARGO_BIN.exists() else None)


def require_rs_pbrt() -> str:
    """Return the rs_pbrt path, or skip the calling test when it is not installed."""
    if RS_PBRT is None:
        pytest.skip("rs_pbrt not installed: cargo install rs_pbrt")
    return RS_PBRT


def srgb_to_linear(c: np.ndarray) -> np.ndarray:
    """The sRGB decoding curve (IEC 61966-2-1), the inverse of rs_pbrt's gamma_correct."""
    c = np.asarray(c, dtype=np.float32)
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4).astype(np.float32)


def read_png_linear(path: Path) -> np.ndarray:
    """Read an 8-bit sRGB PNG as linear float32 (h, w, 3) in [0, 1]."""
    with Image.open(path) as im:
        a = np.asarray(im.convert("RGB"), dtype=np.float32) / 255.0
    return srgb_to_linear(a)


# rs_pbrt prints what it skips on stdout: "< line" (a statement it could not parse),
# "> line" (a directive it parsed but does not implement, e.g. CoordinateSystem),
# "Identity \"\"" (Identity is ignored), "TODO: ..." (unimplemented shape/texture/material),
# "WARNING: ...", "... unknown." and "Couldn't find ...".
_IGNORED = re.compile(r'^(< |> |TODO|WARNING|Identity |Couldn\'t find|ERROR)|unknown\.$')


def rs_pbrt_ignored(log: str) -> list[str]:
    """Lines of an rs_pbrt stdout log that report something ignored or unsupported."""
    return [ln for ln in log.splitlines() if _IGNORED.search(ln.strip())]


_DIRECTIVES = set(
    "AttributeBegin AttributeEnd ActiveTransform AreaLightSource Accelerator ConcatTransform "
    "CoordinateSystem CoordSysTransform Camera Film Integrator Include Identity LightSource "
    "LookAt MakeNamedMaterial MakeNamedMedium Material MediumInterface NamedMaterial "
    "ObjectBegin ObjectEnd ObjectInstance PixelFilter ReverseOrientation Rotate Shape Sampler "
    "Scale TransformBegin TransformEnd Transform Translate TransformTimes Texture WorldBegin "
    "WorldEnd".split())
_LINT = [  # (regex on the comment-free line, what rs_pbrt 0.9.12 does with it)
    (r'"bool\s+\w+"\s*\[?\s*(true|false)\b', "unquoted bool: it and all later parameters are dropped"),
    (r'"spectrum\s+\w+"\s*\[', "inline spectrum: it and all later parameters are dropped"),
    (r'"(point3|normal3|vector3|xyz)\s', "unknown parameter type: dropped (a point3 P panics)"),
    (r'^\s*(Identity|CoordinateSystem|TransformTimes)\b', "directive ignored"),
    (r'^\s*(ObjectInstance|ActiveTransform)\b', "instanced/animated shapes are invisible to camera rays"),
    (r'"(\.\./){3}', "more than two leading ../ in a file name: not parsed"),
]


def rs_pbrt_unsupported(text: str) -> list[str]:
    """Lines of a pbrt-v3 scene that rs_pbrt 0.9.12 drops *without a word* in its log
    (see docs/rs_pbrt-notes.md). Not exhaustive: e.g. ReverseOrientation on non-triangle
    shapes is ignored too and is not detected here."""
    found = []
    in_header = True
    for no, line in enumerate(text.splitlines(), 1):
        code = line.split("#", 1)[0]
        in_header = in_header and not re.match(r"\s*WorldBegin\b", code)
        words = [w for w in re.findall(r"\b[A-Z][A-Za-z]+\b", re.sub(r'"[^"]*"', '""', code))
                 if w in _DIRECTIVES]
        if len(words) > 1:
            found.append(f"{no}: several directives on one line: the line is dropped: {line.strip()[:80]}")
        first = re.match(r"\s*([A-Z][A-Za-z]*)\b", code)
        if first and first.group(1) not in _DIRECTIVES:
            found.append(f"{no}: unknown directive {first.group(1)}: it is glued to the previous "
                         "statement, which is then dropped")
        if in_header and re.match(r"\s*MediumInterface\b", code):
            found.append(f"{no}: the camera medium (MediumInterface before Camera) is ignored")
        found += [f"{no}: {why}: {line.strip()[:80]}" for rx, why in _LINT if re.search(rx, code)]
    if text and not text.endswith("\n"):
        found.append("no newline at the end of the file: rs_pbrt fails to parse it")
    return found


def _log_tail(text: str, n: int = 40) -> str:
    lines = [ln.rsplit("\r", 1)[-1] for ln in text.splitlines()]  # drop progress-bar redraws
    return "\n".join([ln for ln in lines if ln.strip()][-n:])


def render_rs_pbrt(
    scene_path: Path,
    workdir: Path,
    timeout: float = 300,
    threads: int = 2,
    integrator: str | None = None,
    strict: bool = False,
) -> np.ndarray:
    """Render a pbrt-v3 scene with rs_pbrt; return linear float32 (h, w, 3) in [0, 1].

    rs_pbrt runs with ``cwd=workdir`` (where it writes ``pbrt.png``) and ``-p`` the scene
    path relative to workdir, so relative paths in the scene resolve against the scene's
    folder and nothing is written next to the scene. The 8-bit PNG is decoded to linear
    with the sRGB curve; values are clamped to 1 by rs_pbrt, so keep test scenes below
    saturation. The full stdout/stderr are kept in ``workdir/rs_pbrt.log``.

    ``integrator`` passes ``-i`` (ao, directlighting, whitted, path, bdpt, mlt, sppm,
    volpath). With ``strict=True``, anything :func:`rs_pbrt_unsupported` finds in the scene
    file or :func:`rs_pbrt_ignored` finds in the log is a failure.
    Raises AssertionError with rs_pbrt's output when it fails or writes no image
    (e.g. a scene without WorldEnd renders nothing and still exits 0).
    """
    exe = require_rs_pbrt()
    workdir = Path(workdir)
    workdir.mkdir(parents=True, exist_ok=True)
    scene_path = Path(scene_path).resolve()
    rel = os.path.relpath(scene_path, workdir.resolve())
    out_png = workdir / "pbrt.png"
    out_png.unlink(missing_ok=True)
    cmd = [exe, "-t", str(threads)] + (["-i", integrator] if integrator else []) + ["-p", rel]
    env = dict(os.environ, RUST_BACKTRACE="0")
    try:
        p = subprocess.run(cmd, cwd=workdir, capture_output=True, text=True,
                           timeout=timeout, env=env)
    except subprocess.TimeoutExpired as e:
        raise AssertionError(f"rs_pbrt timed out after {timeout}s on {scene_path}") from e
    (workdir / "rs_pbrt.log").write_text(f"$ {' '.join(cmd)}\n{p.stdout}\n--- stderr ---\n{p.stderr}")
    report = (f"rs_pbrt failed on {scene_path} (exit {p.returncode})\n"
              f"--- stderr ---\n{p.stderr.strip()[-4000:]}\n--- stdout (tail) ---\n{_log_tail(p.stdout)}")
    if p.returncode != 0:
        raise AssertionError(report)
    if not out_png.exists():
        raise AssertionError("rs_pbrt wrote no pbrt.png (missing WorldEnd?)\n" + report)
    if strict and (ignored := rs_pbrt_unsupported(scene_path.read_text()) + rs_pbrt_ignored(p.stdout)):
        raise AssertionError(f"rs_pbrt ignored parts of {scene_path}:\n" + "\n".join(ignored))
    return read_png_linear(out_png)


# ---------------------------------------------------------------- scene preparation

# The Film/Sampler rewrite is the one `sceneport verify` uses.
from sceneport.verify.rs_pbrt import set_film_and_sampler  # noqa: E402


def shrink_pbrt_scene(src_dir: Path, entry: str, dst_dir: Path, width: int = 48, spp: int = 16,
                      sampler: str | None = None) -> Path:
    """Copy a scene folder to ``dst_dir`` and rewrite its entry file with
    :func:`set_film_and_sampler`. Returns the path of the rewritten entry file."""
    dst_dir = Path(dst_dir)
    shutil.copytree(src_dir, dst_dir, dirs_exist_ok=True)
    scene = dst_dir / entry
    scene.write_text(set_film_and_sampler(scene.read_text(), width, spp, sampler))
    return scene


# ---------------------------------------------------------------- image comparison

def mean_rgb(a: np.ndarray) -> np.ndarray:
    """Mean of each channel, shape (3,)."""
    return np.asarray(a, dtype=np.float64).reshape(-1, a.shape[-1]).mean(axis=0)


def mean_abs_diff(a: np.ndarray, b: np.ndarray) -> float:
    """Mean absolute difference over all pixels and channels."""
    assert a.shape == b.shape, f"shape mismatch {a.shape} vs {b.shape}"
    return float(np.mean(np.abs(np.asarray(a, np.float64) - np.asarray(b, np.float64))))


def relmse(a: np.ndarray, b: np.ndarray, eps: float = 1e-2) -> float:
    """Relative MSE: mean of (a - b)^2 / (b^2 + eps), with b the reference."""
    assert a.shape == b.shape, f"shape mismatch {a.shape} vs {b.shape}"
    a = np.asarray(a, np.float64)
    b = np.asarray(b, np.float64)
    return float(np.mean((a - b) ** 2 / (b * b + eps)))


def noise_floor(render_fn: Callable[[str], np.ndarray],
                metric: Callable[[np.ndarray, np.ndarray], float] = mean_abs_diff,
                samplers: tuple[str, str] = ("halton", "random")) -> float:
    """The metric between two renders of the same scene that differ only by noise.

    ``render_fn(sampler_name)`` renders the scene (same resolution and spp) with that
    rs_pbrt sampler, e.g. ``render_rs_pbrt(shrink_pbrt_scene(src, entry, dst / name,
    48, 16, sampler=name), dst / name / "work")``.

    Why two samplers: rs_pbrt has no seed, so re-running gives the same image. Two
    unbiased samplers give two independent estimates of the same image, and their
    difference is noise only (a camera shifted by a pixel would add edge differences
    that are not noise). ``random`` is used as the second one because its errors are
    independent of the low-discrepancy samplers'; halton vs sobol can share structure
    (measured: halton-vs-sobol fell to 0.74x a render's own error in mean_abs_diff and
    0.38x in relmse, N vs 4N spp of one sampler to 0.46x and 0.14x: both understate it).

    Measured on cornell-box, veach-mis and killeroo-simple (48 px, 16 and 64 spp, against
    a 2048-spp reference): this floor is 1.5-1.9x the mean_abs_diff and 1.35-3.2x the
    relmse of a halton render against the converged image, i.e. about what two
    independent renders at that spp differ by. So for a candidate vs reference
    comparison at the same spp and size, ``metric <= k * noise_floor`` with k about 2
    is a bound justified by the noise; a real mismatch shows as a metric that does not
    fall when spp goes up 4x (noise halves in mean_abs_diff, quarters in relmse).
    The PNG is 8-bit (one code step is 2e-3 at linear 0.1): a mean_abs_diff under
    about 1e-3 is quantization more than noise.
    """
    a = render_fn(samplers[0])
    b = render_fn(samplers[1])
    return metric(a, b)


# ---------------------------------------------------------------- rs_pbrt's own gaps

_MIRROR_Z = np.diag([1.0, 1.0, -1.0, 1.0])


def express_reverse_orientation_for_rs_pbrt(scene):
    """A copy of `scene` in which `ReverseOrientation` on a disk, sphere or
    cylinder is written as a mirror of the object's z axis instead.

    rs_pbrt ignores ReverseOrientation on these shapes (docs/rs_pbrt-notes.md:
    `false` is hard-coded in its api.rs), so a downward-facing disk light
    shines upward there. In pbrt-v3 the surface normal is the cross product of
    the world-space tangents, flipped when `reverseOrientation ^
    transformSwapsHandedness` (core/interaction.cpp), and rs_pbrt honours the
    transform: the same surface with object z mirrored (disk height, sphere
    and cylinder z range negated) faces the same way as the original with
    ReverseOrientation (measured on killeroo-gold: 0.351 vs the reference's
    0.362 mean red, instead of 0.018). Only the v direction of the shape's uv changes, which
    these test scenes do not texture. A test-harness adaptation for one
    renderer, not a conversion: the writers keep ReverseOrientation.
    """
    import copy

    from sceneport.scene import shapes as S

    def fix(shape):
        if not shape.reverse_orientation or not isinstance(shape, (S.Disk, S.Sphere, S.Cylinder)):
            return shape
        s = copy.copy(shape)
        s.reverse_orientation = False
        s.transform = shape.transform @ _MIRROR_Z
        if shape.transform_end is not None:
            s.transform_end = shape.transform_end @ _MIRROR_Z
        if isinstance(s, S.Disk):
            s.height = -shape.height
        elif isinstance(s, S.Sphere):
            lo = -shape.radius if shape.z_min is None else shape.z_min
            hi = shape.radius if shape.z_max is None else shape.z_max
            s.z_min, s.z_max = -hi, -lo
        else:
            s.z_min, s.z_max = -shape.z_max, -shape.z_min
        return s

    out = copy.copy(scene)
    out.shapes = [fix(s) for s in scene.shapes]
    out.groups = {}
    for name, g in scene.groups.items():
        g2 = copy.copy(g)
        g2.shapes = [fix(s) for s in g.shapes]
        out.groups[name] = g2
    return out
