"""Copying the files a scene refers to (images, nk and spectrum files) into
the output folder, for the writers that reference them by name."""

from __future__ import annotations

import os
from typing import Callable

from ..output import Output


def copy_asset(out: Output, base_dir: str, filename: str, copied: dict[str, str],
               note: Callable[[str, str], None]) -> str:
    """Copy `filename` (relative to `base_dir`, the scene's folder, or
    absolute) into `out` once; returns the name to write, with '/'.

    A relative name inside the scene folder keeps its path; an absolute one or
    one that leaves the folder goes to `assets/`. `copied` remembers what was
    copied (source name -> written name); a missing file is reported through
    `note(code, message)` and its reference still written."""
    if filename in copied:
        return copied[filename]
    src = filename if os.path.isabs(filename) else os.path.join(base_dir, filename)
    rel = os.path.normpath(filename)
    if os.path.isabs(filename) or rel.startswith(".."):
        rel = os.path.join("assets", os.path.basename(filename))
    rel = out.unique(rel)
    if os.path.exists(src):
        out.copy(src, rel)
    else:
        note("missing-file", f"'{filename}' does not exist; the reference is written but no file copied")
    copied[filename] = rel.replace(os.sep, "/")
    return copied[filename]
