"""The command line: `sceneport convert | info | formats`. The only place
(with api's callers) that prints or exits."""

from __future__ import annotations

import argparse
import json
import os
import sys

from .diagnostics import SceneError, SourceLoc

EXIT_OK, EXIT_ERROR, EXIT_USAGE, EXIT_STRICT = 0, 1, 2, 3


def _rel(path: str) -> str:
    try:
        r = os.path.relpath(path)
        return path if r.startswith("..") else r
    except ValueError:
        return path


def _fmt_diag(d) -> str:
    loc = ""
    if d.loc is not None:
        loc = str(SourceLoc(_rel(d.loc.file), d.loc.line, d.loc.col)) + ": "
    return f"{loc}{d.severity}[{d.code}]: {d.message}"


def _fmt_error(e: SceneError) -> str:
    loc = ""
    if e.loc is not None:
        loc = str(SourceLoc(_rel(e.loc.file), e.loc.line, e.loc.col)) + ": "
    return f"{loc}error: {e.message}"


def _print_diags(diags, quiet: bool) -> None:
    for d in diags:
        if quiet and d.severity == "note":
            continue
        print(_fmt_diag(d), file=sys.stderr)


def _report(path: str | None, payload: dict) -> None:
    if path:
        with open(path, "w", encoding="utf-8") as f:
            json.dump(payload, f, indent=2)
            f.write("\n")


def cmd_convert(args) -> int:
    from . import api
    report = {"input": args.input, "to": args.to, "outdir": args.output}
    try:
        result = api.convert(args.input, args.output, args.to, from_format=args.from_format,
                             force=args.force, strict=args.strict)
    except api.StrictError as e:
        _print_diags(e.diagnostics, args.quiet)
        print(f"error: {e.message}", file=sys.stderr)
        report.update(status="strict-failure", diagnostics=[d.to_json() for d in e.diagnostics])
        _report(args.report, report)
        return EXIT_STRICT
    except SceneError as e:
        print(_fmt_error(e), file=sys.stderr)
        report.update(status="error", error=str(e))
        _report(args.report, report)
        return EXIT_ERROR
    _print_diags(result.diagnostics, args.quiet)
    counts = result.diagnostics.counts()
    summary = ", ".join(f"{n} {c}" for c, n in sorted(counts.items())) or "no diagnostics"
    print(f"wrote {_rel(result.main_file)} ({result.scene.source_format} -> {args.to}; "
          f"{len(result.write.files)} file(s); {summary})")
    report.update(status="ok", source_format=result.scene.source_format, main_file=result.main_file,
                  files=result.write.files, diagnostics=[d.to_json() for d in result.diagnostics],
                  counts=counts)
    _report(args.report, report)
    return EXIT_OK


def cmd_info(args) -> int:
    from . import api
    from .formats import writable
    try:
        scene = api.read(args.input, args.from_format)
        losses = {}
        for f in writable():
            d = api.dry_run(scene, f)
            losses[f] = d
    except SceneError as e:
        print(_fmt_error(e), file=sys.stderr)
        return EXIT_ERROR
    summary = scene.summary()
    if args.json:
        out = {"format": scene.source_format, "summary": summary,
               "diagnostics": [d.to_json() for d in scene.diagnostics],
               "targets": {f: [d.to_json() for d in ds] for f, ds in losses.items()}}
        print(json.dumps(out, indent=2))
        return EXIT_OK
    print(f"{_rel(args.input)}: {scene.source_format}")
    for k, v in summary.items():
        if v in ({}, 0):
            continue
        if isinstance(v, dict):
            v = ", ".join(f"{n} {name}" for name, n in v.items())
        print(f"  {k:12s} {v}")
    if len(scene.diagnostics):
        print(f"  reading: {len(scene.diagnostics)} diagnostic(s)")
        for d in scene.diagnostics:
            print("    " + _fmt_diag(d))
    print("  converting to:")
    for f, ds in losses.items():
        relevant = [d for d in ds if d.code in ("approximated", "dropped", "unsupported")]
        print(f"    {f:12s} " + ("no loss reported" if not relevant else f"{len(relevant)} loss(es)"))
        for d in relevant:
            print(f"      {d.code}: {d.message}")
    return EXIT_OK


def cmd_formats(args) -> int:
    from .formats import FORMATS, _load
    _load()
    for name in sorted(FORMATS):
        f = FORMATS[name]
        rw = ("r" if f.read else "-") + ("w" if f.write else "-")
        print(f"{name:12s} {rw}  {', '.join(f.extensions):18s} {f.description}")
    return EXIT_OK


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="sceneport", description="Convert scenes between physically based renderers.")
    p.add_argument("--version", action="version", version=_version())
    sub = p.add_subparsers(dest="command", required=True)
    c = sub.add_parser("convert", help="convert a scene to another format")
    c.add_argument("input", help="the scene file")
    c.add_argument("-t", "--to", required=True, help="target format (see `sceneport formats`)")
    c.add_argument("-o", "--output", required=True, help="output folder (created; nothing is written outside it)")
    c.add_argument("-f", "--from", dest="from_format", help="input format (default: detected)")
    c.add_argument("--report", help="write the diagnostics and the files written as JSON to this file")
    c.add_argument("--strict", action="store_true", help="fail (exit 3, nothing written) on any warning")
    c.add_argument("--force", action="store_true", help="overwrite existing files in the output folder")
    c.add_argument("-q", "--quiet", action="store_true", help="do not print notes")
    c.set_defaults(func=cmd_convert)
    i = sub.add_parser("info", help="what a scene holds and what each target would lose")
    i.add_argument("input")
    i.add_argument("-f", "--from", dest="from_format")
    i.add_argument("--json", action="store_true")
    i.set_defaults(func=cmd_info)
    f = sub.add_parser("formats", help="list the formats")
    f.set_defaults(func=cmd_formats)
    return p


def _version() -> str:
    from . import __version__
    return f"sceneport {__version__}"


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except SceneError as e:
        print(_fmt_error(e), file=sys.stderr)
        return EXIT_ERROR
    except (OSError, MemoryError) as e:
        print(f"error: {e}", file=sys.stderr)
        return EXIT_ERROR


if __name__ == "__main__":
    sys.exit(main())
