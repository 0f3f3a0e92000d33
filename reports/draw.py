"""Drawing the report's figures: :func:`figure_of` (a job's figure, not written, by its kind
in the registry :data:`reports.figkinds.FIGURES`) and the writers that save each figure
atomically, on a worker pool when there are many, skipping those the figure cache holds
unchanged (:mod:`reports.figcache`).
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # no display: the report only ever writes files


from study.core.record import Record, RecordError  # noqa: E402

from .document import atomic_write  # noqa: E402
from .figcache import (  # noqa: E402
    CACHE_FILE,
    cache_text,
    cached_size,
    code_key,
    figure_key,
    file_digest,
    new_entry,
    read_cache,
)
from .figkinds import FIGURES  # noqa: E402
from .jobs import FigJob, record_paths  # noqa: E402
from .style import Palette, literal_text, user_texts  # noqa: E402

#: Figures drawn on a worker pool when there are at least this many (and jobs > 1).
POOL_MIN = 6


#: Resolution of the PNG figures (dots per inch): 700 px across an IEEE column.
PNG_DPI = 200


def _draw_all(
    jobs: list[FigJob], folder: Path, colors: dict, n_jobs, say, formats=("svg",)
) -> list:
    """Draw every job into ``folder/<name>.svg`` (and the other ``formats``) but those the
    figure cache holds unchanged (:mod:`reports.figcache`: same inputs, same code, files
    intact), and write the cache's index beside ``folder``; returns [(number, why)] of those
    that failed (a figure that cannot be drawn is noted, it does not take the report down)."""
    extra = tuple(f for f in formats if f != "svg")
    out = folder.parent
    old = read_cache(out)
    keys = _keys(jobs, colors)
    entries: dict[str, dict] = {}
    todo = []
    for j, key in zip(jobs, keys, strict=True):
        size = None if key is None else cached_size(old.get(j.name), key, _svg(folder, j), extra)
        if size is None:
            todo.append(j)
        else:  # unchanged: its files stay, the document needs only its size
            j.width, j.height = size
            entries[j.name] = old[j.name]
    if len(todo) < len(jobs):
        say(f"figures: {len(jobs) - len(todo)} of {len(jobs)} unchanged (figure cache)")
    failed = _draw_jobs(todo, folder, colors, n_jobs, say, extra)
    bad = {n for n, _ in failed}
    drawn = {id(j) for j in todo}
    for j, key in zip(jobs, keys, strict=True):
        if id(j) in drawn and j.number not in bad and key is not None:
            entries[j.name] = new_entry(key, _svg(folder, j), extra, (j.width, j.height))
    try:
        atomic_write(out / CACHE_FILE, cache_text(entries))
    except Exception as exc:  # noqa: BLE001 - only a cache: the report goes on without it
        say(f"figures: the figure cache was not written ({exc}); the next report draws all")
    return sorted(failed)


def _svg(folder: Path, job: FigJob) -> Path:
    return folder / f"{job.name}.svg"


def _keys(jobs: Sequence[FigJob], colors: dict) -> list[str | None]:
    """Each job's cache key (:func:`reports.figcache.figure_key`), or None when one of its
    records cannot be read or is not its folder's run (then it is drawn, and fails as it
    would without the cache). Each record is read (hashed) once."""
    base = code_key()
    digests: dict[str, str | None] = {}

    def digest(path: str) -> str | None:
        if path not in digests:
            try:
                Record.read_meta(path, checked=True)  # the check Record.load makes
                digests[path] = file_digest(path)
            except (OSError, RecordError):
                digests[path] = None
        return digests[path]

    keys = []
    for j in jobs:
        recs = {p: digest(p) for p in record_paths(j.payload)}
        ok = all(d is not None for d in recs.values())
        keys.append(figure_key(base, j.kind, j.payload, colors, recs) if ok else None)
    return keys


def _draw_jobs(jobs: list[FigJob], folder: Path, colors: dict, n_jobs, say, extra) -> list:
    """Draw ``jobs`` (on a pool of ``n_jobs`` forked workers when there are many); returns
    [(number, why)] of those that failed, and sets each drawn job's width and height."""
    n_jobs = n_jobs if n_jobs is not None else min(2, os.cpu_count() or 1)
    tasks = [(j.kind, j.payload, str(_svg(folder, j)), colors, extra) for j in jobs]
    # Figures of the same runs (a panel's comparison, tensions and control input all start
    # with its reference run) are drawn together, so each record is read once.
    bundles: dict[str, list[int]] = {}
    for k, j in enumerate(jobs):
        runs = j.payload.get("runs")
        key = next(iter(runs.values())) if isinstance(runs, dict) and runs else j.name
        bundles.setdefault(key, []).append(k)
    failed = []
    done = 0

    def report(k, result):
        nonlocal done
        err, jobs[k].width, jobs[k].height = result
        done += 1
        if err:
            failed.append((jobs[k].number, err))
        if done % 5 == 0 or done == len(jobs):
            say(f"figures {done}/{len(jobs)}")

    if n_jobs > 1 and len(jobs) >= POOL_MIN and hasattr(os, "fork"):
        import multiprocessing as mp
        from concurrent.futures import ProcessPoolExecutor

        # The biggest bundles (record figures) first; the summary figures fill the gaps.
        order = sorted(bundles.values(), key=len, reverse=True)
        with ProcessPoolExecutor(n_jobs, mp_context=mp.get_context("fork")) as pool:
            futs = [pool.submit(_draw_bundle, [tasks[k] for k in ks]) for ks in order]
            for ks, fut in zip(order, futs, strict=True):
                for k, result in zip(ks, fut.result(), strict=True):
                    report(k, result)
    else:
        for ks in bundles.values():
            for k, result in zip(ks, _draw_bundle([tasks[k] for k in ks]), strict=True):
                report(k, result)
    return failed


def _draw_bundle(tasks: Sequence[tuple]) -> list[tuple[str, float, float]]:
    """:func:`_draw` each task, sharing the records they read."""
    cache: dict[str, Record] = {}
    return [_draw(*t, cache=cache) for t in tasks]


def figure_of(kind: str, payload: dict, colors: Sequence[str] = (), cache: dict | None = None):
    """The figure of one job (not written): what :func:`_draw` saves, and what the tests check
    against the figure rules.

    Parameters
    ----------
    kind : str
        A :class:`FigJob` kind, a key of :data:`reports.figkinds.FIGURES` ("glance", "sweep",
        "trend", "headroom", "heatmap", "robustness", "rigs", "compare", "tensions",
        "torque_index", "control_input", "rig", "solve_times").
    payload : dict
        The job's plain data.
    colors : sequence of str
        The report's controller labels (:class:`reports.style.Palette`: every figure agrees).
    cache : dict, optional
        Records already read, by path (filled as records are read); figures never modify them.

    Raises
    ------
    ValueError
        For an unknown kind.
    """
    try:
        draw = FIGURES[kind]
    except KeyError:
        raise ValueError(f"unknown figure kind {kind!r}") from None
    cache = {} if cache is None else cache

    def load(path: str) -> Record:
        if path not in cache:
            cache[path] = Record.load(path, checked=True)  # its folder's run (record.foreign)
        return cache[path]

    return draw(payload, Palette(colors), load)


def _draw(
    kind: str,
    payload: dict,
    path: str,
    colors: Sequence[str],
    extra: Sequence[str] = (),
    cache: dict | None = None,
) -> tuple[str, float, float]:
    """Draw one figure and write it (atomically) as SVG, and in each of the ``extra`` formats
    beside it (``png``, ``pdf``); returns ("" or why it failed, the figure's width and height
    in inches: the document prints it at that width, page 1 at most at a height)."""
    import io

    try:
        with literal_text([*colors, *user_texts(payload)]):
            fig = figure_of(kind, payload, colors, cache)
            for fmt in ("svg", *extra):
                buf = io.BytesIO()
                fig.savefig(buf, format=fmt, **({"dpi": PNG_DPI} if fmt == "png" else {}))
                atomic_write(Path(path).with_suffix(f".{fmt}"), buf.getvalue())
        return "", float(fig.get_figwidth()), float(fig.get_figheight())
    except Exception as exc:  # one bad record or figure must not take the report down
        return f"{type(exc).__name__}: {exc}" if str(exc) else type(exc).__name__, 0.0, 0.0
