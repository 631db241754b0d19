"""Names and strings with XML's special characters survive a Mitsuba file."""

from __future__ import annotations

import pytest

import sceneport

mi = pytest.importorskip("mitsuba")


def test_material_name_with_xml_characters_loads_and_reads_back(tmp_path):
    name = "a 'red' & <blue> one"
    (tmp_path / "s.pbrt").write_text(f'Camera "perspective"\nFilm "rgb" "integer xresolution" 4 '
                                     f'"integer yresolution" 4\nWorldBegin\nMakeNamedMaterial "{name}" '
                                     f'"string type" "diffuse"\nNamedMaterial "{name}"\nShape "sphere"\n')
    out = sceneport.convert(str(tmp_path / "s.pbrt"), str(tmp_path / "m3"), "mitsuba-3")
    mi.set_variant("scalar_rgb")
    assert len(mi.load_file(out.main_file).shapes()) == 1
    assert name in sceneport.read(out.main_file).materials
