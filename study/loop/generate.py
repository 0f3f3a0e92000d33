"""One loop kernel per configuration, generated from :mod:`study.loop.step` and compiled on
demand.

A configuration is the plant's, the sensor's and the law's stages (:class:`KernelConfig`).
:func:`kernel_for` writes a copy of ``study/loop/step.py`` whose ``stages`` block imports that
configuration's stages, into a folder of generated kernels (:func:`kernel_dir`), imports it
and returns its ``advance``. numba caches each copy's machine code on disk like any module's,
so a configuration is compiled once per machine, and a study compiles only the configurations
its runs use: a point-mass study never compiles the rigid platform's or the winches' code.

The copy's name holds a digest of the template's and every stage module's source, so an edit
of any of them makes a new copy (numba keys its cache by the file, not by what it calls).
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.util
import os
import re
import shutil
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

__all__ = ["KernelConfig", "compiled_seconds", "kernel_dir", "kernel_for", "leaf_module", "load"]

#: Every module whose code a generated kernel compiles in, besides its stages' own.
_COMMON = (
    "study.loop.step",
    "study.loop.layout",
    "study.loop.actuation",  # its call_qp intrinsic
    "plants.kernels",
    # the modules whose constants the kernels freeze in (tolerances, the shortest cable)
    "plants.tension",
    "plants.actuator",
    "plants.rig",
    "plants.rigid",
    "plants.point_kernel",
    "plants.winch_kernel",
    "plants.rigid_kernels",
    "plants.sensing_kernel",
    "study.loop.stages",
)
#: The modules the QP completion (study.loop.actuation) compiles in besides its own: the QPs
#: and the tolerances they freeze in (an edit of the loop's step or a plant stage leaves it).
_LEAF_COMMON = ("plants.kernels", "plants.tension", "plants.actuator")
_BLOCK = re.compile(r"# ---- stages:.*?\n(.*?)# ---- end of stages\n", re.S)
#: Seconds this process spent compiling kernels (what a run's end line states apart).
_COMPILED = {"seconds": 0.0}
_LOADED: dict = {}
#: Every kernel's one signature: ``advance(k0, mode, ib, fb)``.
SIGNATURE = "(int64, int64, int64[::1], float64[::1])"


@dataclass(frozen=True)
class KernelConfig:
    """The components of one loop kernel, each ``module:function`` of its stage.

    Attributes
    ----------
    plant : str
        The plant kind's stage module (its ``wrench`` and ``step``).
    sensor : str
        The sensor's ``observe`` stage.
    law : str or None
        The compiled law's stage; None: the controller is called in Python.
    """

    plant: str = "plants.point_kernel"
    sensor: str = "study.loop.stages:exact_observe"
    law: str | None = None

    def block(self) -> str:
        """The ``stages`` block of this configuration's kernel."""
        smod, sfun = self.sensor.split(":")
        lmod, lfun = (self.law or "study.loop.stages:no_law").split(":")
        return (
            f"from {self.plant} import step as plant_step\n"
            f"from {self.plant} import wrench as plant_wrench\n"
            f"from {smod} import {sfun} as observe\n"
            f"from {lmod} import {lfun} as law\n\n"
            f"COMPILED_LAW = {self.law is not None}\n"
        )

    def modules(self) -> list[str]:
        """The stage modules this configuration compiles in."""
        mods = [self.plant, self.sensor.split(":")[0]]
        return mods + ([self.law.split(":")[0]] if self.law else [])


#: The source tree this package runs from: the default kernel folder is one per tree, so that
#: a checkout and an installed copy never prune (or overwrite) each other's kernels.
_TREE = str(Path(__file__).resolve().parents[2])


def kernel_dir() -> Path:
    """Where generated kernels live: ``$CDR_STUDY_KERNEL_DIR``, else
    ``cdr-study/kernels/<tree>`` in the user's cache folder (``$XDG_CACHE_HOME`` or
    ``~/.cache``; ``<tree>`` a digest of this package's source folder)."""
    env = os.environ.get("CDR_STUDY_KERNEL_DIR")
    if env:
        return Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    tree = hashlib.sha256(_TREE.encode()).hexdigest()[:12]
    return Path(base) / "cdr-study" / "kernels" / tree


#: A source tree's kernel folder unused this long (s) is removed by the next tree that writes
#: one: clones come and go (a CI run's), their kernels would stay forever.
STALE_TREE_S = 14 * 24 * 3600.0


def _prune_trees(folder: Path) -> None:
    """Remove the other source trees' kernel folders unused for :data:`STALE_TREE_S`."""
    if os.environ.get("CDR_STUDY_KERNEL_DIR"):
        return  # the user's own folder: theirs to manage
    now = time.time()
    for other in folder.parent.iterdir():
        try:
            if other.is_dir() and other != folder and now - other.stat().st_mtime > STALE_TREE_S:
                shutil.rmtree(other, ignore_errors=True)
        except OSError:
            continue


def _fallback_dir() -> Path:
    """A kernel folder of this user's in the system's temporary folder: where kernels go when
    :func:`kernel_dir` cannot be written (a read-only home, a sandbox)."""
    uid = os.getuid() if hasattr(os, "getuid") else 0
    return Path(tempfile.gettempdir()) / f"cdr-study-kernels-{uid}"


def stage_module(name: str):
    """The module of a component's stages, by the name its registration gives
    (:mod:`study.loop.components`: code of the package or of a user's plug-in, never a
    config's text)."""
    return sys.modules.get(name) or importlib.import_module(name)


def _source(name: str) -> bytes:
    return Path(stage_module(name).__file__).read_bytes()


def _text(config: KernelConfig) -> tuple[str, str]:
    """``(file stem, source)`` of ``config``'s kernel."""
    template = _source("study.loop.step").decode()
    text, n = _BLOCK.subn(lambda mo: mo.group(0).replace(mo.group(1), config.block()), template)
    if n != 1:
        raise RuntimeError("study/loop/step.py lost its stages markers")
    digest = hashlib.sha256(text.encode())
    for name in sorted({*_COMMON, *config.modules()}):
        digest.update(_source(name))
    key = hashlib.sha256(config.block().encode()).hexdigest()[:10]
    return f"advance_{key}_{digest.hexdigest()[:16]}", text


def _prune(folder: Path, stem: str) -> None:
    """Remove the kernels of ``stem``'s configuration made from other sources (an edit, an
    upgrade) and their numba cache files: the folder holds one kernel per configuration."""
    prefix = stem[: stem.rindex("_") + 1]
    for old in folder.glob(f"{prefix}*.py"):
        if old.stem != stem:
            for f in [old, *(folder / "__pycache__").glob(f"{old.stem}.*")]:
                f.unlink(missing_ok=True)


def load(config: KernelConfig):
    """``config``'s kernel module, generated into :func:`kernel_dir` when missing, imported;
    returns its ``advance`` (numba dispatcher, not compiled yet)."""
    stem, text = _text(config)
    return _import(f"cdr_study_kernel_{stem}", stem, text).advance


def leaf_module(name: str):
    """The generated copy of module ``name`` (:mod:`study.loop.actuation`), imported: named,
    as a kernel is, by a digest of its source and of every module it compiles in
    (:data:`_LEAF_COMMON`), so that numba never loads its machine code for other sources
    (numba keys a function's cache by its file)."""
    stem, text = _leaf_text(name)
    return _import(f"cdr_study_{stem}", stem, text)


def _leaf_text(name: str) -> tuple[str, str]:
    """``(file stem, source)`` of module ``name``'s generated copy."""
    text = _source(name).decode()
    digest = hashlib.sha256(text.encode())
    for mod in _LEAF_COMMON:
        digest.update(_source(mod))
    return f"leaf_{name.rsplit('.', 1)[-1]}_{digest.hexdigest()[:16]}", text


def _import(name: str, stem: str, text: str):
    """The module ``name`` of the generated file ``stem`` (source ``text``), written when
    missing and imported once per process."""
    try:
        path = _write(kernel_dir(), stem, text)
    except OSError:  # the folder cannot be written: this user's temporary one
        path = _write(_fallback_dir(), stem, text)
    if name not in sys.modules:
        spec = importlib.util.spec_from_file_location(name, path)
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module
        try:
            spec.loader.exec_module(module)
        except BaseException:
            del sys.modules[name]  # a failed import (a compile error) is not a module
            raise
    return sys.modules[name]


def _write(folder: Path, stem: str, text: str) -> Path:
    """The kernel ``stem`` with source ``text`` in ``folder``, written when missing or other."""
    path = folder / f"{stem}.py"
    if not path.is_file() or path.read_text() != text:
        folder.mkdir(parents=True, exist_ok=True)
        tmp = folder / f".{stem}.{os.getpid()}.tmp"
        tmp.write_text(text)
        os.replace(tmp, path)  # atomic: a parallel worker sees the whole file or none
        _prune(folder, stem)
        _prune_trees(folder)
    return path


def kernel_for(config: KernelConfig, announce=None):
    """``advance`` of ``config``'s kernel, generated, imported and compiled (or loaded from
    numba's cache) on first use in this process.

    ``announce(config)`` is called before a compile that numba's cache cannot spare (see
    :mod:`study.loop.warmup`); the compile's wall time is added to :func:`compiled_seconds`.
    """
    if config in _LOADED:
        return _LOADED[config]
    from .warmup import is_cached

    advance = load(config)
    cold = not is_cached(advance)
    if cold and announce is not None:
        announce(config)
    t0 = time.perf_counter()
    advance.compile(SIGNATURE)
    if cold:
        _COMPILED["seconds"] += time.perf_counter() - t0
    _LOADED[config] = advance
    return advance


def add_compiled(seconds: float) -> None:
    """Count ``seconds`` of compiling outside :func:`kernel_for` (the QP completion's)."""
    _COMPILED["seconds"] += seconds


def compiled_seconds() -> float:
    """Seconds this process has spent compiling loop kernels."""
    return _COMPILED["seconds"]
