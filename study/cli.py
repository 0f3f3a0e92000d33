"""The ``cdr-study`` command line.

Errors in the user's input (a bad config, an unknown controller) print one message and exit
with code 2; ``--debug`` shows the traceback as well.
"""

from __future__ import annotations

import argparse
import sys
import traceback
from pathlib import Path

import numpy as np

from .runner import RunnerError
from .yamlio import ConfigError

EXIT_USAGE = 2


def _cmd_simulate(args) -> int:
    from .config import load_scenario

    scenario, lines = load_scenario(args.config)
    rec = scenario.run(str(args.config), lines)
    names = rec.meta["rig"]["dof_names"]
    out = Path(args.out) if args.out else Path("results") / f"{scenario.name}.npz"
    rec.save(out)
    err = np.abs(rec.error)
    t_end = rec.t[-1] + scenario.dt if len(rec.t) else 0.0
    print(f"{scenario.name}: status {rec.status} after {t_end:.3f} s")
    if rec.message:
        print(f"  {rec.message.splitlines()[0]}")
    if len(rec.t):
        print(
            "  max |error| "
            + ", ".join(f"{d} {e:.3g} m" for d, e in zip(names, err.max(0), strict=True))
        )
        print("  max tension " + ", ".join(f"{f:.3g} N" for f in np.nanmax(rec.tension, 0)))
        print(f"  median step {np.nanmedian(rec.solve_time) * 1e6:.1f} us")
    print(f"  record: {out}")
    return 0 if rec.status == "ok" else 1


def _cmd_run(args) -> int:
    from .runner import run_study
    from .studyconfig import load_study

    resolved = load_study(args.study, args.set or ())
    n = len(resolved.runs)
    if not args.quiet:
        print(
            f"{resolved.name}: {n} run(s), executor {args.executor}, jobs {args.jobs}",
            file=sys.stderr,
        )
    results = run_study(
        resolved,
        args.out,
        jobs=args.jobs,
        executor=args.executor,
        scheduler=args.scheduler,
        progress=None if not args.quiet else False,
    )
    if not args.quiet:
        print(results.describe())
    if not args.no_report:
        # The report step (reports.make_report) is written by another part of the project; until
        # it exists, a run simply has no report. Guarded on ImportError/AttributeError only, so
        # an error inside an existing report function is still shown.
        try:
            import reports

            make_report = reports.make_report
        except (ImportError, AttributeError):
            make_report = None
        if make_report is not None:
            make_report(results.out)
    return 0 if not results.failed else 1


def _jobs(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if n < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {n}")
    return n


def _cmd_list(args) -> int:
    from controllers.registry import available
    from plants.presets import PRESETS

    print("rigs:")
    for name, factory in PRESETS.items():
        rig = factory()
        print(f"  {name:<12} {rig.n_cables} cable(s), DOF {','.join(rig.dof_names)}, {rig.mass} kg")
    print("references:")
    for kind in ("constant", "sinusoid", "quintic", "waypoints", "stack", "sum"):
        print(f"  {kind}")
    print("controllers:")
    for info in available():
        print(f"  {info.name:<14} {info.target:<48} {info.source}")
    print("  (or any 'module:Class' subclass of controllers.Controller)")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="cdr-study", description=__doc__.splitlines()[0])
    parser.add_argument("--debug", action="store_true", help="show tracebacks on errors")
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("simulate", help="run one scenario file and save its record")
    p.add_argument("config", help="scenario YAML")
    p.add_argument("--out", help="record path (.npz); default results/<name>.npz")
    p.set_defaults(func=_cmd_simulate)

    p = sub.add_parser(
        "run",
        help="run a study (sweep) in parallel; resumable",
        description="Run a study file: every run of its sweep, in parallel, "
        "skipping runs already in the output folder. Exit code 0 when every run "
        "is ok, 1 when some run failed (see summary.csv), 2 for a bad study.",
    )
    p.add_argument("study", help="study YAML")
    p.add_argument("--out", help="results folder; default results/<study name>/")
    p.add_argument("--jobs", type=_jobs, default=2, help="worker processes (default 2)")
    p.add_argument(
        "--executor",
        choices=("local", "dask"),
        default="local",
        help="local process pool (default) or dask.distributed",
    )
    p.add_argument(
        "--scheduler",
        metavar="ADDR",
        help="Dask scheduler address; default a LocalCluster on 127.0.0.1",
    )
    p.add_argument(
        "--set",
        action="append",
        metavar="KEY.PATH=VALUE",
        help="override a key of the study (value read as YAML); repeatable",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar, no summary")
    p.add_argument("--no-report", action="store_true", help="do not make the report")
    p.set_defaults(func=_cmd_run)

    p = sub.add_parser("list", help="rigs, references and controllers known to the registry")
    p.set_defaults(func=_cmd_list)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except (ConfigError, RunnerError) as exc:
        if args.debug:
            traceback.print_exc()
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
