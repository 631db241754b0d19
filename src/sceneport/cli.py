"""The command line: `sceneport convert | info | formats`. The only place
(with api's callers) that prints or exits."""

from __future__ import annotations

import argparse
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
        import json  # only when a report is asked for: start-up time
        with open(path, "w", encoding="utf-8") as f:
            json.dump(payload, f, indent=2)
            f.write("\n")


def _defines(items: list[str] | None) -> dict[str, str] | None:
    """`-D name=value` options as a dict."""
    if not items:
        return None
    out = {}
    for item in items:
        name, eq, value = item.partition("=")
        if not eq or not name:
            raise SceneError(f"-D takes name=value, not '{item}'")
        out[name] = value
    return out


def _is_batch(inputs: list[str]) -> bool:
    return len(inputs) > 1 or os.path.isdir(inputs[0])


def cmd_convert(args) -> int:
    targets = [t for t in args.to.split(",") if t]
    if _is_batch(args.input) or len(targets) > 1:
        return cmd_convert_many(args, targets)
    args.input = args.input[0]
    from . import api
    report = {"input": args.input, "to": args.to, "outdir": args.output}
    try:
        result = api.convert(args.input, args.output, args.to, from_format=args.from_format,
                             force=args.force, strict=args.strict, defines=_defines(args.define),
                             renderer=args.renderer)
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


def cmd_convert_many(args, targets: list[str]) -> int:
    """Several scenes (or folders of scenes) and/or several targets."""
    from .batch import convert_many
    from .formats import get_format
    for t in targets:
        get_format(t)  # an unknown target is a usage error before any work
    if args.strict or args.report or args.define or args.from_format:
        print("error: --strict, --report, -D and -f apply to one scene; a batch writes "
              "summary.json and summary.csv in the output folder", file=sys.stderr)
        return EXIT_USAGE
    rows = convert_many(args.input, targets, args.output, jobs=args.jobs, force=args.force,
                        renderer=args.renderer,
                        progress=not args.quiet and sys.stderr.isatty())
    for r in rows:
        if r.status != "ok":
            print(f"{r.status}: {r.input} -> {r.target}: {r.error.splitlines()[0] if r.error else ''}",
                  file=sys.stderr)
    ok = sum(r.status == "ok" for r in rows)
    print(f"converted {ok} of {len(rows)} (scene, target) pairs; summary in "
          f"{_rel(os.path.join(args.output, 'summary.csv'))}")
    return EXIT_OK if ok == len(rows) else EXIT_ERROR


def cmd_verify(args) -> int:
    from .verify.run import verify, verify_many
    targets = [t for t in args.to.split(",") if t]
    from .formats import get_format
    for t in targets:
        get_format(t)
    if _is_batch(args.input):
        results = verify_many(args.input, targets, args.output, width=args.width, spp=args.spp,
                              force=args.force,
                              progress=None if args.quiet else
                              lambda i, scene: print(f"[{i + 1}] {_rel(scene)}", file=sys.stderr))
        print(f"verified {len(results)} scene(s); page: {_rel(os.path.join(args.output, 'index.md'))}")
        return EXIT_OK
    v = verify(args.input[0], targets, args.output, width=args.width, spp=args.spp,
               reference_image=args.reference, source_format=args.from_format, force=args.force)
    ref = v.reference
    print(f"{_rel(v.source)} ({v.source_format}) rendered by {ref.label}: {ref.status}"
          + (f" in {ref.seconds:.2f} s" if ref.seconds is not None else "")
          + (f" - {ref.message}" if ref.message else ""))
    if ref.metrics:
        print(f"  noise (source rendered with two seeds): mae {ref.metrics['mae']:.4f}, "
              f"relmse {ref.metrics['relmse']:.4f}")
    for t in v.targets:
        line = f"  {t.label}: {t.status}"
        if t.seconds is not None:
            line += f", render {t.seconds:.2f} s"
        if t.metrics:
            m = t.metrics
            line += (f", mae {m['mae']:.4f}, relmse {m['relmse']:.4f}, mean ratio "
                     + "/".join(f"{x:.3f}" for x in m["mean_ratio"])
                     + (f", FLIP {m['flip']:.4f}" if m.get("flip") is not None else ""))
        if t.diagnostics:
            line += "; " + ", ".join(f"{n} {c}" for c, n in sorted(t.diagnostics.items()))
        print(line)
        if t.status != "ok" and t.message:
            print("    " + t.message.splitlines()[0][:200])
    print(f"wrote {_rel(v.sheet)} and {_rel(v.report)}")
    return EXIT_OK


def cmd_info(args) -> int:
    from . import api
    from .formats import writable
    try:
        scene = api.read(args.input, args.from_format, defines=_defines(args.define))
        losses = {}
        for f in writable():
            d = api.dry_run(scene, f)
            losses[f] = d
    except SceneError as e:
        print(_fmt_error(e), file=sys.stderr)
        return EXIT_ERROR
    summary = scene.summary()
    if args.json:
        import json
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
    c = sub.add_parser("convert", help="convert a scene (or every scene of folders) to another format")
    c.add_argument("input", nargs="+", help="the scene file; several files or folders convert as a batch")
    c.add_argument("-t", "--to", required=True,
                   help="target format (see `sceneport formats`); a batch takes several, comma-separated")
    c.add_argument("-o", "--output", required=True, help="output folder (created; nothing is written outside it)")
    c.add_argument("-f", "--from", dest="from_format", help="input format (default: detected)")
    c.add_argument("--report", help="write the diagnostics and the files written as JSON to this file")
    c.add_argument("--strict", action="store_true", help="fail (exit 3, nothing written) on any warning")
    c.add_argument("--force", action="store_true", help="overwrite existing files in the output folder")
    c.add_argument("-q", "--quiet", action="store_true", help="do not print notes (or a batch's progress bar)")
    c.add_argument("-D", dest="define", action="append", metavar="NAME=VALUE",
                   help="a value for a Mitsuba scene parameter $NAME (repeatable)")
    c.add_argument("-j", "--jobs", type=int, default=None, help="processes for a batch (default: every core)")
    c.add_argument("--for", dest="renderer", metavar="RENDERER",
                   help="write for a renderer that reads the format its own way: rs_pbrt (pbrt-v3 "
                        "with .hdr environment maps, the only kind it reads)")
    c.set_defaults(func=cmd_convert)
    v = sub.add_parser("verify", help="render a scene and its conversions, and measure the differences")
    v.add_argument("input", nargs="+", help="the scene file; several files or folders give one page for all")
    v.add_argument("-t", "--to", required=True, help="target formats, comma-separated")
    v.add_argument("-o", "--output", required=True, help="output folder for the conversions, renders and report")
    v.add_argument("-f", "--from", dest="from_format", help="input format (default: detected)")
    v.add_argument("--width", type=int, default=64, help="render width in pixels (default 64; aspect kept)")
    v.add_argument("--spp", type=int, default=16, help="samples per pixel (default 16)")
    v.add_argument("--reference", help="an image to compare with instead of rendering the source")
    v.add_argument("--force", action="store_true", help="replace the contents of the output folder")
    v.add_argument("-q", "--quiet", action="store_true")
    v.set_defaults(func=cmd_verify)
    i = sub.add_parser("info", help="what a scene holds and what each target would lose")
    i.add_argument("input")
    i.add_argument("-f", "--from", dest="from_format")
    i.add_argument("--json", action="store_true")
    i.add_argument("-D", dest="define", action="append", metavar="NAME=VALUE")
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
