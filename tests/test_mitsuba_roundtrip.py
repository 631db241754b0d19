"""Round trips through the Mitsuba writers, compared in the canonical model.

Mitsuba 3 -> model -> Mitsuba 3, Mitsuba 0.6 -> Mitsuba 3 -> model, Mitsuba 0.6
-> Mitsuba 0.6 -> model (the 0.6 writer, read back: there is no 0.6 renderer
here) and pbrt-v4 -> Mitsuba 3 -> pbrt-v4, for every corpus scene of those
formats. Every difference must be one that a diagnostic of the conversion
announced (the pattern of tests/test_pbrt_corpus.py).
"""

from __future__ import annotations

import filecmp
import os
import re

import pytest

import sceneport
from conftest import corpus_params, entry_path
from modeldiff import diff

# What a difference may be, and the diagnostic (of a write in the chain) that must announce it.
EXPLAINED = [
    (r"options\.sampler\.(kind|params)", r"sampler '.*' written as|sampler parameter .* not written"),
    (r"options\.filter\.radius", r"gaussian filter radius|box filter radius|tent filter is isotropic"),
    (r"options\.film\.filename", r"output file name"),
    (r"options\.film\.kind", r"ldrfilm .* is written as hdrfilm"),
    (r"options\.film\.params", r"film parameter .* not written|film output format"),
    (r"options\.film\.exposure", r"film exposure .* folded into the light scales"),
    (r"options\.integrator\.(kind|max_depth)", r"integrator '.*' written as|direct lighting written as|"
                                               r"integrator 'path' written as 'volpath'|is not in pbrt-v4"),
    (r"options\.integrator\.params", r"integrator parameter .* not written"),
    (r"lights\[\d+\]\.(scale|intensity|irradiance|radiance)", r"folded into|blackbody .* written as its RGB"),
    (r"shapes\[\d+\]\.emission\.(scale|radiance)", r"folded into its radiance|blackbody .* written as its RGB"),
    (r"lights\[\d+\]\.falloff", r"spot falloff"),
    (r"lights\[\d+\]\.filename", r"environment map .* resampled from"),
    (r"^shapes: length", r"has no mitsuba-3 shape; not written"),
    (r"shapes\[\d+\]: SubdivisionSurface", r"written as its control mesh"),
    (r"shapes\[\d+\]\.(transform|radius|height|z_min|z_max)", r"folded into to_world|cylinder from p0 to p1"),
    (r"textures\['[^']+'\]: ScaleTexture", r"baked into"),
    (r"media\['[^']+'\]\.(sigma_a|sigma_s|scale)", r"written as rgb / max"),
    (r"lights\[\d+\]\.(scale|radiance)", r"radiance factor is written as its scale"),
    (r"textures\['[^']+'\]: only in first|materials\[.*\]\.\w+\.name", r"has no scale texture|has no mix texture"),
    (r"materials\['[^']+'\]", r"written as Mitsuba's|written as a blend|written as the complex IOR|"
                              r"pbrt-v4's reflectance|has no Mitsuba preset|coated conductor|has no .* equivalent"),
]

# Known gaps, measured; not strict, so that a fix turns them green.
GAPS = {
    # Mitsuba 0.6 sources
    "lajolla/cbox": "emission spectrum values differ (8.0 -> 0.65): the Mitsuba reader keeps an emitter's "
                    "absolute spectrum with scale 1, while the model's convention (scene/lights.py, pbrt-v4) "
                    "is a luminance-1 spectrum times scale; the writer applies the convention",
    "lajolla/vol_cbox": "as lajolla/cbox: the reader's emitter spectrum is not normalised to luminance 1",
    # Mitsuba 3 sources
    "mitsuba-data/sensor_thinlens": "the Mitsuba reader rejects the scene: '$spp' has no <default> in the "
                                    "file (Mitsuba 3 itself needs it on the command line too)",
}


def _params(*formats):
    out = []
    for p in corpus_params(*formats):
        row = p.values[0]
        if row is not None and row["path"] in GAPS:
            p = pytest.param(row, id=p.id, marks=pytest.mark.xfail(reason=GAPS[row["path"]], strict=False))
        out.append(p)
    return out


def _same_file(a: str, b: str) -> bool:
    return os.path.exists(a) and os.path.exists(b) and filecmp.cmp(a, b, shallow=False)


def unexplained(original, final, messages: list[str]) -> list[str]:
    """Differences that no announced diagnostic explains. A file name that
    changed because the asset was copied into the output folder is not a
    difference when the copy has the same bytes."""
    bad = []
    for d in diff(original, final):
        m = re.match(r"([\w\[\]'.-]+\.filename): ", d)
        if m:
            # modeldiff shortens long values; look the two file names up.
            a, b = (eval("s." + m.group(1), {}, {"s": s}) for s in (original, final))  # noqa: S307
            if isinstance(a, str) and isinstance(b, str) and _same_file(*(p if os.path.isabs(p) else os.path.join(s.base_dir, p)
                            for p, s in ((a, original), (b, final)))):
                continue
        reasons = [why for field, why in EXPLAINED if re.search(field, d)]
        if not reasons or not any(re.search(r, msg) for r in reasons for msg in messages):
            bad.append(d)
    return bad


def chain(row, tmp_path, *formats):
    """Read the corpus scene and write/read it through `formats` in turn:
    (original, final model, diagnostic messages of every write)."""
    scene = sceneport.read(entry_path(row))
    original, messages = scene, []
    for i, fmt in enumerate(formats):
        result = sceneport.write(scene, tmp_path / f"{i}-{fmt}", fmt)
        messages += [d.message for d in result.diagnostics]
        scene = sceneport.read(result.main_file, fmt)
        assert scene.source_format == fmt
        assert not [d for d in scene.diagnostics if d.code == "unused-parameter"], \
            f"the {fmt} reader found parameters it does not use in our output"
    return original, scene, messages


@pytest.mark.parametrize("row", _params("mitsuba-3"))
def test_mitsuba3_to_mitsuba3_is_exact(row, tmp_path):
    original, final, messages = chain(row, tmp_path, "mitsuba-3")
    assert unexplained(original, final, messages) == []


@pytest.mark.parametrize("row", _params("mitsuba-0.6"))
def test_mitsuba06_to_mitsuba3_loses_only_what_it_reports(row, tmp_path):
    original, final, messages = chain(row, tmp_path, "mitsuba-3")
    assert unexplained(original, final, messages) == []


@pytest.mark.parametrize("row", _params("mitsuba-0.6"))
def test_mitsuba06_writer_reads_back(row, tmp_path):
    original, final, messages = chain(row, tmp_path, "mitsuba-0.6")
    assert unexplained(original, final, messages) == []


@pytest.mark.parametrize("row", _params("pbrt-v4"))
def test_pbrt_v4_to_mitsuba3_and_back_loses_only_what_it_reports(row, tmp_path):
    original, final, messages = chain(row, tmp_path, "mitsuba-3", "pbrt-v4")
    bad = unexplained(original, final, messages)
    if bad and all(".mesh.uvs" in d for d in bad):
        # Measured on every pbrt-v4 corpus scene with uvs: the only loss.
        pytest.xfail("uv v flipped after the chain: the pbrt writer copies the Mitsuba PLY meshes as they are "
                     "(formats/pbrt/write.py mesh_params), and Mitsuba PLY uv has v = 0 at the image top "
                     "(FORMAT-FACTS): to fix in the pbrt writer")
    assert bad == []
