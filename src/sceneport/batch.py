"""Batch conversion: every scene found under folders (or given as files),
to each target format, in parallel processes, past failures, with one
summary row per scene and target.

A folder holds main scene files and the files they include; only main files
are converted. A candidate (a file whose extension a reader knows) is a main
file unless another candidate includes it (pbrt/LuxRender `Include`/`Import`,
Mitsuba `<include filename=...>`, LuxCore `scene.file`), or it is a pbrt or
LuxRender file without `WorldBegin`, or a JSON file that is not a Tungsten
scene or a glTF asset.
"""

from __future__ import annotations

import csv
import json
import os
import re
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import asdict, dataclass, field

SCENE_EXTENSIONS = (".pbrt", ".pbrt.gz", ".xml", ".lxs", ".cfg", ".json", ".gltf", ".glb")

_REFERENCES = [
    re.compile(r'^\s*(?:Include|Import)\s+"([^"]+)"', re.M),
    re.compile(r'<include\b[^>]*\bfilename\s*=\s*"([^"]+)"'),
    re.compile(r'^\s*scene\.file\s*=\s*"?([^"\n]+?)"?\s*$', re.M),
]


def _head(path: str, size: int = 1 << 20) -> str:
    try:
        with open(path, "rb") as f:
            data = f.read(size)
    except OSError:
        return ""
    if path.endswith(".gz"):
        import gzip
        import io
        try:
            data = gzip.GzipFile(fileobj=io.BytesIO(data)).read(size)
        except (OSError, EOFError):
            return ""
    return data.decode("utf-8", errors="replace")


def _could_be_main(path: str, text: str) -> bool:
    lower = path.lower()
    if lower.endswith((".pbrt", ".pbrt.gz", ".lxs")):
        return re.search(r"^\s*WorldBegin\b", text, re.M) is not None
    if lower.endswith(".xml"):
        return re.search(r"<scene\b", text) is not None
    if lower.endswith(".cfg"):
        return "scene.file" in text or "scene.camera" in text
    if lower.endswith(".json"):
        return '"primitives"' in text or '"asset"' in text
    return lower.endswith((".gltf", ".glb"))


def find_scenes(paths: list[str]) -> list[str]:
    """The main scene files among `paths` (files are taken as given; folders
    are searched recursively), sorted."""
    given, candidates = [], []
    for p in paths:
        if os.path.isdir(p):
            for root, dirs, files in os.walk(p):
                dirs[:] = sorted(d for d in dirs if not d.startswith("."))
                candidates += [os.path.join(root, f) for f in sorted(files)
                               if f.lower().endswith(SCENE_EXTENSIONS)]
        else:
            given.append(p)
    texts = {c: _head(c) for c in candidates}
    included = set()
    for c, text in texts.items():
        for rx in _REFERENCES:
            for name in rx.findall(text):
                included.add(os.path.normpath(os.path.join(os.path.dirname(c), name.strip())))
    mains = [c for c in candidates if os.path.normpath(c) not in included and _could_be_main(c, texts[c])]
    return sorted(set(given + mains))


@dataclass
class Row:
    input: str
    target: str
    status: str  # ok, error, crash
    seconds: float
    source_format: str = ""
    main_file: str = ""
    error: str = ""
    counts: dict = field(default_factory=dict)


def common_base(scenes: list[str]) -> str:
    """The folder all `scenes` are in (their deepest common folder)."""
    dirs = [os.path.dirname(os.path.abspath(p)) for p in scenes]
    return os.path.commonpath(dirs) if dirs else "."


def _output_folder(input_path: str, base: str, outdir: str, target: str) -> str:
    """outdir/<input relative to `base`, extension dropped>/<target>: unique
    for every scene of a batch, and readable."""
    rel = os.path.relpath(os.path.abspath(input_path), base)
    stem = rel[: -len(".pbrt.gz")] if rel.endswith(".pbrt.gz") else os.path.splitext(rel)[0]
    return os.path.join(outdir, stem, target)


def convert_one(input_path: str, target: str, out: str, force: bool, renderer: str | None = None) -> Row:
    from . import api
    from .diagnostics import SceneError
    start = time.perf_counter()
    try:
        result = api.convert(input_path, out, target, force=force,
                             renderer=renderer if renderer in api.RENDERER_FLAVOURS.get(target, ()) else None)
    except SceneError as e:
        return Row(input_path, target, "error", time.perf_counter() - start, error=str(e))
    except Exception as e:  # noqa: BLE001 - one bad scene must not stop a batch
        return Row(input_path, target, "crash", time.perf_counter() - start,
                   error=f"{type(e).__name__}: {e}")
    return Row(input_path, target, "ok", time.perf_counter() - start, result.scene.source_format,
               result.main_file, counts=result.diagnostics.counts())


def convert_many(paths: list[str], targets: list[str], outdir: str, *, jobs: int | None = None,
                 force: bool = False, progress: bool = True, renderer: str | None = None) -> list[Row]:
    """Convert every scene found in `paths` to every target, in `jobs`
    processes; write `outdir/summary.json` and `outdir/summary.csv`."""
    scenes = find_scenes(paths)
    base = common_base(scenes)
    tasks = [(s, t, _output_folder(s, base, outdir, t)) for s in scenes for t in targets]
    rows: list[Row] = []
    bar = _progress(len(tasks), progress)
    jobs = jobs or os.cpu_count() or 1
    if jobs == 1 or len(tasks) <= 1:
        for s, t, o in tasks:
            rows.append(convert_one(s, t, o, force, renderer))
            bar(rows[-1])
    else:
        with ProcessPoolExecutor(max_workers=jobs) as pool:
            futures = [pool.submit(convert_one, s, t, o, force, renderer) for s, t, o in tasks]
            for fut in as_completed(futures):
                rows.append(fut.result())
                bar(rows[-1])
    bar(None)
    rows.sort(key=lambda r: (r.input, r.target))
    write_summary(rows, outdir)
    return rows


def _progress(total: int, enabled: bool):
    """A callback advancing a progress bar on stderr (tqdm when installed)."""
    if not enabled or total == 0:
        return lambda row: None
    try:
        from tqdm import tqdm
        bar = tqdm(total=total, unit="scene", file=sys.stderr, leave=True)
    except ImportError:
        bar = None
    done = [0]

    def step(row):
        if row is None:
            if bar is not None:
                bar.close()
            return
        done[0] += 1
        if bar is not None:
            bar.set_postfix_str(os.path.basename(row.input)[:30])
            bar.update(1)
        else:
            print(f"[{done[0]}/{total}] {row.status:5} {row.input} -> {row.target}", file=sys.stderr)
    return step


def write_summary(rows: list[Row], outdir: str) -> None:
    os.makedirs(outdir, exist_ok=True)
    with open(os.path.join(outdir, "summary.json"), "w", encoding="utf-8") as f:
        json.dump([asdict(r) for r in rows], f, indent=2)
        f.write("\n")
    codes = sorted({c for r in rows for c in r.counts})
    with open(os.path.join(outdir, "summary.csv"), "w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        w.writerow(["input", "target", "status", "seconds", "source_format", "error"] + codes)
        for r in rows:
            w.writerow([r.input, r.target, r.status, f"{r.seconds:.3f}", r.source_format,
                        r.error.splitlines()[0] if r.error else ""] + [r.counts.get(c, 0) for c in codes])
