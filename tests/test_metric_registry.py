"""The one registry of metrics (study/core/metric_registry.py): every entry names a function
that exists, a need a report knows, and words the report's labels, tables and claims read."""

from __future__ import annotations

import fnmatch
import importlib

import pytest

from study.core.metric_registry import (
    APPLIES,
    METRICS,
    component_of,
    metric_names,
    metric_spec,
    unit_of,
)
from study.core.resolution import resolution_of

IDS = [s.pattern for s in METRICS]


def _sample(pattern: str) -> str:
    return pattern.replace("<d>", "z").replace("<j>", "2").replace("*", "")


def test_patterns_are_listed_once():
    assert len(IDS) == len(set(IDS))


@pytest.mark.parametrize("spec", METRICS, ids=IDS)
def test_an_entry_is_its_own_first_match(spec):
    # Regex (labels) and glob (resolutions) agree on which entry a name reads.
    name = _sample(spec.pattern)
    assert metric_spec(name) is spec
    first = next(s for s in METRICS if fnmatch.fnmatchcase(name, s.glob))
    assert first is spec
    assert resolution_of(name).resolution == spec.resolution
    assert resolution_of(name).unit == unit_of(name) == spec.unit


@pytest.mark.parametrize("spec", METRICS, ids=IDS)
def test_an_entry_names_a_function_and_a_need(spec):
    module, _, func = spec.function.partition(":")
    assert callable(getattr(importlib.import_module(module), func))
    assert spec.applies in APPLIES
    has_component = "<d>" in spec.pattern or "<j>" in spec.pattern
    assert "{c}" not in spec.label or has_component
    assert "{c}" not in spec.axis or has_component


def test_angles_change_the_unit_not_the_number():
    assert unit_of("max_err_psi") == "rad" and unit_of("iae_theta") == "rad s"
    assert unit_of("box_excess_max_psi") == "N m" and unit_of("chatter_phi") == "N m/s"
    assert resolution_of("max_err_psi").resolution == resolution_of("max_err_z").resolution


def test_components_and_names():
    assert component_of("max_err_z") == "z" and component_of("tension_max_3") == "3"
    assert component_of("limit_time") == "" and metric_spec("nope") is None
    assert "max_err_x" in metric_names("x") and "limit_time" in metric_names("x")


def test_the_report_reads_its_words_and_units_here():
    from reports.applies import applies_to
    from reports.columns import METRIC_KINDS
    from reports.jobs import metric_label as axis_label
    from reports.labels import metric_label

    assert metric_label("max_err_z") == "Max |e_z| (m)"
    assert metric_label("tension_max_2", unit="kN") == "Max tension, cable 2 (kN)"
    assert axis_label("max_err_z") == ("max |e_z| (mm)", 1000.0)
    assert axis_label("settle_x") == ("back within the band, x (s)", 1.0)
    assert dict((k, (u, h)) for k, _, u, h in METRIC_KINDS)["max_error"] == ("m", "max |e|")
    assert applies_to("env_outside_time") == APPLIES["envelope"]
    assert applies_to("slack_time_1") == APPLIES["drive"] and applies_to("max_err_z") is None


def test_an_empty_recovery_is_na_without_a_binding_limit_and_never_with_one():
    from reports.applies import NA, cell_text, does_not_apply

    nan = float("nan")
    free = {"recovery_z": nan, "limit_time": 0.0, "settle_z": 0.0}
    stuck = {"recovery_z": nan, "limit_time": 0.4, "settle_z": nan}
    assert cell_text("recovery_z", nan, row=free) == NA and does_not_apply("recovery_z", free)
    assert cell_text("recovery_z", nan, row=stuck) == "never"
    assert not does_not_apply("recovery_z", stuck)
    assert cell_text("recovery_z", 0.0, row=stuck) == "0"
