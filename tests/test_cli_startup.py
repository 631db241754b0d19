"""Start-up of the command line: a conversion imports the reader of its
source and the writer of its target, not the other formats' code nor modules
only some scenes need; listing the formats needs neither numpy nor the model.
Imports are checked, not times, so that a loaded machine cannot fail them
(bench/bench_cli.py measures the times)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

EXAMPLE = Path(__file__).resolve().parent.parent / "examples" / "cornell" / "cornell.pbrt"


def modules_after_cli(*args: str) -> set[str]:
    """The modules loaded once `sceneport ARGS` has run (in a fresh process)."""
    probe = ("import json, sys\nfrom sceneport.cli import main\n"
             f"rc = main({list(args)!r})\nassert rc == 0, rc\nprint(json.dumps(sorted(sys.modules)))")
    out = subprocess.run([sys.executable, "-c", probe], check=True, capture_output=True, text=True)
    return set(json.loads(out.stdout.strip().splitlines()[-1]))


def test_pbrt_to_mitsuba_loads_only_the_pbrt_reader_and_the_mitsuba_writer(tmp_path):
    mods = modules_after_cli("convert", str(EXAMPLE), "--to", "mitsuba-3", "-q", "-o", str(tmp_path / "o"))
    assert (tmp_path / "o" / "cornell.xml").exists()
    assert {"sceneport.formats.pbrt.read", "sceneport.formats.mitsuba.write"} <= mods
    others = ("luxcore", "luxrender", "tungsten", "gltf")
    assert not [m for m in mods if m.startswith(tuple(f"sceneport.formats.{f}" for f in others))]
    not_needed = {"sceneport.formats.pbrt.write", "sceneport.formats.mitsuba.read",
                  "sceneport.formats.mitsuba.envsum",  # several environments only
                  "sceneport.formats.mitsuba.sky", "sceneport.assets.sky",  # sun and sky only
                  "sceneport.assets.curves",  # curves only
                  "concurrent.futures"}  # large environment maps only
    assert not mods & not_needed


def test_mitsuba_to_pbrt_does_not_load_the_pbrt_parser(tmp_path):
    from sceneport import convert
    xml = convert(EXAMPLE, tmp_path / "mi", "mitsuba-3").main_file
    mods = modules_after_cli("convert", xml, "--to", "pbrt-v4", "-q", "-o", str(tmp_path / "o"))
    assert (tmp_path / "o" / "cornell.pbrt").exists()
    assert {"sceneport.formats.mitsuba.read", "sceneport.formats.pbrt.write"} <= mods
    assert not mods & {"sceneport.formats.pbrt.read", "sceneport.formats.pbrt.parser",
                       "sceneport.formats.mitsuba.write"}


def test_listing_the_formats_loads_no_numpy_and_no_reader():
    mods = modules_after_cli("formats")
    assert "numpy" not in mods
    assert not [m for m in mods if m.startswith("sceneport.scene") or m.endswith((".read", ".write"))]
