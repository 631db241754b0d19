"""Benchmark: command-line start-up and small-scene conversion time.

    python bench/bench_cli.py [--runs 15] [--clean]

For a few small conversions (the Cornell box of examples/, as pbrt, and the
same scene written by sceneport as Mitsuba 3 and LuxCore, converted back),
prints
- the wall time of `python -m sceneport convert ... -q` (median of --runs
  fresh processes, with bytecode cached),
- the floors it cannot go below: `python -c pass` and `python -c "import
  numpy"` on this machine (numpy holds every transform of the model),
- where the start-up goes: `-X importtime` of the first conversion, sceneport's
  modules by package (self time summed) and the other modules they pull in,
- the API conversion time (read + write in-process, median).

--clean also times the CLI without this machine's site hooks (python -S with
the same sys.path): a .pth file of this machine imports certifi and with it
importlib.resources, pathlib, tempfile, zipfile and typing before sceneport
starts, which hides what sceneport would pay for those modules elsewhere.

Target: 0.15 s from the command line, 10 ms through the API. The bytecode
must be cached (PYTHONDONTWRITEBYTECODE unset: the children are run without
it, after one warm-up run each).

Not reached from the command line: the floors alone exceed it here. Measured
(2 shared cores under a load of 5-7, so wall times move by 2x between runs;
instruction counts from `valgrind --tool=callgrind`, PYTHONHASHSEED=0, are
the stable measure): pbrt -> mitsuba-3 from 779 to 672 million instructions
(CPU 340 -> 290 ms), of which python with this machine's site hooks is 143
and numpy 295; sceneport's own part from 340 to 234 million. `sceneport
formats` from 773 to 220 million (no numpy, no model). Through the API the
conversions take 8 ms (pbrt or Mitsuba 3 targets) and 24-40 ms (LuxCore:
its writer tessellates spheres in Python). The `python` and `sceneport`
commands of this machine are pyenv shims (bash scripts), which add about
100 ms before Python starts: this script runs sys.executable.
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
EXAMPLE = os.path.join(ROOT, "examples", "cornell", "cornell.pbrt")


def child_env() -> dict:
    env = dict(os.environ)
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    return env


def clean_command() -> list[str]:
    """python without site (no .pth hooks) but with the same module path."""
    path = os.pathsep.join(p for p in sys.path if p)
    return [sys.executable, "-S", "-c", f"import sys; sys.path[:0] = {path!r}.split({os.pathsep!r}); "
            "import runpy; runpy.run_module('sceneport', run_name='__main__', alter_sys=True)"]


def median_wall(cmd: list[str], runs: int, fresh_output: bool = False) -> tuple[float, float]:
    """Median wall time and median CPU time (user + system) of `cmd` in fresh
    processes, in seconds. With `fresh_output`, "-o <new folder>" is appended
    to each run. The CPU time moves less than the wall time when other work
    shares the cores."""
    env = child_env()
    walls, cpus = [], []
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(runs + 1):
            args = cmd + (["-o", os.path.join(tmp, f"o{i}")] if fresh_output else [])
            before = resource.getrusage(resource.RUSAGE_CHILDREN)
            t = time.perf_counter()
            subprocess.run(args, check=True, capture_output=True, env=env)
            wall = time.perf_counter() - t
            after = resource.getrusage(resource.RUSAGE_CHILDREN)
            if i:  # the first run compiles the bytecode
                walls.append(wall)
                cpus.append(after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime)
    return statistics.median(walls), statistics.median(cpus)


def import_profile(cli_args: list[str], outdir: str, runs: int) -> dict[str, float]:
    """Self import time per module (seconds, the least over `runs`: other
    work on the cores only adds to it) of one CLI run."""
    per_module: dict[str, list[float]] = {}
    for i in range(runs):
        r = subprocess.run([sys.executable, "-X", "importtime", "-m", "sceneport", *cli_args,
                            "-o", os.path.join(outdir, f"imp{i}")],
                           check=True, capture_output=True, text=True, env=child_env())
        for line in r.stderr.splitlines():
            if not line.startswith("import time:") or "self [us]" in line:
                continue
            self_us, _cumulative, name = line[len("import time:"):].split("|")
            per_module.setdefault(name.strip(), []).append(int(self_us) / 1e6)
    return {m: min(t) for m, t in per_module.items()}


def group_of(module: str) -> str:
    """sceneport.formats.pbrt.read -> sceneport.formats.pbrt; numpy.x -> numpy."""
    parts = module.split(".")
    if parts[0] != "sceneport":
        return parts[0]
    if parts[1:2] == ["formats"] and len(parts) > 3:
        return ".".join(parts[:3])
    return ".".join(parts[:2])


def print_import_profile(profile: dict[str, float]) -> None:
    groups: dict[str, float] = {}
    for module, t in profile.items():
        groups[group_of(module)] = groups.get(group_of(module), 0.0) + t
    ours = {g: t for g, t in groups.items() if g.startswith("sceneport")}
    others = {g: t for g, t in groups.items() if not g.startswith("sceneport")}
    print(f"  imports: {sum(profile.values()) * 1000:6.1f} ms in all; sceneport's own modules "
          f"{sum(ours.values()) * 1000:.1f} ms:")
    for g, t in sorted(ours.items(), key=lambda kv: -kv[1]):
        print(f"    {g:36s} {t * 1000:6.1f} ms")
    print("  other modules (self time, top 12):")
    for g, t in sorted(others.items(), key=lambda kv: -kv[1])[:12]:
        print(f"    {g:36s} {t * 1000:6.1f} ms")


def api_time(src: str, to: str, runs: int) -> float:
    """Median in-process read + write, in seconds (modules already imported)."""
    import sceneport
    times = []
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(runs + 1):
            t = time.perf_counter()
            sceneport.convert(src, os.path.join(tmp, f"o{i}"), to)
            if i:  # the first pays for the imports
                times.append(time.perf_counter() - t)
    return statistics.median(times)


def make_inputs(tmp: str) -> dict[str, str]:
    """The example as pbrt, and as sceneport writes it in Mitsuba 3 and LuxCore."""
    import sceneport
    return {"pbrt": EXAMPLE,
            "mitsuba-3": sceneport.convert(EXAMPLE, os.path.join(tmp, "mi"), "mitsuba-3").main_file,
            "luxcore": sceneport.convert(EXAMPLE, os.path.join(tmp, "lc"), "luxcore").main_file}


CONVERSIONS = [("pbrt", "mitsuba-3"), ("pbrt", "pbrt-v4"), ("mitsuba-3", "pbrt-v4"),
               ("mitsuba-3", "luxcore"), ("luxcore", "mitsuba-3")]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=15, help="fresh processes per command (median)")
    ap.add_argument("--clean", action="store_true", help="also time the CLI without site hooks (python -S)")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        inputs = make_inputs(tmp)
        print(f"median of {args.runs} fresh processes, wall / CPU (user + system) time; API: in-process median")
        floors = [("python -c pass", [sys.executable, "-c", "pass"]),
                  ("python -c 'import numpy'", [sys.executable, "-c", "import numpy"])]
        if args.clean:
            floors.append(("python -S -c pass", [sys.executable, "-S", "-c", "pass"]))
        for label, cmd in floors:
            wall, cpu = median_wall(cmd, args.runs)
            print(f"  floor {label:26s} {wall * 1000:5.0f} / {cpu * 1000:4.0f} ms")
        print(f"  {'conversion':28s} {'CLI wall / CPU':>16s} {'CLI -S wall / CPU':>18s} {'API':>8s}")
        for src, to in CONVERSIONS:
            cli = ["convert", inputs[src], "--to", to, "-q"]
            wall, cpu = median_wall([sys.executable, "-m", "sceneport", *cli], args.runs, fresh_output=True)
            wall_s, cpu_s = (median_wall(clean_command() + cli, args.runs, fresh_output=True)
                             if args.clean else (float("nan"), float("nan")))
            t_api = api_time(inputs[src], to, args.runs)
            print(f"  {src + ' -> ' + to:28s} {wall * 1000:6.0f} / {cpu * 1000:4.0f} ms "
                  f"{wall_s * 1000:8.0f} / {cpu_s * 1000:4.0f} ms {t_api * 1000:6.1f} ms")
        src, to = CONVERSIONS[0]
        print(f"{src} -> {to}, -X importtime (least of 5):")
        print_import_profile(import_profile(["convert", inputs[src], "--to", to, "-q"], tmp, 5))
    if sys.dont_write_bytecode:
        print("(this process had PYTHONDONTWRITEBYTECODE set; the children were run without it)")


if __name__ == "__main__":
    main()
