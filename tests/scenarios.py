"""Scenario dicts the tests share: the one-cable lift and the two-cable step under a box.

Each is what a study file's ``scenario:`` says (see docs/config-reference.md), built here so
that a test names only what it changes.
"""

from __future__ import annotations


def one_cable_lift(
    end: float, t0: float, t1: float, duration: float, dt: float | None = None, **more
) -> dict:
    """The one-cable rig lifted by a quintic from 0.5 m to ``end`` (m) between ``t0`` and
    ``t1`` (s), under a 5.2 N upper box (the weight is 4.998 N); ``more`` keys added."""
    scenario = {
        "rig": "one_cable",
        "limits": {"box": {"lower": [None], "upper": [5.2]}},
        "reference": {"kind": "quintic", "start": 0.5, "end": end, "t0": t0, "t1": t1},
        "duration": duration,
    }
    if dt is not None:
        scenario["dt"] = dt
    return {**scenario, **more}


def two_cable_step(
    end: float, t0: float, t1: float, duration: float, *, position=0.0, **more
) -> dict:
    """The two-cable rig held at ``position`` (m) in x while z rises from 0.78 m to ``end``
    between ``t0`` and ``t1`` (s), its vertical force boxed to [28.9, 29.42] N; ``more``
    keys added."""
    return {
        "rig": "two_cable",
        "limits": {"box": {"lower": [None, 28.9], "upper": [None, 29.42]}},
        "reference": {
            "kind": "stack",
            "parts": [
                {"kind": "constant", "position": position},
                {"kind": "quintic", "start": 0.78, "end": end, "t0": t0, "t1": t1},
            ],
        },
        "duration": duration,
        **more,
    }


def one_cable_hold(duration: float, *, position=1.0, **more) -> dict:
    """The one-cable rig held at ``position`` (m, a constant reference); ``more`` keys
    added."""
    return {
        "rig": "one_cable",
        "reference": {"kind": "constant", "position": position},
        "duration": duration,
        **more,
    }


def one_cable_sine(frequency: float, duration: float, **more) -> dict:
    """The one-cable rig tracking 1 m + 5 cm sin(2 pi f t) (``frequency`` in Hz) under a
    5.2 N upper box, with 0.1 mm position noise; ``more`` keys added."""
    return {
        "rig": "one_cable",
        "limits": {"box": {"upper": [5.2]}},
        "reference": {"kind": "sinusoid", "offset": 1.0, "amplitude": 0.05, "frequency": frequency},
        "duration": duration,
        "noise": {"position_std": 1e-4},
        **more,
    }


def two_cable_sway(t0: float, t1: float) -> dict:
    """A two-cable reference: x sways 0.1 m at 0.2 Hz (from -0.1 m) while z rises from
    0.78 m to 0.88 m between ``t0`` and ``t1`` (s)."""
    return {
        "kind": "stack",
        "parts": [
            {
                "kind": "sinusoid",
                "offset": 0.0,
                "amplitude": 0.1,
                "frequency": 0.2,
                "phase": -1.5708,
            },
            {"kind": "quintic", "start": 0.78, "end": 0.88, "t0": t0, "t1": t1},
        ],
    }


def tiny_study(tmp_path, **scenario) -> str:
    """A study file in ``tmp_path`` (its path): one PD run holding the one-cable rig at 1 m
    for 0.05 s; ``scenario`` keys added."""
    import yaml

    doc = {
        "name": "tiny",
        "scenario": {
            "rig": "one_cable",
            "reference": {"kind": "constant", "position": 1.0},
            "duration": 0.05,
            **scenario,
        },
        "controllers": [{"name": "pd"}],
    }
    path = tmp_path / "tiny.yaml"
    path.write_text(yaml.safe_dump(doc))
    return str(path)
