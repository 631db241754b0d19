"""Mesh files read through a read-only memory map: the readers parse the
mapped bytes with numpy, so a large file is never copied into memory first."""

from __future__ import annotations

import mmap

from ..diagnostics import SceneError, SourceLoc


def map_file(path: str, what: str):
    """The bytes of `path` as a read-only mmap (b"" for an empty file).
    `what` names the file in errors ("OBJ file", "serialized mesh file")."""
    try:
        with open(path, "rb") as f:
            try:
                return mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ)
            except ValueError:  # empty file: mmap refuses it
                return b""
    except FileNotFoundError:
        raise SceneError(f"{what} not found", SourceLoc(path), code="missing-file") from None
    except OSError as e:
        raise SceneError(f"cannot read {what}: {e.strerror or e}", SourceLoc(path)) from None


def close_mapped(data) -> None:
    """Close `data` if it is a map; views still alive (in a traceback) leave
    it to the garbage collector."""
    if isinstance(data, mmap.mmap):
        try:
            data.close()
        except BufferError:
            pass
