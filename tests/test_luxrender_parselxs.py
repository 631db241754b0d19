"""Helpers (no tests): render a LuxRender v1 `.lxs` with pyluxcore's `ParseLXS`, for the
luxrender tests.

ParseLXS runs in a child process: after a parse error pyluxcore 2.11 aborts
the interpreter ("PyThreadState_Get: the GIL is released"). The child writes
what ParseLXS made as a LuxCore `.cfg`/`.scn` pair, which
`sceneport.verify.luxcore_process.render` renders (in another child: pyluxcore
is never imported into the test process, see tests/conftest.py) with a fixed
linear pipeline.

Fix-ups of ParseLXS's own faults (pyluxcore 2.11.2), applied to every file
alike, so that a comparison measures the scenes and not the importer:
- camera properties come out as ``scene.GetCamera().*``: renamed to
  ``scene.camera.*`` (without it LuxCore finds no camera);
- the Preetham ``sky`` light it makes no longer exists in LuxCore (slg/
  lights/skylight.cpp was removed in 2018): ``sky2``, the Hosek-Wilkie sky,
  a stand-in that is not the same light (measured: a grey floor under
  LuxRender's Preetham sky is 1.41, 1.31, 1.55x (R, G, B) the one under
  this sky2; tests/test_luxrender_render.py has the Preetham reference);
- `with_default_window`: without a ``screenwindow`` LuxCore puts the field of
  view on the longer image axis, LuxRender v1 on the shorter one
  (cameras/perspective.cpp); the option adds LuxRender's default window.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

_CHILD = r'''
import contextlib, json, os, re, sys
with open(os.devnull, "w") as null, contextlib.redirect_stdout(null):
    import pyluxcore as lux
lux.Init(lambda msg: None)
src, workdir, default_window = sys.argv[1], sys.argv[2], sys.argv[3] == "1"
os.chdir(os.path.dirname(os.path.abspath(src)))
cfg, scn = lux.Properties(), lux.Properties()
try:
    lux.ParseLXS(os.path.basename(src), cfg, scn)
except Exception as e:
    print(json.dumps({"error": str(e)}), flush=True)
    os._exit(0)
text = scn.ToString().replace("scene.GetCamera().", "scene.camera.")
text = re.sub(r'^(scene\.lights\.[^.]+\.type) = "sky"$', r'\1 = "sky2"', text, flags=re.M)
if default_window and "scene.camera.screenwindow" not in text:
    w, h = cfg.Get("film.width").GetInt(), cfg.Get("film.height").GetInt()
    f = w / h
    win = (-f, f, -1, 1) if f > 1 else (-1, 1, -1 / f, 1 / f)
    text += "scene.camera.screenwindow = %s\n" % " ".join(repr(float(x)) for x in win)
scn_path = os.path.join(workdir, "parsed.scn")
with open(scn_path, "w") as f:
    f.write(text)
keep = [ln for ln in cfg.ToString().splitlines()
        if not re.match(r"(film\.(imagepipelines?|outputs|filter)\.|batch\.|path\.)", ln)]
with open(os.path.join(workdir, "parsed.cfg"), "w") as f:
    f.write("\n".join(keep) + "\nscene.file = \"%s\"\n" % scn_path)
print(json.dumps({"error": None}), flush=True)
os._exit(0)
'''


class ParseLXSError(RuntimeError):
    pass


def require_pyluxcore() -> None:
    """Skip the calling test when pyluxcore is not installed (checked without
    importing it into the test process)."""
    import pytest
    from sceneport.verify.luxcore_process import unavailable
    why = unavailable()
    if why:
        pytest.skip(f"pyluxcore unavailable: {why}")


def parse(lxs: str, workdir: str, default_window: bool = False) -> str:
    """ParseLXS `lxs` into `workdir`/parsed.cfg; raises ParseLXSError with
    ParseLXS's message when it refuses the file."""
    os.makedirs(workdir, exist_ok=True)
    p = subprocess.run([sys.executable, "-c", _CHILD, os.path.abspath(lxs), os.path.abspath(workdir),
                        "1" if default_window else "0"], capture_output=True, text=True, timeout=300)
    lines = [ln for ln in p.stdout.splitlines() if ln.startswith("{")]
    if not lines:
        raise ParseLXSError(f"ParseLXS crashed (exit {p.returncode}): {p.stderr[-500:]}")
    err = json.loads(lines[-1])["error"]
    if err:
        raise ParseLXSError(err)
    return os.path.join(workdir, "parsed.cfg")


def render(lxs: str, workdir: str, width: int = 32, spp: int = 32, seed: int = 1, default_window: bool = False):
    """A linear float image (h, w, 3) of `lxs` as ParseLXS reads it."""
    from sceneport.verify.luxcore_process import render as lux_render
    cfg = parse(lxs, workdir, default_window)
    return lux_render(cfg, width=width, spp=spp, seed=seed, root=os.path.dirname(os.path.abspath(lxs))).image
