"""Command line: ``python -m design <command>``, the one entry point behind every Make target.

Exit codes: 0 success, 1 a stage failed (solver failure, unfit surface), 2 bad input
(configuration or surface file), with one line per problem and no traceback.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

__all__ = ["main"]


def _parse_injection(values) -> dict:
    out: dict[str, list] = {}
    for v in values or ():
        axis, level, index = v.split(":")
        out.setdefault(axis, []).append((int(level), int(index)))
    return out


def _cmd_surfaces(args) -> int:
    from .config import load_axis
    from .pipeline import PipelineError, run_surfaces
    from .sweep import DEFAULT_CACHE, SweepFailed

    cfgs = [load_axis(a) for a in args.axis]  # every configuration is checked before any solve
    client = None
    if args.backend == "dask":
        if not args.scheduler:
            print("error: --backend dask needs --scheduler ADDRESS", file=sys.stderr)
            return 2
        try:
            from distributed import Client
        except ImportError:
            print("error: --backend dask needs dask and distributed: pip install '.[dask]'", file=sys.stderr)
            return 2
        client = Client(args.scheduler)
    try:
        run_surfaces(cfgs, Path(args.out), n_jobs=args.jobs, backend=args.backend,
                     cache=None if args.no_cache else Path(args.cache or DEFAULT_CACHE),
                     allow_failures=args.allow_failures, inject_failures=_parse_injection(args.inject_failure))
    except SweepFailed as exc:
        print(f"error: {exc}\nno surface written; solved points are kept in the cache "
              f"(--allow-failures fits without the failed ones)", file=sys.stderr)
        return 1
    except PipelineError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    finally:
        if client is not None:
            client.close()
    return 0


def _cmd_check(args) -> int:
    from .runtime import check_file

    bad = 0
    for path in args.files:
        problems = check_file(path)
        for p in problems:
            print(p)
        bad += bool(problems)
    return 2 if bad else 0


def _cmd_report(args) -> int:
    from .config import load_axis
    from .report import axis_report, reproduction_report
    from .runtime import GainSchedule
    from .tuning import TuningProblem
    from .validation import validate_between, x1_sensitivity

    surfaces, out = Path(args.surfaces), Path(args.out)
    for axis in args.axis:
        cfg = load_axis(axis)
        schedule = GainSchedule.load(surfaces / f"{cfg.axis}.json")
        problem = TuningProblem(cfg)  # one NLP for the validation costs and the X1 study
        validation = validate_between(cfg, schedule, args.density, n_jobs=args.jobs, progress=True, problem=problem)
        pages = axis_report(cfg, out / f"{cfg.axis}.pdf", surfaces, validation, x1_sensitivity(cfg, problem=problem))
        print(f"wrote {out / (cfg.axis + '.pdf')} ({pages} pages)", file=sys.stderr)
    if args.reproduction:
        from .experiments import table2
        from .reproduce import table1

        t1, series = table1(series=True)
        logs: dict = {}
        t2 = table2(surfaces=surfaces, logs=logs)
        pages = reproduction_report(out / "reproduction.pdf", t1, series, t2, logs)
        print(f"wrote {out / 'reproduction.pdf'} ({pages} pages)", file=sys.stderr)
    return 0


def _cmd_bench(args) -> int:
    from . import bench

    return bench.main(Path(args.out), n_jobs=args.jobs)


def _cmd_reproduce(args) -> int:
    from . import reproduce

    return reproduce.main(args.table, as_json=args.json)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m design", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("surfaces", help="sweep, fit and export the gain surfaces")
    p.add_argument("--axis", nargs="+", default=["pitch", "roll"],
                   help="axis names or TOML paths (default: pitch roll)")
    p.add_argument("--out", default="surfaces", help="output folder (default: surfaces)")
    p.add_argument("--jobs", type=int, default=-1, help="parallel workers (default: all cores)")
    p.add_argument("--backend", default="loky", choices=["loky", "sequential", "dask"])
    p.add_argument("--scheduler", help="dask.distributed scheduler address, with --backend dask")
    p.add_argument("--cache", help="per-point cache folder (default: .cache/points)")
    p.add_argument("--no-cache", action="store_true", help="solve every point, cache nothing")
    p.add_argument("--allow-failures", action="store_true",
                   help="fit without points that failed; they are listed in the JSON")
    p.add_argument("--inject-failure", action="append", metavar="AXIS:LEVEL:INDEX", help=argparse.SUPPRESS)
    p.set_defaults(func=_cmd_surfaces)

    p = sub.add_parser("check", help="validate surface JSON files (exit 2 on any problem)")
    p.add_argument("files", nargs="+")
    p.set_defaults(func=_cmd_check)

    p = sub.add_parser("report", help="render the review PDFs into reports/")
    p.add_argument("--axis", nargs="*", default=["pitch", "roll"], help="axes to report (default: pitch roll)")
    p.add_argument("--reproduction", action="store_true", help="also reports/reproduction.pdf")
    p.add_argument("--surfaces", default="surfaces")
    p.add_argument("--out", default="reports")
    p.add_argument("--density", type=int, default=2, help="validation grid: this many times denser in X2 and X3")
    p.add_argument("--jobs", type=int, default=-1)
    p.set_defaults(func=_cmd_report)

    p = sub.add_parser("bench", help="benchmarks: per-point solve against SciPy, sweep scaling, runtime")
    p.add_argument("--out", default="reports/bench.json")
    p.add_argument("--jobs", type=int, default=-1)
    p.set_defaults(func=_cmd_bench)

    p = sub.add_parser("reproduce", help="reproduce the paper's tables")
    p.add_argument("table", choices=["table1", "table2"])
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.set_defaults(func=_cmd_reproduce)

    args = parser.parse_args(argv)
    from .config import ConfigError

    try:
        return args.func(args)
    except ConfigError as exc:
        print(f"configuration error: {exc}", file=sys.stderr)
        return 2
