"""The output folder: every file a writer makes goes through `Output`.

Files are first written into a hidden staging folder inside the output
folder and moved into place only when the whole conversion has succeeded, so a
failed conversion leaves nothing half-written. Names are relative and checked:
nothing can be written outside the output folder, over one of the input files,
or over an existing file unless `force` is set.
"""

from __future__ import annotations

import os
import shutil
import tempfile

from .diagnostics import SceneError


class Output:
    def __init__(self, outdir: str, *, force: bool = False, protected: list[str] | None = None,
                 renderer: str | None = None):
        self.outdir = os.path.abspath(outdir)
        # The renderer the output is for, when it reads the format its own way
        # (e.g. "rs_pbrt": pbrt-v3 with .hdr environment maps); None: the
        # format's reference renderer.
        self.renderer = renderer
        self.force = force
        self.protected = {os.path.realpath(p) for p in (protected or [])}
        self.files: dict[str, str] = {}  # relative name -> staged path
        self._staging: str | None = None
        self._created_outdir = not os.path.exists(self.outdir)

    def _stage_dir(self) -> str:
        if self._staging is None:
            os.makedirs(self.outdir, exist_ok=True)
            self._staging = tempfile.mkdtemp(prefix=".sceneport-", dir=self.outdir)
        return self._staging

    def check_name(self, relname: str) -> str:
        norm = os.path.normpath(relname)
        if os.path.isabs(relname) or norm.startswith("..") or norm in (".", ""):
            raise SceneError(f"refusing to write '{relname}': outside the output folder")
        return norm.replace(os.sep, "/")

    def path(self, relname: str) -> str:
        """A staged path to write `relname` to (folders made as needed)."""
        rel = self.check_name(relname)
        if rel in self.files:
            return self.files[rel]
        staged = os.path.join(self._stage_dir(), rel)
        os.makedirs(os.path.dirname(staged), exist_ok=True)
        self.files[rel] = staged
        return staged

    def unique(self, relname: str) -> str:
        """`relname`, or a numbered variant not yet used in this output."""
        rel = self.check_name(relname)
        stem, ext = os.path.splitext(rel)
        if ext == ".gz":
            stem, ext2 = os.path.splitext(stem)
            ext = ext2 + ext
        n = 1
        while rel in self.files:
            rel = f"{stem}-{n}{ext}"
            n += 1
        return rel

    def write_text(self, relname: str, text: str) -> str:
        with open(self.path(relname), "w", encoding="utf-8", newline="\n") as f:
            f.write(text)
        return relname

    def copy(self, source: str, relname: str) -> str:
        shutil.copyfile(source, self.path(relname))
        return relname

    def final_path(self, relname: str) -> str:
        return os.path.join(self.outdir, self.check_name(relname))

    def commit(self) -> list[str]:
        """Move every staged file into the output folder; returns their paths."""
        targets = [(rel, staged, self.final_path(rel)) for rel, staged in sorted(self.files.items())]
        for rel, _, final in targets:
            real = os.path.realpath(final)
            if real in self.protected:
                self.abort()
                raise SceneError(f"refusing to overwrite the input file '{final}'")
            if os.path.exists(final) and not self.force:
                self.abort()
                raise SceneError(f"'{final}' exists (use --force to overwrite)")
        done = []
        for rel, staged, final in targets:
            os.makedirs(os.path.dirname(final), exist_ok=True)
            os.replace(staged, final)
            done.append(final)
        self._remove_staging()
        return done

    def _remove_staging(self) -> None:
        if self._staging is not None:
            shutil.rmtree(self._staging, ignore_errors=True)
            self._staging = None

    def abort(self) -> None:
        """Remove everything staged (and the output folder if we made it)."""
        self._remove_staging()
        if self._created_outdir and os.path.isdir(self.outdir) and not os.listdir(self.outdir):
            os.rmdir(self.outdir)
