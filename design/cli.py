"""Command line: ``python -m design <command>``, the one entry point behind every Make target.

Exit codes: 0 success, 1 a stage failed (solver failure, unfit surface), 2 bad input
(configuration or surface file), 128 + N when stopped by signal N (130 Ctrl-C, 143
SIGTERM), with one line per problem and no traceback.
"""

from __future__ import annotations

import argparse
import sys
import warnings
from pathlib import Path

from . import arguments as arg
from .arguments import UsageError
from .runtime.contract import AXES

__all__ = ["main"]


def _dask_client(args):
    """A distributed.Client for ``--backend dask``, or None."""
    if args.backend != "dask":
        return None
    if not args.scheduler:
        raise UsageError("--backend dask needs --scheduler ADDRESS")
    try:
        from distributed import Client
    except ImportError:
        raise UsageError("--backend dask needs dask and distributed: pip install '.[dask]'") from None
    return Client(args.scheduler)


def _cmd_surfaces(args) -> int:
    from .config import load_axis
    from .fit.pipeline import run_surfaces
    from .tuning.sweep import DEFAULT_CACHE

    out = arg.writable(args.out, folder=True)
    cfgs = [load_axis(arg.axis(a)) for a in args.axis]  # every configuration is checked before any solve
    client = _dask_client(args)
    try:
        run_surfaces(cfgs, out, n_jobs=args.jobs, backend=args.backend,
                     cache=None if args.no_cache else Path(args.cache or DEFAULT_CACHE),
                     allow_failures=args.allow_failures)
    finally:
        if client is not None:
            client.close()
    return 0


def _cmd_paper(args) -> int:
    from .config import load_axis
    from .fit.paper import write_paper_surfaces

    out = arg.writable(args.out, folder=True)
    for axis in args.axis:
        path = write_paper_surfaces(load_axis(arg.axis(axis)), out)
        print(f"wrote {path}", file=sys.stderr)
    return 0


def _cmd_export_c(args) -> int:
    from .atomic import atomic_write_text
    from .firmware.headers import plan_headers

    # every file read and checked, and no two writing one header, before anything is written
    out = None if args.out is None else arg.writable(args.out, folder=True)
    refused = [arg.unreadable(f, "surface file") for f in args.files]
    planned, problems = plan_headers([f for f, r in zip(args.files, refused) if r is None], out)
    problems = [r for r in refused if r] + problems
    for p in problems:
        print(f"error: {p}", file=sys.stderr)
    if problems:
        return 2
    for target, text in planned:
        atomic_write_text(target, text)
        print(f"wrote {target}", file=sys.stderr)
    return 0


def _cmd_check(args) -> int:
    from .runtime.schedule import check_file

    bad = 0
    for path in args.files:
        refused = arg.unreadable(path, "surface file")
        problems = [refused] if refused else check_file(path)
        for p in problems:
            print(p)
        bad += bool(problems)
    return 2 if bad else 0


def _cmd_report(args) -> int:
    from .pages.review import review

    out = arg.writable(args.out, folder=True)
    review(tuple(args.axis), Path(args.surfaces), out, args.reproduction, args.density, args.jobs)
    return 0


def _cmd_bench(args) -> int:
    from . import bench

    return bench.main(arg.writable(args.out, folder=False), n_jobs=args.jobs, only=args.only)


def _cmd_montecarlo(args) -> int:
    from .studies import montecarlo

    out = arg.writable(args.out, folder=False)
    client = _dask_client(args)
    try:
        return montecarlo.main(out, runs=args.runs, seed=args.seed, n_jobs=args.jobs,
                               axes=tuple(map(arg.axis, args.axis)), backend=args.backend)
    finally:
        if client is not None:
            client.close()


def _cmd_coupled(args) -> int:
    from .studies import coupled

    return coupled.main(arg.writable(args.out, folder=False), runs=args.runs, seed=args.seed, n_jobs=args.jobs,
                        montecarlo=not args.no_montecarlo)


def _cmd_calibrate(args) -> int:
    from .studies import calibration

    return calibration.main(arg.writable(args.out, folder=False), samples=args.samples, rounds=args.rounds,
                            others=args.others, n_jobs=args.jobs)


def _cmd_front(args) -> int:
    from .studies import front

    return front.main(arg.writable(args.out, folder=False), n_jobs=args.jobs)


def _cmd_simulate(args) -> int:
    import numpy as np

    from .config import load_axis
    from .firmware.replay import simulated_log, write_log
    from .runtime.schedule import GainSchedule

    log = arg.writable(args.log, folder=False, option="--log") if args.log else None
    cfg = load_axis(arg.axis(args.axis))
    surfaces = Path(arg.readable(args.surfaces, "surface file", "--surfaces") if args.surfaces
                    else f"surfaces/{cfg.axis}.json")
    schedule = GainSchedule.load(surfaces)  # a surface file the runtime refuses stops here, by name
    if schedule.axis != cfg.axis:
        raise UsageError(f"--surfaces {surfaces}: the {schedule.axis} axis's surfaces, not the {cfg.axis} axis's "
                         "(--axis)")
    columns, comment, run = simulated_log(cfg, surfaces, args.case, args.profile, args.sensors, args.seed)
    theta = np.degrees(run["theta"].to_numpy())
    print(f"{cfg.axis}, {args.case}, {args.profile}, {args.sensors} sensors: {len(run)} samples, box tilt within "
          f"[{theta.min():.3f}, {theta.max():.3f}] deg, X3 at the end {run['x3_f'].iloc[-1]:.5g} (true "
          f"{run['x3_true'].iloc[-1]:.5g})")
    if log is not None:
        write_log(log, columns, comment)
        print(f"wrote {log}", file=sys.stderr)
    return 0


def _cmd_replay(args) -> int:
    from .firmware.replay import read_log, replay, summary
    from .pages.replay import replay_figure
    from .runtime.schedule import GainSchedule

    log = read_log(arg.readable(args.log, "sensor log"))
    out = arg.writable(args.out, folder=True)
    schedule = GainSchedule.load(arg.readable(args.surfaces, "surface file", "--surfaces"))
    try:
        result = replay(log, schedule, args.estimator)
    except ValueError as exc:  # a period the surfaces were not designed for
        raise UsageError(f"{args.log}: {exc}") from None
    stem = Path(args.log).stem
    table, figure = out / f"{stem}_replay.csv", out / f"{stem}_replay.png"
    from .atomic import atomic_write_text

    atomic_write_text(table, result.to_csv(index=False, float_format="%.17g"))
    replay_figure(result, figure, f"{args.log} through {args.surfaces}: Python and C")
    lines, ok = summary(result) if args.tolerance is None else summary(result, args.tolerance)
    print(f"{args.log}: {len(result)} samples at {1e3 * log.sample_time:g} ms through {args.surfaces}")
    for line in lines:
        print(f"  {line}")
    if not ok and log.surfaces and Path(log.surfaces).name != Path(args.surfaces).name:
        print(f"  the log's head names the surfaces it ran: {log.surfaces}")
    print(f"wrote {table} and {figure}", file=sys.stderr)
    return 0 if ok else 1


def _cmd_figures(args) -> int:
    from .artefacts import Artefacts
    from .pages.figures import write_figures

    out = arg.writable(args.out, folder=False)
    print(f"wrote {write_figures(out, Artefacts(args.surfaces, args.reports))}", file=sys.stderr)
    return 0


def _cmd_reproduce(args) -> int:
    from .studies import table1

    return table1.main(args.table, as_json=args.json)


def _log_commands(sub) -> None:
    """The sensor log's commands: simulate (--log writes one), replay (steps one through both runtimes)."""
    p = sub.add_parser("simulate", help="simulate one box through the runtime; --log writes the sensor log it got",
                       epilog="example: python -m design simulate --axis roll --case 5kg --profile table2 "
                              "--log /tmp/roll_5kg.csv")
    p.add_argument("--axis", default="pitch", help="axis name or TOML path (default: pitch)")
    p.add_argument("--surfaces", help="surface file (default: surfaces/<axis>.json)")
    p.add_argument("--case", default="3kg-offset", help="a Table 2 case of the configuration (default: 3kg-offset)")
    p.add_argument("--profile", default="stairs", choices=["stairs", "table2"], help="the robot's motion")
    p.add_argument("--sensors", default="noisy", choices=["noisy", "exact"],
                   help="noisy: what a robot has (IMU, gyro, encoders, the command); exact: every signal")
    p.add_argument("--seed", type=arg.seed, default=0, help="the sensor noise's seed (default: 0)")
    p.add_argument("--log", help="write the sensor log (CSV, docs/replay.md) here")
    p.set_defaults(func=_cmd_simulate)

    p = sub.add_parser("replay", help="step a sensor log through the Python and the C runtime side by side",
                       epilog="example: python -m design replay examples/logs/pitch_stairs_3kg.csv "
                              "--surfaces surfaces/pitch.json --out /tmp/replay")
    p.add_argument("log", help="the sensor log (CSV, docs/replay.md)")
    p.add_argument("--surfaces", required=True, help="the surface file the device ran")
    p.add_argument("--estimator", default="identifying", choices=["identifying", "paper"],
                   help="the estimator the device ran: the identifying one (the runtime's default) or the paper's")
    p.add_argument("--tolerance", type=arg.tolerance, default=None,
                   help="a difference to the log's recorded command up to this (N m) is agreement "
                        "(default: 1e-9, the last bits of double precision)")
    p.add_argument("--out", default="build/replay", help="folder of <log>_replay.csv and .png (default: build/replay)")
    p.set_defaults(func=_cmd_replay)


def _front_command(sub) -> None:
    p = sub.add_parser("front", help="the loading sag against the corner Ms over a grid of PIDs (the loading front)",
                       description="Every PID of a log grid of gains meets Table 2's worst loading case of each axis "
                                   "from the start (the true X, exact sensors); its Ms at the 16 loop corners on the "
                                   "loaded and the empty box. Prints per Ms bound the smallest sag any PID reaches "
                                   "and writes every PID's figures and both fronts to --out.",
                       epilog="example: python -m design front --out /tmp/front.json")
    p.add_argument("--out", default="reports/front.json", help="the result (JSON; default %(default)s)")
    p.add_argument("--jobs", type=arg.jobs, default=2, help="workers, one per axis (default 2)")
    p.set_defaults(func=_cmd_front)


def _calibrate_command(sub) -> None:
    p = sub.add_parser("calibrate", help="fit the plant's unknowns so that the paper's controller gives its Table 2",
                       description="Fit the plant parameters the paper does not give (torque lag, delay, "
                                   "friction, damping, pivot height, the platform's ramp and its profile, how long "
                                   "the box rested; the gains' angle unit and how a run starts) so that the paper's "
                                   "surfaces and estimator on the simulated plant give the paper's measured Table 2. "
                                   "Prints the fit per figure, the Jacobian's rank and the plausible set; writes "
                                   "them with the cost's profiles to --out.",
                       epilog="example: python -m design calibrate --samples 200 --rounds 1 --out /tmp/cal.json")
    p.add_argument("--samples", type=arg.count, default=800,
                   help="plants per search round of the paper's own reading (per radian, rested) (default 800)")
    p.add_argument("--rounds", type=arg.count, default=3, help="rounds of the search after the first (default 3)")
    p.add_argument("--others", type=arg.count, default=400,
                   help="plants per round of each other reading of the gains and the start (default 400)")
    p.add_argument("--out", default="reports/calibration.json", help="the result (JSON; default %(default)s)")
    p.add_argument("--jobs", type=arg.jobs, default=-1, help=JOBS_HELP)
    p.set_defaults(func=_cmd_calibrate)


JOBS_HELP = "parallel workers (-1, the default: every core)"
BACKEND_HELP = "where the tasks run: loky (local processes, the default), sequential (this process), dask (--scheduler)"


def _design_commands(sub) -> None:
    """The commands that make and check the surfaces: surfaces, paper-surfaces, export-c, check."""
    p = sub.add_parser("surfaces", help="sweep, fit and export the gain surfaces",
                       epilog="example: python -m design surfaces --axis roll --out /tmp/surfaces --jobs 2")
    p.add_argument("--axis", nargs="+", default=list(AXES),
                   help="axis names or TOML paths (default: pitch roll)")
    p.add_argument("--out", default="surfaces", help="output folder (default: surfaces)")
    p.add_argument("--jobs", type=arg.jobs, default=-1, help=JOBS_HELP)
    p.add_argument("--backend", default="loky", choices=["loky", "sequential", "dask"], help=BACKEND_HELP)
    p.add_argument("--scheduler", help="dask.distributed scheduler address, with --backend dask")
    p.add_argument("--cache", help="per-point cache folder (default: .cache/points)")
    p.add_argument("--no-cache", action="store_true", help="solve every point, cache nothing")
    p.add_argument("--allow-failures", action="store_true",
                   help="fit without points that failed; they are listed in the JSON")
    p.set_defaults(func=_cmd_surfaces)

    p = sub.add_parser("paper-surfaces", help="export the paper's published surfaces (surfaces/paper/<axis>.json)",
                       epilog="example: python -m design paper-surfaces --axis pitch --out /tmp/surfaces")
    p.add_argument("--axis", nargs="+", default=list(AXES), help="axis names or TOML paths (default: pitch roll)")
    p.add_argument("--out", default="surfaces", help="folder; the files go to its paper/ (default: surfaces)")
    p.set_defaults(func=_cmd_paper)

    p = sub.add_parser("export-c", help="write the C header of each surface file (<file>.h) for the C runtime",
                       epilog="example: python -m design export-c surfaces/pitch.json --out /tmp/headers")
    p.add_argument("files", nargs="*", default=["surfaces/pitch.json", "surfaces/roll.json"],
                   help="surface files (default: surfaces/pitch.json surfaces/roll.json)")
    p.add_argument("--out", help="output folder (default: beside each file)")
    p.set_defaults(func=_cmd_export_c)

    p = sub.add_parser("check", help="validate surface JSON files (exit 2 on any problem)",
                       epilog="example: python -m design check surfaces/pitch.json surfaces/roll.json")
    p.add_argument("files", nargs="+", help="surface files (JSON); one line per problem found")
    p.set_defaults(func=_cmd_check)


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m design", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    _design_commands(sub)

    p = sub.add_parser("report", help="render the review PDFs into reports/",
                       epilog="example: python -m design report --axis pitch --out /tmp/reports")
    p.add_argument("--axis", nargs="*", default=list(AXES), help="axes to report (default: pitch roll)")
    p.add_argument("--reproduction", action="store_true", help="also reports/reproduction.pdf")
    p.add_argument("--surfaces", default="surfaces", help="folder of the surface files (default: surfaces)")
    p.add_argument("--out", default="reports",
                   help="folder of the PDFs; the studies' JSON are read from it too (default: reports)")
    p.add_argument("--density", type=arg.count, default=2, help="validation grid: this many times denser in X2 and X3")
    p.add_argument("--jobs", type=arg.jobs, default=-1, help=JOBS_HELP)
    p.set_defaults(func=_cmd_report)

    p = sub.add_parser("figures", help="write the committed outputs' figures as Markdown tables (docs/figures.md)",
                       epilog="example: python -m design figures --out /tmp/figures.md")
    p.add_argument("--surfaces", default="surfaces", help="folder of the surface files (default: surfaces)")
    p.add_argument("--reports", default="reports", help="folder of the studies' JSON (default: reports)")
    p.add_argument("--out", default="docs/figures.md", help="the page to write (default: docs/figures.md)")
    p.set_defaults(func=_cmd_figures)

    p = sub.add_parser("bench", help="benchmarks: per-point solve against SciPy, sweep scaling, runtime",
                       epilog="example: python -m design bench --only surfaces --out /tmp/bench.json")
    p.add_argument("--out", default="reports/bench.json", help="the figures (JSON; default %(default)s)")
    p.add_argument("--only", choices=["surfaces"], help="only the cold `surfaces` stage, its figures updated in --out")
    p.add_argument("--jobs", type=arg.jobs, default=-1, help=JOBS_HELP)
    p.set_defaults(func=_cmd_bench)

    p = sub.add_parser("montecarlo", help="Monte Carlo of the whole chain over random luggage",
                       epilog="example: python -m design montecarlo --axis roll --runs 20 --out /tmp/mc.json")
    p.add_argument("--axis", nargs="+", default=list(AXES), help="axis names or TOML paths (default: pitch roll)")
    p.add_argument("--runs", type=arg.count, help="boxes per axis (default: the configuration's [montecarlo] runs)")
    p.add_argument("--seed", type=arg.seed, help="(default: the configuration's [montecarlo] seed)")
    p.add_argument("--out", default="reports/montecarlo.json", help="the result (JSON; default %(default)s)")
    p.add_argument("--jobs", type=arg.jobs, default=-1, help=JOBS_HELP)
    p.add_argument("--backend", default="loky", choices=["loky", "sequential", "dask"], help=BACKEND_HELP)
    p.add_argument("--scheduler", help="dask.distributed scheduler address, with --backend dask")
    p.set_defaults(func=_cmd_montecarlo)

    p = sub.add_parser("coupled", help="both axes on a coupled 2-DOF gimbal model against the one-axis plants",
                       epilog="example: python -m design coupled --runs 10 --out /tmp/coupled.json")
    p.add_argument("--runs", type=arg.count, help="Monte Carlo boxes (default: the configuration's [montecarlo] runs)")
    p.add_argument("--seed", type=arg.seed, help="(default: the configuration's [montecarlo] seed)")
    p.add_argument("--no-montecarlo", action="store_true", help="Table 2 and its decomposition only")
    p.add_argument("--out", default="reports/coupled.json", help="the result (JSON; default %(default)s)")
    p.add_argument("--jobs", type=arg.jobs, default=-1, help=JOBS_HELP)
    p.set_defaults(func=_cmd_coupled)

    _calibrate_command(sub)
    _front_command(sub)
    _log_commands(sub)

    p = sub.add_parser("reproduce", help="reproduce the paper's tables",
                       epilog="example: python -m design reproduce table1 --json")
    p.add_argument("table", choices=["table1", "table2"],
                   help="table1: the paper's estimator on Table 1's boxes; table2: every controller on Table 2's cases")
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.set_defaults(func=_cmd_reproduce)
    return parser


def _failures():
    """(exception type, exit code, line printed): how a stage's refusal reaches the user."""
    from .config import ConfigError
    from .firmware.driver import CompilerError
    from .firmware.replay import LogError
    from .fit.pipeline import PipelineError
    from .parallel.workers import Stopped
    from .runtime.schedule import SurfaceFileError
    from .tuning.sweep import SweepFailed

    return ((ConfigError, lambda e: 2, "configuration error: {}"), (UsageError, lambda e: 2, "error: {}"),
            (LogError, lambda e: 2, "error: {}"),
            (SurfaceFileError, lambda e: 2, "error: {}"),
            (SweepFailed, lambda e: 1, "error: {}\nno surface written; solved points are kept in the cache "
                                       "(--allow-failures fits without the failed ones)"),
            (PipelineError, lambda e: 1, "error: {}"), (CompilerError, lambda e: 1, "error: {}"),
            (Stopped, lambda e: 128 + e.signum, "{}"))


STOPPED_POOL_ADVICE = r"\d+ tasks which were still being processed by the workers have been cancelled"
"""joblib's warning when a pool is stopped with tasks in flight: a stopped sweep says what it stopped
in its own line (cached points, how to resume), the advice after it is noise."""


def main(argv=None) -> int:
    from .parallel import workers

    args = _parser().parse_args(argv)
    warnings.filterwarnings("ignore", message=STOPPED_POOL_ADVICE, category=UserWarning)
    try:
        with workers.stoppable():  # SIGINT, SIGTERM: one line, exit 128 + N, workers gone, nothing half-written
            return args.func(args)
    except Exception as exc:
        for kind, code, line in _failures():
            if isinstance(exc, kind):
                print(line.format(exc), file=sys.stderr)
                return code(exc)
        raise
