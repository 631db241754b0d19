"""The harness of the CLI error tests: write a few files, run `sceneport
convert` on them in a subprocess (the user's view: exit code, stderr), and
check what every bad input must give: exit 1, no traceback, no output folder,
and exactly one non-empty stderr line (the located error), which is returned
for the test to compare."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path


def run_cli(*args, cwd):
    """(exit code, stdout, stderr) of `python -m sceneport ARGS` run in `cwd`."""
    p = subprocess.run([sys.executable, "-m", "sceneport", *map(str, args)], cwd=cwd,
                       capture_output=True, text=True, timeout=120)
    return p.returncode, p.stdout, p.stderr


def write_files(folder: Path, files: dict[str, bytes | str]) -> None:
    """Each name (may hold subfolders) -> its content, text or bytes."""
    for name, content in files.items():
        path = folder / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(content.encode() if isinstance(content, str) else content)


def convert_bad(tmp_path: Path, files: dict[str, bytes | str], entry: str, to: str = "pbrt-v4") -> str:
    """Convert the bad scene `entry` and return its one error line."""
    write_files(tmp_path, files)
    out = tmp_path / "out"
    code, stdout, stderr = run_cli("convert", entry, "-t", to, "-o", out, cwd=tmp_path)
    assert code == 1, (stdout, stderr)
    assert "Traceback" not in stderr
    assert not out.exists(), "no output folder is left behind"
    lines = [ln for ln in stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, stderr
    return lines[0]
