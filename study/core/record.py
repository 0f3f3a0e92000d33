"""The record of one run: plain, time-major numpy arrays with documented names and units.

Plant-rate arrays have one row per plant step ``k`` (time ``t[k] = k dt``): the state at the
start of the step and the input applied during it; a run has ``K`` plant steps (fewer than
``duration / dt`` if it stopped early). Controller-rate arrays have one row per control step:
``J = ceil(K / ratio)`` of them, ``ratio`` plant steps to a control period, the last period cut
short when ``K`` is not a whole number of periods. Saved as one ``.npz`` (record format 5, no
pickle) in which each array is the member of its own name, of the shape below:
``np.load(path)["x"]`` is ``x``. An array whose rows are all the same (bit for bit; two rows
or more) is stored as its one row, shape ``(1, ...)``: ``(1, n_cables)`` for a constant
``tension_lower``, ``(1,)`` for ``ctrl_status`` of a run without events. That row broadcasts
against the arrays of its rate (``data["tension"] - data["tension_lower"]`` pairs every row
with it); ``np.broadcast_to(row, (K, *row.shape[1:]))`` is the full array, and
:meth:`Record.load` gives it in full. Text is stored as unicode in its widest value's width,
the metadata as JSON text (:mod:`study.core.recordio`).

=================  ====================  =======  ==========================================
name               shape                 unit     meaning
=================  ====================  =======  ==========================================
t                  (K,)                  s        plant time
x, xdot            (K, n_dof)            m, m/s   platform position, velocity
xd, xd_dot, xd_ddot (K, n_dof)           m, ...   reference position, velocity, acceleration
w_cmd              (K, n_dof)            N        generalised force commanded (held)
w_applied          (K, n_dof)            N        generalised force the cables delivered
tension            (K, n_cables)         N        applied tensions
tension_lower/upper (K, n_cables)        N        tension bounds in force
box_lower/upper    (K, n_dof)            N        box on w in force (+-inf if none)
limit_active       (K, n_dof)            bool     delivered differs from commanded
unreachable        (K,)                  bool     command not realisable within the bounds
t_ctrl             (J,)                  s        control-step times
step_time          (J,)                  s        wall time of each ``controller.step``
solver_time        (J,)                  s        the controller's timing of its solver
                                                  (NaN if none; ``Command.solver_time``)
ctrl_status        (J,)                  -        controller status per step
sig_<name>         (J, ...)              -        the controller's own signals (one declared
                                                  ``record="on_request"`` only when the run
                                                  asked for it)
<name>             (K, ...)              -        a signal declared ``plant_rate``, held over
                                                  each plant step (e.g. the envelope
                                                  controller's ``env_lower``/``env_upper``)
obs_x, obs_xdot    (J, n_dof)            m, m/s   what the controller saw (a sensor that
                                                  records it, ``docs/effects.md``)
tension_cmd        (K, n_cables)         N        with a drive (``effects.drive``): the
                                                  tensions commanded to the winches;
                                                  ``tension`` is then what the cables
                                                  carried (also ``w_cmd_applied``,
                                                  ``torque_index``, ``motor_torque``,
                                                  ``drum_rate``, ``slack``)
=================  ====================  =======  ==========================================

The controller's signals are its own: ``meta["signals"]`` carries the units and meaning it
declares (:class:`controllers.base.Signal`); ``meta["signals_left_out"]`` the declared signals
this record leaves out (declared ``record="on_request"`` and not asked for:
``simulate(signals=...)``, the scenario key ``signals``; ``docs/controller-api.md``). A record
without that key (written before it existed) holds every signal its run emitted. A 5 s
one-cable envelope run at 1 kHz saves as 575 kB with the default signals (24 arrays, 115 bytes
a plant step), 898 kB with every one (36 arrays, 180 bytes a plant step). ``meta["loop"]`` says
which loop ran the record
(``{"path": "compiled" | "python", "controller": "compiled" | "python", "why": ...}``).

Format versions (``_format`` in the file): 5 stores each array as the member of its own name
(``_format``, ``_layout``: the names in order, which members are a constant's row or narrowed
text, the status and message; one ``<name>.npy`` per array; ``_meta``), all uncompressed: a
5 s one-cable run's record with every signal (0.9 MB) saves in about 1.2 ms and loads in about
1.4 ms (``cdr-study bench --only Record``). 4 kept 3's rules and laid what is stored into one flat
block per dtype (``_block<i>`` members: an array was read through the layout). 3 stored each
array once and compactly: an array constant over the run was kept as one row, an array equal
to another one (``tension`` of a one-cable rig is ``w_applied``; ``env_lower`` is the held
``sig_env_lower``), ``t`` (``k dt``), ``t_ctrl`` (every ``ratio``-th ``t``) and a held
plant-rate copy of a control-rate signal as a rule in ``_layout``, the step statuses as codes,
one zip member per stored array. Every rule is checked bit for bit before it is used, and
:meth:`Record.load` expands the arrays, so a reader gets the same arrays as before. 2 renamed
the wall time of each controller step from ``solve_time`` to ``step_time`` (``solver_time`` is
the solver's own) and records the envelope only for controllers that declare one. Version-1
files (no ``_format``) load with ``solve_time`` renamed; ``rec.solve_time`` still reads
``step_time``. Formats 1 to 5 load; a newer one is refused, naming its format.
"""

from __future__ import annotations

import functools
import hashlib
import json
import os
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from . import recordio
from .recordio import (
    LayoutError,
    check_heads,
    check_sizes,
    decode,
    read_npy,
    read_record,
    read_record4,
    record_pieces,
    split,
    text_of,
)

__all__ = ["Record", "RecordError", "foreign", "PLANT_FIELDS", "CTRL_FIELDS", "STATUSES", "FORMAT"]

#: The record format this code writes (see the module docstring).
FORMAT = recordio.FORMAT
# Renamed arrays: either name reads the array (records built in memory by old code too).
_ALIASES = {"solve_time": "step_time", "step_time": "solve_time"}

PLANT_FIELDS = (
    "t",
    "x",
    "xdot",
    "xd",
    "xd_dot",
    "xd_ddot",
    "w_cmd",
    "w_applied",
    "tension",
    "tension_lower",
    "tension_upper",
    "box_lower",
    "box_upper",
    "limit_active",
    "unreachable",
)
CTRL_FIELDS = ("t_ctrl", "step_time", "solver_time", "ctrl_status")
#: The loop's run statuses. ``ok`` runs finished; the others say why a run stopped. A
#: controller may add its own for a run that finished (``Controller.statuses``, e.g. the
#: envelope controller's ``envelope_violation``).
STATUSES = ("ok", "diverged", "hit_floor", "controller_error", "solver_failed")


def _read_zip(fh, zf, bad) -> tuple[dict, str, str, str]:
    """The arrays, status, message and metadata text of an open record of any format."""
    try:
        check_sizes(fh, zf)  # declared sizes against the file's, before reading
        fmt = _format_of(fh, zf)
        if fmt < 4:
            check_heads(fh, zf)  # what np.load would allocate, before it does
    except LayoutError as exc:
        raise bad(str(exc)) from None
    if fmt > FORMAT:
        raise bad(
            f"written in record format {fmt} by a newer cdr-study; this one "
            f"reads formats 1 to {FORMAT}"
        )
    if fmt < 4:
        fh.seek(0)
        return _load_npz(fh, bad)
    read = read_record if fmt == 5 else read_record4
    try:
        arrays, layout, meta_text = read(fh, zf)
    except LayoutError as exc:
        raise bad(f"its _layout does not fit its arrays: {exc}") from None
    status, message = layout.get("status"), layout.get("message")
    if not isinstance(status, str) or not isinstance(message, str):
        raise bad("its _layout has no status and message (text)")
    return arrays, status, message, meta_text


def _read_file(path: Path, bad) -> tuple[dict, str, str, str]:
    """:func:`_read_zip` of the file, every way of failing one :class:`RecordError`."""
    try:
        # Unbuffered: a stored member is read straight into its array (recordio.read_npy).
        with open(path, "rb", buffering=0) as fh, zipfile.ZipFile(fh) as zf:
            return _read_zip(fh, zf, bad)
    except RecordError:
        raise
    except FileNotFoundError:
        raise bad("no such file") from None
    except OSError as exc:
        raise bad(exc.strerror or "cannot read it") from None
    except KeyError as exc:  # a format-4 or -5 member (recordio.read_npy)
        raise bad(f"it has no member {exc.args[0]}") from None
    except ValueError as exc:
        if "allow_pickle" in str(exc) or "Python objects" in str(exc):
            raise bad("it holds Python objects (refused: allow_pickle=False)") from None
        raise bad(f"truncated or not an .npz file ({' '.join(str(exc).split())})") from None
    except Exception as exc:  # zipfile.BadZipFile, EOFError, zlib.error on a cut file
        why = " ".join(str(exc).split())
        raise bad(f"truncated or not an .npz file ({type(exc).__name__}: {why})") from None


def _checked_contents(arrays: dict, meta_text: str, bad) -> dict:
    """Check the arrays are all there with consistent lengths; returns the metadata."""
    if "step_time" not in arrays and "solve_time" in arrays:
        # Format 1 (and records built in memory by old code, saved in any format): the
        # wall time of each control step was called solve_time.
        arrays["step_time"] = arrays.pop("solve_time")
    missing = [k for k in (*PLANT_FIELDS, *CTRL_FIELDS) if k not in arrays]
    if missing:
        more = f" and {len(missing) - 3} more" if len(missing) > 3 else ""
        raise bad(f"missing array(s) {', '.join(missing[:3])}{more}")
    try:
        meta = json.loads(meta_text)
    except (ValueError, RecursionError):
        raise bad("its metadata is not valid JSON") from None
    if not isinstance(meta, dict):
        raise bad("its metadata is not a mapping")
    for group, ref in ((PLANT_FIELDS, "t"), (CTRL_FIELDS, "t_ctrl")):
        n = arrays[ref].shape[0] if arrays[ref].ndim else -1
        for k in group:
            if arrays[k].ndim == 0 or arrays[k].shape[0] != n:
                raise bad(f"array {k} has shape {arrays[k].shape}, {ref} has {n} rows")
    return meta


@dataclass(frozen=True, eq=False)
class Record:
    """One run's results; see the module docstring for every field's shape and unit."""

    arrays: dict[str, np.ndarray]
    status: str = "ok"
    message: str = ""
    meta: dict[str, Any] = field(default_factory=dict)

    def __getattr__(self, name: str) -> np.ndarray:
        # Named access to the arrays (rec.x, rec.tension ...) without a field per signal.
        arrays = object.__getattribute__(self, "arrays")
        if name in arrays:
            return arrays[name]
        if _ALIASES.get(name) in arrays:
            return arrays[_ALIASES[name]]
        raise AttributeError(f"record has no field {name!r}")

    @property
    def signals(self) -> dict[str, np.ndarray]:
        """The controller's own signals, by name (without the ``sig_`` prefix)."""
        return {k[4:]: v for k, v in self.arrays.items() if k.startswith("sig_")}

    @property
    def error(self) -> np.ndarray:
        """Tracking error ``x - xd``, (K, n_dof) m."""
        return self.arrays["x"] - self.arrays["xd"]

    def absolute(self, name: str) -> np.ndarray | None:
        """A plant-rate bound on the error as an absolute position ``xd + <name>`` (K, n_dof) m,
        or None when the record has no such array (e.g. ``absolute("env_lower")``)."""
        arr = self.arrays.get(name)
        return None if arr is None else self.arrays["xd"] + arr

    # ------------------------------------------------------------------ files
    def save(self, path: str | os.PathLike, *, compress: bool = False, sync: bool = True) -> Path:
        """Write the record as ``.npz`` atomically (temp file in the same folder, then rename).

        The target must be a regular file or a new path: a symbolic link, a FIFO, a device or
        a folder is refused with :class:`RecordError` (replacing it would destroy it, writing
        through it would write elsewhere). A failed write (disk full) raises ``OSError`` naming
        ``path``, and leaves no temporary file and any previous file intact.

        Parameters
        ----------
        path : path
            The ``.npz`` file to write (format :data:`FORMAT`, see the module docstring).
        compress : bool
            Deflate every member (about a third smaller, and several times the CPU time of
            writing the arrays as they are; :mod:`study.core.recordio`).
        sync : bool
            Flush the file to the disk before the rename (``fsync``). The runner's workers
            pass False: an ``fsync`` costs more than a short run, the rename is atomic for
            every reader whatever happens to the writing process, and a record a power loss
            cut short fails :meth:`load`, so a resume runs it again.
        """
        from .resultsio import ResultsError, atomic_write

        path = Path(path)
        if not os.path.isdir(path.parent):  # one stat when it is there (a sweep's runs/)
            try:
                path.parent.mkdir(parents=True, exist_ok=True)
            except OSError as exc:
                raise OSError(exc.errno, exc.strerror, str(path.parent)) from None
        members, layout = split(self.arrays)
        layout["status"], layout["message"] = str(self.status), str(self.message)
        try:
            pieces = record_pieces(members, layout, _META_JSON.encode(self.meta), compress=compress)
            atomic_write(path, pieces, sync=sync)
        except ResultsError as exc:  # a link, a FIFO, a folder... (resultsio.check_target)
            raise RecordError(str(exc)) from None
        return path

    @classmethod
    def load(cls, path: str | os.PathLike, *, checked: bool = False) -> Record:
        """Read a record written by :meth:`save` (never unpickles).

        The sizes the file declares (its zip members', its arrays' shapes times dtypes) are
        checked against the file's size before anything is read
        (:func:`study.core.recordio.check_sizes`). With ``checked`` (what the report and
        ``plot`` draw), a record inside a results folder must also be that folder's run
        (:func:`foreign`): a record of another run or another study is a :class:`RecordError`.

        Raises
        ------
        RecordError
            One line naming the file: not an ``.npz`` (or cut short), holding Python
            objects, missing an array or the status/metadata, or arrays of inconsistent
            lengths.
        """
        path = Path(path)

        def bad(why: str) -> RecordError:
            return RecordError(f"{path}: not a usable run record: {why}")

        arrays, status, message, meta_text = _read_file(path, bad)
        meta = _checked_contents(arrays, meta_text, bad)
        if checked:
            _check_belongs(path, meta)
        return cls(arrays, status, message, meta)

    @staticmethod
    def read_meta(path: str | os.PathLike, *, checked: bool = False) -> dict:
        """Only the metadata of the record file at ``path`` (its rig, run id...), without
        reading its arrays: what a report needs to know of a run before drawing it.

        ``checked``: the record must belong to its results folder (:func:`foreign`), as for
        :meth:`load`.

        Raises
        ------
        RecordError
            The file cannot be read, or holds no metadata mapping.
        """
        path = Path(path)
        try:
            with open(path, "rb", buffering=0) as fh, zipfile.ZipFile(fh) as zf:
                check_sizes(fh, zf)
                meta = json.loads(text_of(read_npy(fh, zf, "_meta.npy")))
        except LayoutError as exc:
            raise RecordError(f"{path}: not a usable run record: {exc}") from None
        except Exception as exc:  # missing, cut short, no _meta, not JSON
            raise RecordError(f"{path}: no readable metadata ({type(exc).__name__})") from None
        if not isinstance(meta, dict):
            raise RecordError(f"{path}: its metadata is not a mapping")
        if checked:
            _check_belongs(path, meta)
        return meta


class RecordError(ValueError):
    """A record file that cannot be read, or a record target that must not be written."""


def foreign(path: str | os.PathLike, meta: dict) -> str | None:
    """Why the record at ``path``, of metadata ``meta``, is not its results folder's run, or
    None (it is, or it is not in a results folder: ``simulate --out``).

    A record the runner wrote (its metadata has a ``run_id``) as ``<folder>/runs/<id>.npz`` of
    a results folder (one that holds ``manifest.json`` or ``config.resolved.yaml``) must be
    the run ``<id>`` of that folder's study: its
    ``run_id`` is ``<id>`` (what the runner checks before it resumes a run), its scenario's
    hash is ``<id>`` (:func:`study.schemas.study.run_id`: the record is the run the summary's
    row names, not another run renamed), and its ``study`` is the folder's (the manifest's
    ``study``, else the resolved study's ``name``). The one check of what ``report`` and
    ``plot`` draw (:meth:`Record.load` with ``checked``).
    """
    path = Path(path)
    folder = path.parent.parent
    if path.parent.name != "runs" or not (
        (folder / "manifest.json").exists() or (folder / "config.resolved.yaml").exists()
    ):
        return None
    rid = path.stem
    if "run_id" not in meta:
        return None  # made by hand or by simulate(): it claims no run, its file name says it
    got = meta.get("run_id")
    if got != rid:
        return f"it is the record of run {got!r}, not of run {rid!r} (renamed or copied?)"
    scenario = meta.get("scenario")
    if isinstance(scenario, dict):
        try:
            made = scenario_id(scenario)
        except (TypeError, ValueError, RecursionError):  # no run's scenario
            made = None
        if made != rid:
            return f"its scenario is run {made!r}'s, not run {rid!r}'s (edited or copied?)"
    study = _folder_study(folder)
    if study is not None and meta.get("study") != study:
        return (
            f"it belongs to study {meta.get('study')!r}, not to this folder's study {study!r} "
            "(copied from another results folder?)"
        )
    return None


def scenario_id(scenario: dict) -> str:
    """The run id of a resolved scenario: 12 hex digits of the SHA-256 of its canonical JSON
    (what :func:`study.schemas.study.run_id` gives a run; a test keeps the two the same)."""
    text = json.dumps(
        scenario, sort_keys=True, separators=(",", ":"), ensure_ascii=True, allow_nan=False
    )
    return hashlib.sha256(text.encode()).hexdigest()[:12]


def _check_belongs(path: Path, meta: dict) -> None:
    why = foreign(path, meta)
    if why is not None:
        raise RecordError(f"{path}: not a run of its results folder: {why}")


def _folder_study(folder: Path) -> str | None:
    """The study name of a results folder: its manifest's, else its resolved study's."""
    from .resultsio import ResultsError, read_manifest, read_resolved_config

    for name, read, key in (
        ("manifest.json", read_manifest, "study"),
        ("config.resolved.yaml", read_resolved_config, "name"),
    ):
        p = folder / name
        try:
            st = p.stat()
        except OSError:
            continue
        try:
            value = _cached_doc(str(p), st.st_mtime_ns, st.st_size, read).get(key)
        except ResultsError:
            continue
        if isinstance(value, str):
            return value
    return None


@functools.lru_cache(maxsize=8)
def _cached_doc(path: str, mtime_ns: int, size: int, read) -> dict:  # noqa: ARG001
    return read(path)


def json_default(obj):
    """``json.dumps``'s ``default`` for numpy values: arrays as lists, scalars as numbers."""
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")


_META_JSON = json.JSONEncoder(separators=(",", ":"), default=json_default)


def _format_of(fh, zf: zipfile.ZipFile) -> int:
    """The record format of the zip ``zf`` on ``fh``: its ``_format``, 1 without one."""
    if "_format.npy" not in zf.NameToInfo:
        return 1
    fmt = read_npy(fh, zf, "_format.npy")
    if fmt.ndim != 0 or fmt.dtype.kind not in "iu":
        raise LayoutError(f"its _format is {fmt.dtype} of shape {fmt.shape}, not a whole number")
    return int(fmt)


def _load_npz(fh, bad) -> tuple[dict[str, np.ndarray], str, str, str]:
    """The arrays, status, message and metadata text of a format-1, 2 or 3 file (one
    member per array, read by ``np.load``)."""
    with np.load(fh, allow_pickle=False) as data:
        loaded = {k: data[k] for k in data.files}  # an object array raises here
    if "_layout" in loaded:  # format 3: arrays kept once, by rule (recordio)
        try:
            layout = json.loads(str(loaded.pop("_layout")))
        except (ValueError, RecursionError):
            raise bad("its _layout is not valid JSON") from None
        try:
            loaded = decode(loaded, layout)
        except LayoutError as exc:
            raise bad(f"its _layout does not fit its arrays: {exc}") from None
    missing = [k for k in ("_status", "_message", "_meta") if k not in loaded]
    if missing:
        raise bad(f"missing array(s) {', '.join(missing)}")
    arrays = {k: v for k, v in loaded.items() if not k.startswith("_")}
    return arrays, str(loaded["_status"]), str(loaded["_message"]), str(loaded["_meta"])
