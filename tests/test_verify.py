"""`sceneport verify` and batch conversion, with the real renderers."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from sceneport import formats
from sceneport.batch import convert_many, find_scenes
from sceneport.verify import run as verify_run
from sceneport.verify.rs_pbrt import rs_pbrt_path

ROOT = Path(__file__).resolve().parent.parent
CORNELL = ROOT / "examples" / "cornell" / "cornell.pbrt"

needs_rs_pbrt = pytest.mark.skipif(rs_pbrt_path() is None, reason="rs_pbrt not installed: cargo install rs_pbrt")


@pytest.fixture
def mirrored_target(monkeypatch):
    """A target format 'pbrt-v3-mirrored': pbrt-v3 with the camera mirrored
    left-right, the classic handedness bug of a converter."""
    base = formats.get_format("pbrt-v3")

    def write(scene, out, diagnostics, main_name):
        import copy
        import dataclasses
        mirrored = copy.copy(scene)
        cam = scene.options.camera
        mirrored.options = dataclasses.replace(
            scene.options, camera=dataclasses.replace(cam, transform=cam.transform @ np.diag([-1.0, 1, 1, 1])))
        return base.write(mirrored, out, diagnostics, main_name)

    fmt = formats.Format("pbrt-v3-mirrored", (".pbrt",), "test only", None, write)
    monkeypatch.setitem(formats.FORMATS, fmt.name, fmt)
    monkeypatch.setitem(verify_run.RENDERERS, fmt.name, verify_run.RENDERERS["pbrt-v3"])
    return fmt.name


@pytest.mark.render
@needs_rs_pbrt
def test_verify_tells_a_mirrored_camera_from_a_right_conversion(tmp_path, mirrored_target):
    v = verify_run.verify(str(CORNELL), ["pbrt-v3", mirrored_target], str(tmp_path / "v"), width=32, spp=16)
    assert v.reference.status == "ok", v.reference.message
    right, wrong = v.targets
    assert right.status == "ok" and wrong.status == "ok"
    # The same renderer on a lossless conversion: the same image up to 8-bit rounding.
    assert right.metrics["mae"] < 1e-3
    # A mirrored Cornell box swaps the red and green walls: far above that,
    # while the mean brightness stays the same (a brightness check alone misses it).
    assert wrong.metrics["mae"] > 20 * max(right.metrics["mae"], 1e-3)
    assert all(abs(r - 1) < 0.05 for r in wrong.metrics["mean_ratio"])
    report = json.loads(Path(v.report).read_text())
    assert [t["format"] for t in report["targets"]] == ["pbrt-v3", mirrored_target]
    assert report["targets"][1]["metrics"]["mae"] == pytest.approx(wrong.metrics["mae"])
    from PIL import Image
    with Image.open(v.sheet) as im:  # source, two targets; renders over error maps
        assert im.width >= 3 * 32 and im.height > 2 * 32


def test_verify_reports_a_missing_renderer_without_failing(tmp_path, monkeypatch):
    monkeypatch.setenv("PATH", str(tmp_path / "empty"))  # no pbrt (v4) to be found
    monkeypatch.setattr("sceneport.verify.rs_pbrt.rs_pbrt_path", lambda: None)
    import sceneport
    v = sceneport.verify(str(CORNELL), ["pbrt-v4"], str(tmp_path / "v"), width=16, spp=1)  # the public API
    assert v.reference.status == "no-renderer" and "rs_pbrt" in v.reference.message
    (t,) = v.targets
    assert t.status == "no-renderer" and "pbrt-v4" in t.message
    assert Path(t.scene_file).is_file()  # the conversion itself was made


def test_verify_cli_reports_unreadable_input_with_location(tmp_path):
    bad = tmp_path / "bad.pbrt"
    bad.write_text('WorldBegin\nShape "sphere" "float radius" [ 1\n')
    p = subprocess.run([sys.executable, "-m", "sceneport", "verify", str(bad), "-t", "pbrt-v3",
                        "-o", str(tmp_path / "v")], capture_output=True, text=True)
    assert p.returncode == 1
    assert "Traceback" not in p.stderr
    assert f"{bad}:2:" in p.stderr or "bad.pbrt:2:" in p.stderr


def _scene_folder(tmp_path: Path) -> Path:
    """Two good scenes (one with an included file) and one broken scene."""
    root = tmp_path / "scenes"
    (root / "a").mkdir(parents=True)
    shutil.copy(CORNELL, root / "a" / "cornell.pbrt")
    (root / "b").mkdir()
    (root / "b" / "main.pbrt").write_text(
        'LookAt 0 0 5 0 0 0 0 1 0\nCamera "perspective"\nWorldBegin\nInclude "geometry.pbrt"\n')
    (root / "b" / "geometry.pbrt").write_text('LightSource "point"\nShape "sphere"\n')
    (root / "c").mkdir()
    (root / "c" / "broken.pbrt").write_text('WorldBegin\nShape "sphere" "float radius" [ "one" ]\n')
    return root


def test_batch_finds_main_scenes_only(tmp_path):
    root = _scene_folder(tmp_path)
    found = [Path(p).relative_to(root).as_posix() for p in find_scenes([str(root)])]
    assert found == ["a/cornell.pbrt", "b/main.pbrt", "c/broken.pbrt"]


def test_batch_converts_past_failures_and_summarises(tmp_path):
    root = _scene_folder(tmp_path)
    out = tmp_path / "out"
    rows = convert_many([str(root)], ["pbrt-v4", "pbrt-v3"], str(out), jobs=2, progress=False)
    status = {(Path(r.input).name, r.target): r.status for r in rows}
    assert status == {("cornell.pbrt", "pbrt-v3"): "ok", ("cornell.pbrt", "pbrt-v4"): "ok",
                      ("main.pbrt", "pbrt-v3"): "ok", ("main.pbrt", "pbrt-v4"): "ok",
                      ("broken.pbrt", "pbrt-v3"): "error", ("broken.pbrt", "pbrt-v4"): "error"}
    assert (out / "a" / "cornell" / "pbrt-v4" / "cornell.pbrt").is_file()
    assert not (out / "c" / "broken").exists()  # a failed conversion leaves nothing
    broken = next(r for r in rows if r.status == "error")
    assert "broken.pbrt:2:" in broken.error
    summary = json.loads((out / "summary.json").read_text())
    assert len(summary) == 6
    csv_lines = (out / "summary.csv").read_text().splitlines()
    assert csv_lines[0].startswith("input,target,status,seconds") and len(csv_lines) == 7


def test_batch_cli(tmp_path):
    root = _scene_folder(tmp_path)
    out = tmp_path / "out"
    p = subprocess.run([sys.executable, "-m", "sceneport", "convert", str(root), "-t", "pbrt-v4",
                        "-o", str(out), "-q"], capture_output=True, text=True)
    assert p.returncode == 1, p.stderr  # one scene failed
    assert "2 of 3" in p.stdout and "Traceback" not in p.stderr
    assert (out / "summary.csv").is_file()


@pytest.mark.render
@needs_rs_pbrt
def test_verify_reports_noise_level_agreement_across_renderers(tmp_path):
    pytest.importorskip("mitsuba", reason="mitsuba not installed: pip install mitsuba")
    v = verify_run.verify(str(CORNELL), ["mitsuba-3"], str(tmp_path / "v"), width=32, spp=64)
    noise = v.reference.metrics  # rs_pbrt's halton vs random sampler
    (t,) = v.targets
    assert t.status == "ok", t.message
    # pbrt-v3 -> Mitsuba 3 of a diffuse/metal/glass box: within the noise of
    # the source's own two renders (measured 0.0073 vs 0.0092 at 64 spp).
    assert t.metrics["mae"] < 1.5 * noise["mae"]
    assert all(abs(r - 1) < 0.03 for r in t.metrics["mean_ratio"])
    assert t.metrics["noise_mae"] == pytest.approx(noise["mae"])


def test_compare_survives_black_images():
    """HDR-FLIP aborts the process (a C++ exception) on a black reference: a
    scene that renders black must still get its other numbers."""
    from sceneport.verify.compare import compare
    black = np.zeros((8, 8, 3), np.float32)
    lit = np.full((8, 8, 3), 0.5, np.float32)
    m = compare(black, lit)
    assert m["flip"] is None and m["mae"] == pytest.approx(0.5)
    ramp = np.linspace(0.1, 1.0, 8 * 8 * 3, dtype=np.float32).reshape(8, 8, 3)
    assert compare(ramp, ramp * 1.2)["flip"] > 0
