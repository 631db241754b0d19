"""LuxCore renders in a child process.

The pyluxcore 2.11 wheel links `libtbbmalloc_proxy`, which replaces malloc
and free when pyluxcore is imported: memory that numpy, Mitsuba or FLIP
allocated before is then freed by the other allocator, and the process aborts
("free(): invalid pointer", measured with mitsuba 3.9 and flip-evaluator 1.7
in either order). So a process that uses any other native library renders
with LuxCore through `render`, which runs `luxcore.render` in a fresh Python
process and returns its image (`lxs=True`: a LuxRender v1 file through
ParseLXS). `unavailable` says whether pyluxcore is there without importing
it; `run_snippet` runs any other pyluxcore code in a child. Nothing here
imports pyluxcore (tests/test_luxcore_render.py checks `sys.modules`).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile

import numpy as np


def unavailable() -> str | None:
    """Why pyluxcore cannot render here, or None. Checked without importing
    it into this process."""
    import importlib.util
    if importlib.util.find_spec("pyluxcore") is None:
        return "pyluxcore is not installed: pip install pyluxcore"
    return None


def run_snippet(code: str, *args: str, timeout: float = 600) -> subprocess.CompletedProcess:
    """Run Python `code` that uses pyluxcore in a fresh interpreter (argv[1:]
    = `args`); returns the finished process (stdout, stderr, returncode)."""
    return subprocess.run([sys.executable, "-c", code, *map(str, args)], capture_output=True, text=True,
                          timeout=timeout)


def render(cfg_path: str, timeout: float = 1800, **options):
    """`sceneport.verify.luxcore.render(cfg_path, **options)` in a child
    process; returns its `LuxRender` (image, seconds, log). With `lxs=True`,
    `cfg_path` is a LuxRender v1 `.lxs` rendered through ParseLXS. A child
    that dies (ParseLXS aborts the interpreter on some parse errors) raises
    RuntimeError with its last output."""
    from .luxcore import LuxCoreUnavailable, LuxRender
    with tempfile.TemporaryDirectory(prefix="sceneport-luxcore-") as tmp:
        job = {"cfg": os.path.abspath(cfg_path), "options": options, "out": tmp}
        p = subprocess.run([sys.executable, "-m", __name__, json.dumps(job)], capture_output=True,
                           text=True, timeout=timeout)
        result_file = os.path.join(tmp, "result.json")
        if not os.path.exists(result_file):
            raise RuntimeError(f"the LuxCore render process failed (exit {p.returncode}):\n"
                               + (p.stderr or p.stdout).strip()[-3000:])
        with open(result_file, encoding="utf-8") as f:
            result = json.load(f)
        if result.get("unavailable"):
            raise LuxCoreUnavailable(result["unavailable"])
        if result.get("error"):
            raise RuntimeError(result["error"])
        image = np.load(os.path.join(tmp, "image.npy"))
    return LuxRender(image, result["seconds"], result["log"])


def _child(job: dict) -> None:
    from .luxcore import LuxCoreUnavailable, render as render_here
    out = {}
    try:
        r = render_here(job["cfg"], **job["options"])
        np.save(os.path.join(job["out"], "image.npy"), r.image)
        out = {"seconds": r.seconds, "log": r.log}
    except LuxCoreUnavailable as e:
        out = {"unavailable": str(e)}
    except Exception as e:  # noqa: BLE001 - reported to the parent as its error
        out = {"error": f"{type(e).__name__}: {e}"}
    with open(os.path.join(job["out"], "result.json"), "w", encoding="utf-8") as f:
        json.dump(out, f)


if __name__ == "__main__":
    _child(json.loads(sys.argv[1]))
