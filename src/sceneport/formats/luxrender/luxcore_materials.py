"""The materials LuxRender v1 and LuxCore both have, translated exactly
between their vocabularies.

`glossycoating`, `glossytranslucent`, `carpaint`, `cloth` and `velvet` exist
in both renderers with the same BSDF (LuxCore's descend from LuxRender's) but
with other parameter names and other defaults. Both readers keep them as
`M.Unknown` in their own vocabulary; a writer for the other renderer
translates them here, writing every parameter explicitly with the source's
default so that a default that differs cannot change the look.

Sources: LuxRender lux materials/glossy2.cpp (GlossyCoating),
glossytranslucent.cpp, carpaint.cpp, cloth.cpp, velvet.cpp; LuxCore
src/slg/scene/parsematerials.cpp. Both keep the same eight carpaint presets
(lux materials/carpaint.h, slg/materials/carpaint.cpp) and the same six
cloth presets.
"""

from __future__ import annotations

from ...scene.spectra import RGB
from ...scene.textures import TextureRef

SHARED = ("glossycoating", "glossytranslucent", "carpaint", "cloth", "velvet")

_FORD_F8 = ((0.0012, 0.0015, 0.0018), (0.0049, 0.0076, 0.0120), (0.0100, 0.0130, 0.0180),
            (0.0070, 0.0065, 0.0077), (0.1500, 0.0870, 0.9000), (0.3200, 0.1100, 0.0130))

# (LuxRender name, its kind, LuxCore name, LuxRender default, LuxCore default)
# kind: "color" / "float" (a value or a texture), "string", "bool".
_COAT = [("Ks", "color", "ks", 1.0, 0.5),  # glossy2.cpp GlossyCoating: Ks 1; parsematerials.cpp: 0.5
         ("Ka", "color", "ka", 0.0, 0.0), ("index", "float", "index", 0.0, 0.0), ("d", "float", "d", 0.0, 0.0),
         ("uroughness", "float", "uroughness", 0.1, 0.1), ("vroughness", "float", "vroughness", 0.1, 0.1),
         ("multibounce", "bool", "multibounce", False, False)]
TABLE = {
    "glossycoating": [("basematerial", "string", "base", "", "")] + _COAT,
    # glossytranslucent.cpp: Kd, Kt, Ks 1; parsematerials.cpp: 0.5. The back
    # coat (below) is the front one when "onesided" (default true).
    "glossytranslucent": [("Kd", "color", "kd", 1.0, 0.5), ("Kt", "color", "kt", 1.0, 0.5)] + _COAT,
    # carpaint.cpp "name" / parsematerials.cpp "preset"; both default to the
    # ford f8 values (data[0]) when no preset is named.
    "carpaint": [("name", "string", "preset", "", ""), ("Ka", "color", "ka", 0.0, 0.0),
                 ("d", "float", "d", 0.0, 0.0)]
    + [(f"Ks{i}", "color", f"ks{i}", RGB(*_FORD_F8[i]), RGB(*_FORD_F8[i])) for i in (1, 2, 3)]
    + [("Kd", "color", "kd", RGB(*_FORD_F8[0]), RGB(*_FORD_F8[0]))]
    + [(f"{p.upper()}{i + 1}", "float", f"{p}{i + 1}", _FORD_F8[j][i], _FORD_F8[j][i])
       for j, p in ((4, "r"), (5, "m")) for i in range(3)],
    # cloth.cpp: presetname "denim", yarn colours default 0 (black);
    # parsematerials.cpp: preset, colours 0.5.
    "cloth": [("presetname", "string", "preset", "denim", "denim"),
              ("warp_Kd", "color", "warp_kd", 0.0, 0.5), ("warp_Ks", "color", "warp_ks", 0.0, 0.5),
              ("weft_Kd", "color", "weft_kd", 0.0, 0.5), ("weft_Ks", "color", "weft_ks", 0.0, 0.5),
              ("repeat_u", "float", "repeat_u", 100.0, 100.0), ("repeat_v", "float", "repeat_v", 100.0, 100.0)],
    # velvet.cpp: Kd 0.3; parsematerials.cpp: kd 0.5; p1..p3, thickness alike.
    "velvet": [("Kd", "color", "kd", 0.3, 0.5), ("p1", "float", "p1", -2.0, -2.0), ("p2", "float", "p2", 20.0, 20.0),
               ("p3", "float", "p3", 2.0, 2.0), ("thickness", "float", "thickness", 0.1, 0.1)],
}
# glossytranslucent.cpp with onesided false: the backface_* parameters, whose
# defaults are 0 (Ks and the roughness too); LuxCore's *_bf default as the front.
_BACK = [("backface_Ks", "color", "ks_bf", 0.0, 0.5), ("backface_Ka", "color", "ka_bf", 0.0, 0.0),
         ("backface_index", "float", "index_bf", 0.0, 0.0), ("backface_d", "float", "d_bf", 0.0, 0.0),
         ("backface_uroughness", "float", "uroughness_bf", 0.0, 0.1),
         ("backface_vroughness", "float", "vroughness_bf", 0.0, 0.1),
         ("backface_multibounce", "bool", "multibounce_bf", False, False)]
CARPAINT_PRESETS = ("ford f8", "polaris silber", "opel titan", "bmw339", "2k acrylack", "white", "blue",
                    "blue matte")
CLOTH_PRESETS = ("denim", "silk_charmeuse", "silk_shantung", "cotton_twill", "wool_gabardine",
                 "polyester_lining_cloth")


# LuxRender's own (lux materials/shinymetal.cpp, scattermaterial.cpp,
# layeredmaterial.cpp): the parameters each reads.
LUXRENDER_ONLY = {"shinymetal": {"Kr", "Ks", "uroughness", "vroughness", "film", "filmindex"},
                  "scatter": {"Kd", "g"},
                  "layered": {f"{p}{i}" for p in ("namedmaterial", "opacity") for i in range(1, 5)}}


def luxrender_names(mtype: str) -> set[str]:
    """The parameter names LuxRender reads for `mtype` (SHARED or LUXRENDER_ONLY)."""
    if mtype in LUXRENDER_ONLY:
        return LUXRENDER_ONLY[mtype]
    names = {row[0] for row in TABLE[mtype]}
    if mtype == "glossytranslucent":
        names |= {row[0] for row in _BACK} | {"onesided"}
    return names


def texture_kind(mtype: str, name: str) -> str | None:
    """Whether LuxRender's `mtype` reads parameter `name` as a float or a
    colour ("spectrum") texture; None when not known."""
    rows = TABLE.get(mtype, []) + (_BACK if mtype == "glossytranslucent" else [])
    kinds = {row[0]: row[1] for row in rows}
    kinds.update({"Kr": "color", "Ks": "color", "Kd": "color", "g": "color"} if mtype in LUXRENDER_ONLY else {})
    kind = kinds.get(name)
    if kind is None and mtype in LUXRENDER_ONLY:
        kind = "float"  # their other parameters (roughness, film, opacity) are float textures
    return {"color": "spectrum", "float": "float"}.get(kind)


def texture_key(name: str, kind: str | None, textures: dict) -> str:
    """The model's key of the texture a LuxRender parameter names: the .lxs
    reader keys the second of a float and a colour texture of one name
    ``name@kind``."""
    if kind is not None and f"{name}@{kind}" in textures:
        return f"{name}@{kind}"
    return name


# ------------------------------------------------------------------ LuxRender -> LuxCore

def from_luxrender(mtype: str, params: dict, textures: dict) -> tuple[dict, list[str]]:
    """A LuxRender `mtype` (params as the .lxs reader keeps them: ``"type
    name" -> values``) as LuxCore parameters (name -> a float, RGB,
    TextureRef, str or bool), every one explicit; and what does not carry
    over. `textures` are the scene's (to name a texture reference by its
    model key)."""
    given = {key.split(" ", 1)[1]: (key.split(" ", 1)[0], vals) for key, vals in params.items()}
    notes: list[str] = []
    rows = list(TABLE[mtype])
    if mtype == "glossytranslucent":
        onesided = lxs_value(given.pop("onesided", None), "bool", True, textures)
        # glossytranslucent.cpp: onesided copies the front coat to the back
        rows += [(lr, kind, lc, None if onesided else lr_d, lc_d) for lr, kind, lc, lr_d, lc_d in _BACK]
    out = {}
    for lr, kind, lc, lr_default, _ in rows:
        if lr_default is None:  # the back coat of a one-sided glossytranslucent: the front's value
            out[lc] = out[lc[:-3]]
            given.pop(lr, None)
            continue
        out[lc] = lxs_value(given.pop(lr, None), kind, lr_default, textures)
        if kind == "color" and isinstance(out[lc], (int, float)):
            out[lc] = RGB(out[lc], out[lc], out[lc])
    if mtype == "carpaint" and out["preset"]:
        if out["preset"] not in CARPAINT_PRESETS:
            # carpaint.cpp DataFromName: an unknown name is ford f8 (LuxCore would use the explicit values)
            notes.append(f"unknown carpaint name '{out['preset']}': LuxRender uses ford f8, written so")
            out["preset"] = "ford f8"
        for key in [k for k in out if k not in ("preset", "ka", "d")]:
            del out[key]  # a preset replaces them in both renderers
    if mtype == "cloth" and out["preset"] not in CLOTH_PRESETS:
        notes.append(f"unknown cloth preset '{out['preset']}': LuxRender uses denim, written so")
        out["preset"] = "denim"
    notes += [f"LuxRender parameter '{k}' has no LuxCore counterpart; dropped" for k in given]
    return out, notes


def lxs_value(entry, kind: str, default, textures: dict):
    """One LuxRender parameter kept by the reader ((type, values) or None)
    as a value of the model."""
    if entry is None:
        return default
    ptype, vals = entry
    if ptype == "texture":
        return TextureRef(texture_key(vals[0], "float" if kind == "float" else "spectrum", textures))
    if kind == "bool":
        return vals[0] if isinstance(vals[0], bool) else str(vals[0]).lower() == "true"
    if kind == "string":
        return str(vals[0])
    nums = [float(v) for v in vals]
    return nums[0] if len(nums) == 1 else RGB(*nums[:3])


def luxcore_strings(values: dict) -> dict[str, list[str]]:
    """LuxCore parameters (from `from_luxrender`) as the LuxCore reader keeps
    them: name -> list of value strings."""
    out = {}
    for k, v in values.items():
        if isinstance(v, TextureRef):
            out[k] = [v.name]
        elif isinstance(v, bool):
            out[k] = ["true" if v else "false"]
        elif isinstance(v, RGB):
            out[k] = [repr(float(c)) for c in v.as_tuple()]
        elif isinstance(v, str):
            out[k] = [v]
        else:
            out[k] = [repr(float(v))]
    return out


# ------------------------------------------------------------------ LuxCore -> LuxRender

def from_luxcore(mtype: str, params: dict) -> tuple[list[tuple[str, str, object]], list[str]]:
    """A LuxCore `mtype` (params as the LuxCore reader keeps them: name ->
    list of value strings) as LuxRender parameters: (kind, name, value),
    every one explicit; and what does not carry over."""
    given = dict(params)
    notes: list[str] = []
    values = {lc: _luxcore_value(given.pop(lc, None), kind, lc_default)
              for _, kind, lc, _, lc_default in TABLE[mtype] + (_BACK if mtype == "glossytranslucent" else [])}
    rows = [(lr, kind, values[lc]) for lr, kind, lc, _, _ in TABLE[mtype]]
    if mtype == "glossytranslucent":
        back = [(lr, kind, values[lc]) for lr, kind, lc, _, _ in _BACK]
        if all(values[lc] == values[lc[:-3]] for _, _, lc, _, _ in _BACK):
            rows.append(("onesided", "bool", True))
        else:
            rows += [("onesided", "bool", False)] + back
    if mtype == "carpaint":
        preset = values["preset"]
        if preset and preset not in CARPAINT_PRESETS:
            # parsematerials.cpp: an unknown preset falls back to the explicit values
            notes.append(f"unknown carpaint preset '{preset}': LuxCore uses the explicit values, written so")
            preset = ""
        keep = ("name", "Ka", "d") if preset else ("Ka", "d", "Kd", "Ks1", "Ks2", "Ks3", "R1", "R2", "R3",
                                                    "M1", "M2", "M3")
        rows = [("name", "string", preset) if r[0] == "name" else r for r in rows if r[0] in keep]
    if mtype == "cloth":
        preset = values["preset"]
        if preset == "wool_garbardine":  # parsematerials.cpp: the old spelling, LuxRender knows the right one only
            preset = "wool_gabardine"
        if preset not in CLOTH_PRESETS:
            notes.append(f"unknown cloth preset '{preset}': LuxCore uses denim, written so")
            preset = "denim"
        rows = [("presetname", "string", preset) if r[0] == "presetname" else r for r in rows]
    notes += [f"LuxCore parameter '{k}' has no LuxRender counterpart; dropped" for k in given]
    return rows, notes


def _luxcore_value(raw, kind: str, default):
    if raw is None:
        return default
    if kind == "bool":
        return raw[0].lower() in ("1", "true")
    if kind == "string":
        return " ".join(raw)
    try:
        nums = [float(v) for v in raw]
    except ValueError:
        return TextureRef(raw[0])
    return nums[0] if len(nums) == 1 else RGB(*nums[:3])


# ------------------------------------------------------------------ order

def references(m) -> list[str]:
    """The materials `m` names in its parameters when it is kept in a
    renderer's vocabulary (a coating's base, a layered stack's layers):
    LuxRender and LuxCore need them defined first (lux core/context.cpp
    GetMaterial, LuxCore parsematerials.cpp matDefs.GetMaterial)."""
    from ...scene import materials as M
    if not isinstance(m, M.Unknown):
        return []
    if m.source_format == "luxcore":
        return list(m.params.get("base", []))[:1]
    keys = ["string basematerial"] + [f"string namedmaterial{i}" for i in range(1, 5)]
    return [m.params[k][0] for k in keys if k in m.params and m.params[k]]


def definition_order(materials: dict, names=None) -> list[str]:
    """The order of `M.dependency_order` (of `names`, default all) with every
    material also after the ones its kept parameters name (`references`), at
    any depth."""
    from ...scene import materials as M
    order: list[str] = []

    def visit(name: str, stack: tuple = ()) -> None:
        if name in order or name not in materials or name in stack:
            return  # a cycle through kept parameters is the renderer's to refuse
        for dep in references(materials[name]):
            visit(dep, stack + (name,))
        for dep in M.dependency_order(materials, [name]):  # its mixes' parts (and itself, last)
            if dep != name:
                visit(dep, stack + (name,))
        order.append(name)

    for name in M.dependency_order(materials, names):
        visit(name)
    return order
