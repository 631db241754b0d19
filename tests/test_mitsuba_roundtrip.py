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

import numpy as np
import pytest

import sceneport
from conftest import corpus_params, entry_path
from modeldiff import diff

# What a difference may be, and the diagnostic (of a write in the chain) that must announce it.
EXPLAINED = [
    (r"shapes\[\d+\](: TriangleMesh|\.transform|\.reverse_orientation|\.mesh\.(positions|normals|uvs|indices))",
     r"is written as Mitsuba's (rectangle|cube)"),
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
    (r"shapes\[\d+\]: SubdivisionSurface", r"subdivided \d+ levels? as pbrt does"),
    (r"shapes\[\d+\]\.(transform|radius|height|z_min|z_max)", r"folded into to_world|cylinder from p0 to p1"),
    (r"textures\['[^']+'\]: ScaleTexture", r"baked into"),
    (r"media\['[^']+'\]\.(sigma_a|sigma_s|scale)", r"written as rgb / max"),
    (r"lights\[\d+\]\.(scale|radiance)", r"radiance factor is written as its scale"),
    (r"textures\['[^']+'\]: only in first|materials\[.*\]\.\w+\.name", r"has no scale texture|has no mix texture"),
    (r"materials\['[^']+'\]", r"written as Mitsuba's|written as a blend|written as the complex IOR|"
                              r"pbrt-v4's reflectance|has no Mitsuba preset|coated conductor|has no .* equivalent"),
]

# Known gaps, measured; not strict, so that a fix turns them green.
GAPS: dict[str, str] = {}
# Scenes Mitsuba 3 itself loads only with -D ('$spp' has no <default>).
DEFINES = {"mitsuba-data/sensor_thinlens": {"spp": "4"}}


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
    scene = sceneport.read(entry_path(row), defines=DEFINES.get(row["path"]))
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
    assert unexplained(original, final, messages) == []


PLY_UV = ("ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
          "property float u\nproperty float v\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n"
          "0 0 0 0.25 0.1\n1 0 0 0.75 0.2\n1 1 0 0.5 0.9\n3 0 1 2\n")


@pytest.mark.parametrize("flip", [None, "true"])
def test_mitsuba_ply_uvs_survive_pbrt_v4_and_back(tmp_path, flip):
    """A Mitsuba PLY's uvs (v = 0 at the image top unless flip_tex_coords)
    after Mitsuba 3 -> pbrt-v4 -> model -> Mitsuba 3 are what Mitsuba 3 loads
    from the original: the pbrt writer must not copy such a file as it is."""
    mi = pytest.importorskip("mitsuba")
    mi.set_variant("scalar_rgb")
    (tmp_path / "m.ply").write_text(PLY_UV)
    opt = f'<boolean name="flip_tex_coords" value="{flip}"/>' if flip else ""
    (tmp_path / "scene.xml").write_text(f'<scene version="3.0.0"><shape type="ply" id="m">'
                                        f'<string name="filename" value="m.ply"/>{opt}</shape></scene>')
    v4 = sceneport.write(sceneport.read(tmp_path / "scene.xml"), tmp_path / "v4", "pbrt-v4")
    back = sceneport.write(sceneport.read(v4.main_file, "pbrt-v4"), tmp_path / "back", "mitsuba-3")

    def loaded_uvs(path):
        shape = mi.load_file(str(path)).shapes()[0]
        params = mi.traverse(shape)
        pos = np.asarray(params["vertex_positions"]).reshape(-1, 3).round(5)
        return {tuple(p): tuple(t) for p, t in zip(pos, np.asarray(params["vertex_texcoords"]).reshape(-1, 2))}

    a, b = loaded_uvs(tmp_path / "scene.xml"), loaded_uvs(back.main_file)
    assert a.keys() == b.keys()
    for p in a:
        assert b[p] == pytest.approx(a[p], abs=1e-6)
