"""The ``cdr-study`` command line: tracking control of cable-driven robots under limited forces.

Simulate one scenario file, run a study (a sweep of controllers, cases and settings) into a
results folder with a report, benchmark, or print the config reference. Errors in the user's
input (a bad config, an unknown controller) print one message and exit with code 2;
``--debug`` shows the traceback as well.
"""

from __future__ import annotations

import argparse
import contextlib
import re
import sys
import time
import traceback
from importlib import metadata
from pathlib import Path

from .core import interrupts
from .core.bands import BAND, BAND_ANGLE
from .runs.defaults import DEFAULT_RUN_TIMEOUT, MAX_JOBS

# Each command imports what it uses, in its function: the schemas (pydantic), the loop (numba),
# the solvers and the reports (matplotlib, Typst) take about a second to import, which
# ``--version``, ``--help`` and ``list`` need not wait for (tests/test_startup.py).

EXIT_USAGE = 2
EXIT_INTERRUPTED = 130


class UsageError(ValueError):
    """A command-line argument that cannot be used (exit code 2)."""


def _out_path(text: str | None, what: str) -> Path | None:
    """``--out`` as a path; an empty or blank value is refused (it would mean the cwd)."""
    if text is None:
        return None
    if not text.strip():
        raise UsageError(f"--out is empty; give a {what}")
    return Path(text)


@contextlib.contextmanager
def _file_kind_hint(path, want: str):
    """Add "this is a study file: use run" (or the reverse) to a schema error on a file of the
    other kind, whose first error (an unknown top-level key) would otherwise mislead."""
    from .schemas.yamlio import ConfigError

    try:
        yield
    except ConfigError as exc:
        kind = _file_kind(path)
        if kind and kind != want:
            # Its problems as the other kind of file are noise: the command is the mistake.
            use = "cdr-study run" if kind == "study" else "cdr-study simulate"
            raise ConfigError(
                str(path),
                (),
                f"this looks like a {kind} file, not a {want} file: run it with "
                f"'{use} {path}' (as a {want} file it has {exc.count} problem(s))",
            ) from None
        raise


def _file_kind(path) -> str:
    """ "study" or "scenario" from a file's top-level keys, or "" if it is neither or unreadable."""
    from .schemas.yamlio import ConfigError, load_yaml

    try:
        doc, _ = load_yaml(path)
    except (ConfigError, OSError):
        return ""
    if not isinstance(doc, dict):
        return ""
    if "scenario" in doc or "controllers" in doc or "sweep" in doc:
        return "study"
    if "rig" in doc or "controller" in doc or "reference" in doc:
        return "scenario"
    return ""


def _cmd_simulate(args) -> int:
    import numpy as np

    from .core.resultsio import check_target
    from .schemas.scenario import load_scenario

    out = _out_path(args.out, "record file (.npz)")
    with _file_kind_hint(args.config, "scenario"):
        scenario, lines = load_scenario(args.config)
    out = out or Path("results") / f"{scenario.name}.npz"
    check_target(out)  # before the run: a FIFO, a device, a link or a folder is refused
    from plants.compile_note import compile_seconds, track_compiles

    from .loop.warmup import compiling_note
    from .runs.tasks import run_scenario

    track_compiles()  # a first run says on stderr that it compiles, and times it (all kernels)
    before = compile_seconds()
    t0 = time.perf_counter()
    rec = run_scenario(scenario, str(args.config), lines)
    compile_s = compile_seconds() - before
    wall = time.perf_counter() - t0 - compile_s
    names = rec.meta["rig"]["dof_names"]
    rec.save(out)
    err = np.abs(rec.error)
    t_end = rec.t[-1] + scenario.dt if len(rec.t) else 0.0
    print(f"{scenario.name}: status {rec.status} after {t_end:.3f} s")
    if rec.message:
        print(f"  {rec.message.splitlines()[0]}")
    units = rec.meta["rig"].get("dof_units") or ["m"] * len(names)
    if len(rec.t):
        print(
            "  max |error| "
            + ", ".join(
                f"{d} {e:.3g} {u}" for d, e, u in zip(names, err.max(0), units, strict=True)
            )
        )
        print("  max tension " + ", ".join(f"{f:.3g} N" for f in np.nanmax(rec.tension, 0)))
        print(f"  median step {np.nanmedian(rec.solve_time) * 1e6:.1f} us")
    print(f"  record: {out}")
    if compile_s:
        print(f"  run in {wall:.1f} s{compiling_note(compile_s)}")
    return 0 if rec.status == "ok" else 1


def _cmd_run(args) -> int:
    from plants.compile_note import compile_seconds, track_compiles

    from .runs.runner import run_study
    from .schemas.study import load_study

    out = _out_path(args.out, "results folder")
    # The load's checks may compile kernels (the tension distribution's, an MPC's) before
    # any run: the last line counts them with the loop's.
    track_compiles()
    with _file_kind_hint(args.study, "study"):
        resolved = load_study(args.study, args.set or ())
    load_compile_s = compile_seconds()
    n = len(resolved.runs)
    # for the interrupt line: how many of this study's runs are saved (main's handler)
    args.saved_runs = (out, [r.id for r in resolved.runs])
    if not args.quiet:
        print(
            f"{resolved.name}: {n} run(s), executor {args.executor}, jobs {args.jobs}",
            file=sys.stderr,
        )
    results = run_study(
        resolved,
        out,
        jobs=args.jobs,
        executor=args.executor,
        scheduler=args.scheduler,
        progress=None if not args.quiet else False,
        timeout=args.timeout or None,
        force=args.force,
    )
    if not args.quiet:
        _print_runs(results, resolved, verbose=args.verbose)
    pdf = None
    if not args.no_report:
        from reports import make_report

        if not args.quiet:
            print("making the report (figures, tables, report.pdf) ...", file=sys.stderr)
        pdf = make_report(results.out)
    if not args.quiet:
        _print_ending(results, pdf, resolved, load_compile_s)
    faults = _report_faults(pdf) if pdf is not None else 0
    return max(_run_exit_code(results.rows), 1 if faults else 0)


def _run_exit_code(rows) -> int:
    """0 when every run finished, 1 when some run ended in a fault (the statuses a rerun runs
    again: an exception of the controller or the simulator, a timeout). A run that diverged, hit
    the floor or whose solver failed is an outcome of the study, kept and counted by its claims,
    not a failure of the command: a study that asks whether a controller diverges at 10 ms must
    not fail when it does."""
    from .runs.runner import RETRIED_STATUSES

    return 1 if any(r["status"] in RETRIED_STATUSES for r in rows) else 0


def _saved_count(saved_runs) -> tuple[int, int] | None:
    """``(saved, total)`` of a study's runs, or None: a run is saved when its record is in the
    results folder or, for a run the study keeps no record of, its row is (``summary.csv``
    or the journal) with a status a rerun keeps."""
    if not saved_runs:
        return None
    from .runs.runner import saved_rows

    out, ids = saved_runs
    try:
        runs, rows = Path(out) / "runs", saved_rows(Path(out))
        return sum(i in rows or (runs / f"{i}.npz").is_file() for i in ids), len(ids)
    except OSError:
        return None


def _print_runs(results, resolved, *, verbose: bool) -> None:
    """One line per run that is not ok (every run with ``--verbose``): status, name, reason."""
    from .runs.console import case_only_keys, run_lines

    case_keys = case_only_keys(resolved.document.get("sweep"))
    sweep_keys = [c for c in results.columns if c in set(resolved.sweep_keys)]
    for line in run_lines(results.rows, sweep_keys, case_keys, verbose=verbose):
        print(line)


def _print_ending(results, pdf: Path | None, resolved=None, load_compile_s: float = 0.0) -> None:
    """The last lines of ``cdr-study run``: runs by status, the verdict of the study's claims
    (a few lines each) or, for a study that states none, a short table of the tracking
    results (``study.runs.console.result_table``), then where the files are.

    ``load_compile_s``: seconds the study's load spent compiling kernels (before the pass,
    so outside its elapsed time), stated with the pass's own compile."""
    from reports.claims import verdict_lines

    from .runs.console import counts_line

    man = results.manifest()
    elapsed, compile_s = man.get("elapsed", float("nan")), man.get("compile_s", 0.0)
    if not isinstance(compile_s, float) or not 0 < compile_s <= elapsed:
        compile_s = 0.0  # none, or an old manifest's
    if isinstance(elapsed, float) and load_compile_s > 0:
        elapsed, compile_s = elapsed + load_compile_s, compile_s + load_compile_s
    print(
        counts_line(
            man.get("study", results.out.name),
            results.counts(),
            man.get("n_resumed", 0),
            elapsed,
            compile_s,
        )
    )
    try:
        verdict = verdict_lines(results.out)
    except (ValueError, OSError) as exc:  # a claim the summary cannot answer: say so, go on
        verdict = [f"claims: not evaluated ({_one_line(str(exc))})"]
    from .runs.console import case_only_keys, chatter_line, result_table

    sweep_keys, case_keys = [], []
    if resolved is not None:
        sweep_keys = [c for c in results.columns if c in set(resolved.sweep_keys)]
        case_keys = case_only_keys(resolved.document.get("sweep"))
    if not verdict and resolved is not None and not resolved.study.claims:
        verdict = result_table(results.rows, sweep_keys, case_keys, _dof_units(results, resolved))
    for line in verdict:
        print(line)
    line = chatter_line(results.rows, sweep_keys, case_keys)
    if line:
        print(line)
    print(f"summary: {results.out / 'summary.csv'}")
    if pdf is not None:
        print(f"report:  {pdf}")
        _print_outputs(pdf)


def _dof_units(results, resolved=None) -> dict[str, str]:
    """DOF name -> unit of the study's rig(s): from its runs' rigs (a study that keeps no
    records has only their specs), else from each rig's first record ({} if none is
    readable: every DOF is then shown in m)."""
    from .core.record import Record, RecordError

    out: dict[str, str] = {}
    seen: set[str] = set()
    for run in getattr(resolved, "runs", None) or []:
        spec = run.spec.rig if run.spec is not None else None
        key = str(run.scenario["rig"].get("name") or run.scenario["rig"].get("preset"))
        if spec is None or key in seen:  # one rig of each name (the summary's "rig")
            continue
        seen.add(key)
        with contextlib.suppress(Exception):  # a rig that does not build: its DOF stay in m
            rig = spec.build()
            units = getattr(rig, "dof_units", None) or ("m",) * rig.n_dof
            out.update({str(n): str(u) for n, u in zip(rig.dof_names, units, strict=True)})
    if out:
        return out
    firsts = {r.get("rig"): r for r in reversed(results.rows) if r.get("status") == "ok"}
    for row in firsts.values():
        try:
            rig = Record.read_meta(results.out / "runs" / f"{row['id']}.npz").get("rig") or {}
        except RecordError:  # a record that cannot be read: its DOF stay in m
            continue
        names, units = rig.get("dof_names") or [], rig.get("dof_units") or []
        if len(names) == len(units):
            out.update({str(n): str(u) for n, u in zip(names, units, strict=True)})
    return out


def _cmd_report(args) -> int:
    from reports import make_report

    pdf = make_report(
        Path(args.results),
        gif=args.gif,
        formats=args.formats,
        progress=sys.stderr.isatty(),
    )
    print(f"report:  {pdf}")
    _print_outputs(pdf)
    return 1 if _report_faults(pdf) else 0


def _report_faults(pdf: Path) -> int:
    """Print each figure the report could not draw (``contents.json``'s failed figures) on
    stderr; their count (the report is written without them: a fault, exit 1)."""
    import json

    try:
        contents = json.loads((Path(pdf).parent / "contents.json").read_text())
    except (OSError, ValueError):
        return 0
    failed = [c for c in contents if isinstance(c, dict) and c.get("kind") == "failed figure"]
    by_why: dict[str, list[str]] = {}
    for c in failed:  # one line per cause, naming its figures
        by_why.setdefault(str(c.get("why")), []).append(str(c.get("name")))
    for why, names in by_why.items():
        what = (
            f"figure {names[0]}"
            if len(names) == 1
            else f"{len(names)} figures ({', '.join(names)})"
        )
        print(f"error: {what} could not be drawn: {why}", file=sys.stderr)
    return len(failed)


def _print_outputs(pdf: Path) -> None:
    """Where every file of the report went: a line per folder, its count per format."""
    from reports.outputs import output_lines

    for line in output_lines(Path(pdf).parent):
        print(f"  {line}")


def _cmd_plot(args) -> int:
    from reports.quicklook import plot_record

    path = plot_record(args.record, out=args.out, band=args.band, band_angle=args.band_angle)
    if path is not None:
        print(f"figure: {path}")
    return 0


def _cmd_bench(args) -> int:
    from reports.bench_report import bench_report

    from .bench.suite import render_markdown, run_benchmarks, write_markdown

    # The report's timing (on results/section4b, skipped when missing) is the one item that
    # needs reports: the CLI, the only place tying study to reports, adds it.
    extra = {"Report": lambda quick: bench_report(quick=quick)}
    result = run_benchmarks(quick=args.quick, only=args.only, extra=extra)
    if args.docs:
        docs = Path(__file__).resolve().parent.parent / "docs" / "benchmarks.md"
        print(f"benchmarks: {write_markdown(result, docs)}")
    if args.out:
        print(f"benchmarks: {write_markdown(result, args.out)}")
    if not (args.docs or args.out):
        print(render_markdown(result))
    return 0


def _cmd_schema(args) -> int:
    from .schemas.doc import config_reference

    text = config_reference()
    if args.out:
        Path(args.out).write_text(text)
        print(f"config reference: {args.out}")
    else:
        print(text)
    return 0


def _jobs(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if not 1 <= n <= MAX_JOBS:
        raise argparse.ArgumentTypeError(f"must be from 1 to {MAX_JOBS}, got {text}")
    return n


def _seconds(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number of seconds, got {text!r}") from None
    if not (v >= 0 and v < float("inf")):
        raise argparse.ArgumentTypeError(f"must be a finite number >= 0, got {text}")
    return v


def _cmd_list(args) -> int:
    from controllers.registry import available
    from plants.presets import PRESETS
    from plants.rigid_presets import RIGID_PRESETS

    print("rigs:")
    for name, factory in {**PRESETS, **RIGID_PRESETS}.items():
        rig = factory()
        kind = ", rigid platform" if name in RIGID_PRESETS else ""
        print(
            f"  {name:<16} {rig.n_cables} cable(s), DOF {','.join(rig.dof_names)}, "
            f"{rig.mass:g} kg{kind}"
        )
    print("references:")
    for kind in ("constant", "sinusoid", "quintic", "waypoints", "stack", "sum"):
        print(f"  {kind}")
    print("controllers:")
    infos = available()
    w_name = max((len(i.name) for i in infos), default=0)  # columns as wide as their longest
    w_target = max((len(i.target) for i in infos), default=0)
    for info in infos:
        print(f"  {info.name:<{w_name}}  {info.target:<{w_target}}  {info.source}")
    print("  (or any 'module:Class' subclass of controllers.Controller)")
    return 0


class _Parser(argparse.ArgumentParser):
    """Usage errors in one line (exit code 2), like every other bad input."""

    def error(self, message: str):
        self.exit(EXIT_USAGE, f"error: {self.prog}: {message} (see {self.prog} --help)\n")


def plain(text: str) -> str:
    """A docstring as plain text for ``--help``: no RST markup (double backticks, roles)."""
    text = re.sub(r":[a-z]+:`~?([^`]+)`", lambda m: m.group(1).rpartition(".")[2], text)
    return re.sub(r"``([^`]+)``", r"\1", text).strip()


def _version() -> str:
    try:
        return metadata.version("cdr-study")
    except metadata.PackageNotFoundError:  # run from a source tree that was never installed
        return "unknown (not installed: pip install -e .)"


_EPILOG = """examples:
  cdr-study list
  cdr-study simulate configs/section4a/one_cable_limit2.yaml
  cdr-study run configs/section4b.yaml --jobs 2
  cdr-study report results/section4b

'cdr-study COMMAND --help' describes each command."""


def _add_simulate(sub) -> None:
    """The ``simulate`` command's arguments."""
    p = sub.add_parser(
        "simulate",
        help="run one scenario file and save its record",
        description="Run one scenario file (rig, limits, reference, controller, duration) and "
        "save its record (.npz: time, state, reference, commanded and delivered force, "
        "tensions, controller signals: those the figures and metrics read, the others with "
        "the scenario's 'signals: all'). Prints the status, the max |error| per DOF and the "
        "max tension. Exit code 0 when the run ends ok, 1 when it does not (diverged, "
        "controller error), 2 for a bad file.",
    )
    p.add_argument("config", help="scenario YAML")
    p.add_argument("--out", help="record path (.npz); default results/<name>.npz")
    p.set_defaults(func=_cmd_simulate)


def _add_run(sub) -> None:
    """The ``run`` command's arguments."""
    p = sub.add_parser(
        "run",
        help="run a study (sweep) in parallel; resumable",
        description="Run a study file: every run of its sweep, in parallel, "
        "skipping runs already in the output folder, then make its report. Shows a progress "
        "bar (on a terminal), one line per run that did not end ok, and ends with the runs "
        "by status and the paths of summary.csv and the report. Exit code 0 when every run "
        "finished (ok, or an outcome such as diverged or hit_floor), 1 when some run ended in "
        "a fault (controller_error, error, timeout: see summary.csv; a rerun runs them "
        "again), 2 for a bad study.",
    )
    p.add_argument("study", help="study YAML")
    p.add_argument("--out", help="results folder; default results/<study name>/")
    p.add_argument(
        "--jobs",
        type=_jobs,
        default=2,
        help=f"worker processes, 1 to {MAX_JOBS}; never more than runs to do (default 2)",
    )
    p.add_argument(
        "--timeout",
        type=_seconds,
        default=DEFAULT_RUN_TIMEOUT,
        metavar="SECONDS",
        help="stop a run still going after this and record it as 'timeout' "
        f"(default {DEFAULT_RUN_TIMEOUT:g}; 0: no limit)",
    )
    p.add_argument(
        "--force",
        action="store_true",
        help="run into a folder holding another study: its summary, manifest and the "
        "records of runs not in this study are discarded (and listed)",
    )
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
    p.add_argument(
        "--verbose", action="store_true", help="one line per run, ok ones too (max |error|)"
    )
    p.add_argument("--no-report", action="store_true", help="do not make the report")
    p.set_defaults(func=_cmd_run)


def _add_report(sub) -> None:
    """The ``report`` command's arguments."""
    p = sub.add_parser(
        "report",
        help="figures, tables and report.pdf from a results folder",
        description="Make the report of a results folder written by 'cdr-study run' "
        "(its summary.csv, records and resolved config): figures, tables and report.pdf "
        "in <results>/report/. Nothing is simulated again; a figure whose inputs (its runs'"
        " records and summary rows, the code) did not change since the last report is kept,"
        " not drawn again (<results>/report/figure_cache.json).",
    )
    p.add_argument("results", help="results folder written by 'cdr-study run'")
    p.add_argument("--gif", action="store_true", help="also write an animation of each group")
    p.add_argument(
        "--formats",
        default="svg",
        metavar="LIST",
        help="figure files to write, comma-separated, of svg, png (200 dpi), pdf "
        "(default svg, which report.pdf embeds; each extra format adds about the SVG's time)",
    )
    p.set_defaults(func=_cmd_report)


def _add_plot(sub) -> None:
    """The ``plot`` command's arguments."""
    p = sub.add_parser(
        "plot",
        help="quick look at one record: trajectory, error, force, tensions",
        description="Draw one run record (.npz, from 'cdr-study simulate' or a study's "
        "runs/ folder): the trajectory against the target, the tracking error with the "
        "envelope band, the generalised force against the box, and the cable tensions. "
        "On screen, or to a file with --out.",
    )
    p.add_argument("record", help="run record (.npz)")
    p.add_argument("--out", help="figure file to write (.png, .pdf or .svg); default: show it")
    p.add_argument(
        "--band", type=float, default=BAND, help=f"recovery band for the marks, m (default {BAND})"
    )
    p.add_argument(
        "--band-angle",
        type=float,
        default=BAND_ANGLE,
        help=f"recovery band for the marks of a rigid platform's angles, rad "
        f"(default {BAND_ANGLE})",
    )
    p.set_defaults(func=_cmd_plot)


def _add_bench(sub) -> None:
    """The ``bench`` command's arguments."""
    p = sub.add_parser(
        "bench",
        help="run the benchmarks; Markdown to stdout or --out FILE",
        description="Time the simulator's step, each controller's step, the MPC solvers, "
        "one run's real-time factor and the section4b study with 1 and 2 workers (median and "
        "95th percentile over repeats) and print them as Markdown with the machine and the "
        "library versions (or write them to --out FILE; --docs regenerates "
        "docs/benchmarks.md). Timings depend on the machine and on its load; --quick for a "
        "first look.",
    )
    p.add_argument("--quick", action="store_true", help="short runs, one repeat")
    p.add_argument("--out", help="Markdown file to write (default: print to stdout)")
    p.add_argument(
        "--docs", action="store_true", help="regenerate docs/benchmarks.md (maintainers)"
    )
    p.add_argument("--only", help="run only the items whose title contains this word")
    p.set_defaults(func=_cmd_bench)


def _add_schema(sub) -> None:
    """The ``schema`` command's arguments."""
    p = sub.add_parser(
        "schema",
        help="the config reference (Markdown), from the schema",
        description="Print the reference of scenario and study files (every key, its type, "
        "default, units and meaning, and each built-in controller's parameters) as Markdown, "
        "generated from the validating schemas, so it cannot drift from what is accepted.",
    )
    p.add_argument("--out", help="file to write (default: print)")
    p.set_defaults(func=_cmd_schema)


def _add_list(sub) -> None:
    """The ``list`` command's arguments."""
    p = sub.add_parser(
        "list",
        help="rigs, references and controllers known to the registry",
        description="List the rig presets (cables, DOF, mass), the reference kinds and the "
        "controllers a config can name: built-ins and installed entry points "
        "(group cdr_study.controllers), each with the module:Class it resolves to.",
    )
    p.set_defaults(func=_cmd_list)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="cdr-study",
        description=plain(__doc__),
        epilog=_EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {_version()}")
    parser.add_argument("--debug", action="store_true", help="show tracebacks on errors")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    _add_simulate(sub)
    _add_run(sub)
    _add_report(sub)
    _add_plot(sub)
    _add_bench(sub)
    _add_schema(sub)
    _add_list(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)  # SystemExit for --help / --version (0), a usage error (2)
    from .runs._threads import single_threaded_blas

    single_threaded_blas()  # the simulations' small matrices run fastest on one thread
    with interrupts.handled():  # Ctrl-C and SIGTERM stop a study, saving what finished
        return _dispatch(args)


def _input_errors() -> tuple[type[Exception], ...]:
    """The exceptions that mean a bad input: one message, exit code 2.

    Imported when an error is caught, not at start-up: their modules load the schemas, the
    loop and the runner (about a second), which ``cdr-study list`` does not need.
    """
    from reports.errors import ReportError

    from .core.record import RecordError
    from .core.resultsio import ResultsError
    from .loop.timing import SimulationError
    from .runs.runner import RunnerError
    from .schemas.yamlio import ConfigError

    return (
        ConfigError,
        RunnerError,
        SimulationError,
        ReportError,
        ResultsError,
        RecordError,
        UsageError,
    )


def _error_message(exc: Exception) -> str | None:
    """The one message of an error the user can mend, or None for a fault (re-raised)."""
    from .schemas.yamlio import ConfigError

    if isinstance(exc, _input_errors()):
        # A config error is a block when it lists several problems (one line each).
        return str(exc) if isinstance(exc, ConfigError) else _one_line(str(exc))
    if isinstance(exc, OSError):  # e.g. --out names a file, a full disk, an unwritable folder
        where = f": {exc.filename}" if exc.filename else ""
        return f"{exc.strerror or _one_line(str(exc))}{where}"
    if isinstance(exc, RecursionError):
        return "input nested too deeply to be read"
    return None


def _dispatch(args) -> int:
    try:
        return args.func(args)
    except Exception as exc:
        message = _error_message(exc)
        if message is None:
            raise
        return _fail(args, message)
    except KeyboardInterrupt as exc:
        if not interrupts.is_user_interrupt(exc) and not interrupts.requested():
            # Raised by a user's controller outside a run's loop (never the user's Ctrl-C).
            return _fail(args, "a controller raised KeyboardInterrupt", code=1)
        what = f" ({exc.args[0]})" if exc.args and str(exc.args[0]).startswith("signal") else ""
        saved = (
            ": the runs that finished are saved; run the same command again to resume"
            if args.command == "run"
            else ""
        )
        counted = _saved_count(getattr(args, "saved_runs", None))
        if counted is not None:
            done, total = counted
            saved = (
                f": {done} of {total} run(s) are saved; run the same command again to run "
                f"the other {total - done}"
            )
        print(f"interrupted{what}{saved}", file=sys.stderr)
        return EXIT_INTERRUPTED
    except SystemExit as exc:
        if exc.code in (None, 0) or not isinstance(exc.code, int):
            # A controller's sys.exit() must not pass for success.
            return _fail(args, f"a controller raised SystemExit (sys.exit({exc.code!r}))", code=1)
        raise


def _one_line(text: str) -> str:
    return " ".join(text.split()) if "\n" in text else text


def _fail(args, message: str, code: int = EXIT_USAGE) -> int:
    if args.debug:
        traceback.print_exc()
    from .core.text import terminal

    # (a message may quote a file's or a controller's text: no raw escape reaches the terminal)
    print(f"error: {terminal(message)}", file=sys.stderr)
    return code


if __name__ == "__main__":
    sys.exit(main())
