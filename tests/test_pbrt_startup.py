"""Start-up cost of the command line: what a pbrt conversion imports.

The interpreter and numpy are the floor of `sceneport convert` (bench/bench_pbrt.py
prints both); these tests keep the rest from creeping back in. Imports are
checked, not times, so that a loaded machine cannot fail them.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

EXAMPLE = Path(__file__).resolve().parent.parent / "examples" / "cornell" / "cornell.pbrt"


def modules_after(code: str) -> set[str]:
    probe = code + "\nimport json, sys\nprint(json.dumps(sorted(sys.modules)))"
    out = subprocess.run([sys.executable, "-c", probe], check=True, capture_output=True, text=True)
    return set(json.loads(out.stdout.strip().splitlines()[-1]))


def test_import_and_help_do_not_load_numpy_or_the_scene_model():
    mods = modules_after("import sceneport, sceneport.cli\nsceneport.cli.build_parser()")
    assert "numpy" not in mods
    assert not [m for m in mods if m.startswith(("sceneport.scene", "sceneport.formats."))]


def test_a_pbrt_conversion_loads_no_image_library(tmp_path):
    mods = modules_after(
        "from sceneport.cli import main\n"
        f"rc = main(['convert', {str(EXAMPLE)!r}, '-t', 'pbrt-v3', '-q', '-o', {str(tmp_path / 'out')!r}])\n"
        "assert rc == 0")
    assert (tmp_path / "out" / "cornell.pbrt").exists()
    assert not mods & {"PIL", "OpenEXR", "mitsuba", "pyluxcore", "sceneport.passes.sky", "sceneport.assets.sky"}
    # the public API still works when reached through the package
    import sceneport
    assert callable(sceneport.read) and sceneport.Scene.__name__ == "Scene"
