"""pbrt-v3-scenes/anim-bluespheres (corpus) in Mitsuba 3 against a fair rs_pbrt reference.

rs_pbrt hides moving shapes from camera rays (docs/rs_pbrt-notes.md) and
Mitsuba 3.9 shapes cannot move: the Mitsuba writer writes each moving shape
at mid-shutter (formats/mitsuba/write.py `mid_shutter`). So the reference is
rs_pbrt rendering the same scene with every motion resolved at that time,
the same way (passes/motion.py `mid_shutter_fraction`,
`interpolate_transform`); the Mitsuba file is converted from the scene as
read, motion and all. The comparison and its bound are those of
tests/test_render_mitsuba.py test_pbrt_v3_to_mitsuba3_matches_rs_pbrt.
"""

from __future__ import annotations

import copy

import numpy as np
import pytest

import sceneport
from conftest import corpus_entries, entry_path, CORPUS
from renderers import mean_abs_diff, require_rs_pbrt
from sceneport.passes.motion import interpolate_transform, mid_shutter_fraction

mi = pytest.importorskip("mitsuba", reason="Mitsuba 3 not installed: pip install mitsuba")
from sceneport.verify.mitsuba import render_mitsuba  # noqa: E402
from test_render_mitsuba import SPP, _as_8bit, _rs_pbrt, ratio, report, small, to_mitsuba  # noqa: E402

pytestmark = pytest.mark.render

SCENE = "pbrt-v3-scenes/anim-bluespheres"
ROWS = [r for r in corpus_entries("pbrt-v3") if r["path"] == SCENE]


def require_row():
    if not ROWS:
        pytest.skip(f"{SCENE} not in the corpus at {CORPUS}")


def at_mid_shutter(scene):
    """A copy of `scene` whose moving shapes and instances stand still where
    the Mitsuba writer puts them: at the middle of the camera's shutter."""
    s = copy.copy(scene)
    c = scene.options.camera
    f = mid_shutter_fraction((c.shutter_open, c.shutter_close), scene.options.transform_times)

    def still(x):
        if x.transform_end is None or np.array_equal(x.transform_end, x.transform):
            return x
        x = copy.copy(x)
        x.transform = interpolate_transform(np.asarray(x.transform, np.float64),
                                            np.asarray(x.transform_end, np.float64), f)
        x.transform_end = None
        return x

    s.shapes = [still(x) for x in scene.shapes]
    s.instances = [still(x) for x in scene.instances]
    return s


def _moving(scene) -> int:
    return sum(x.transform_end is not None and not np.array_equal(x.transform_end, x.transform)
               for x in list(scene.shapes) + list(scene.instances))


def test_mid_shutter_copy_stands_still_where_the_mitsuba_writer_puts_it():
    require_row()
    scene = sceneport.read(entry_path(ROWS[0]))
    still = at_mid_shutter(scene)
    assert _moving(scene) == 2 and _moving(still) == 0  # the two spinning spheres
    # the same to_world as the Mitsuba writer writes for the moving scene
    from sceneport.formats.mitsuba.write import _Writer
    w = _Writer.__new__(_Writer)
    w.scene = scene
    for moving, fixed in zip(scene.shapes, still.shapes):
        np.testing.assert_allclose(w.mid_shutter(moving), fixed.transform, atol=1e-12)
    assert _moving(scene) == 2  # the source scene is left as it was


def test_bluespheres_in_mitsuba3_matches_rs_pbrt_at_mid_shutter(tmp_path):
    require_row()
    require_rs_pbrt()
    scene = small(sceneport.read(entry_path(ROWS[0])))
    scene.options.sampler.kind = "halton"
    ref = _rs_pbrt(at_mid_shutter(scene), tmp_path / "rs")
    path = to_mitsuba(scene, tmp_path / "m3")
    img = _as_8bit(render_mitsuba(path, None, SPP, seed=1).image)
    floor = mean_abs_diff(img, _as_8bit(render_mitsuba(path, None, SPP, seed=2).image))
    err = mean_abs_diff(img, ref)
    report(SCENE + " (rs_pbrt at mid-shutter)", err, floor, ratio(img, ref))
    assert err <= 2 * floor + 2e-3
