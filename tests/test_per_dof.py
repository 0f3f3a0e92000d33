"""One number or one value per DOF: every controller expands its per-DOF parameters through
``controllers._params.per_dof`` and says the same thing about a list of the wrong length."""

from __future__ import annotations

import numpy as np
import pytest

from controllers._params import per_dof
from controllers.base import ControlContext
from controllers.registry import make_controller
from plants import Constant, Limits, make_rig

H = 1e-3


def test_a_scalar_fills_every_dof_and_a_list_is_kept():
    np.testing.assert_array_equal(per_dof(2.5, 3, "kp"), [2.5, 2.5, 2.5])
    np.testing.assert_array_equal(per_dof([2.5], 3, "kp"), [2.5, 2.5, 2.5])
    np.testing.assert_array_equal(per_dof([1, 2, 3], 3, "kp"), [1.0, 2.0, 3.0])
    assert per_dof([1, 2, 3], 3, "kp").dtype == float


def test_the_array_is_the_callers_own():
    """A controller may scale its gains in place: that must not reach the parameters."""
    given = np.array([1.0, 2.0])
    out = per_dof(given, 2, "kp")
    out *= 10.0
    np.testing.assert_array_equal(given, [1.0, 2.0])
    one = per_dof(3.0, 2, "kp")
    one[0] = 0.0  # writable, and each entry its own (not a broadcast view)
    np.testing.assert_array_equal(one, [0.0, 3.0])


def test_a_wrong_length_names_the_key_and_the_count():
    with pytest.raises(ValueError) as info:
        per_dof([1.0, 2.0, 3.0], 2, "kd")
    assert str(info.value) == "'kd' has 3 values for a rig with 2 DOF (give one number or 2)"
    with pytest.raises(ValueError, match=r"^envelope parameter 'bA' has 0 values .* 4 cables"):
        per_dof([], 4, "bA", of="cables", owner="envelope parameter")


@pytest.mark.parametrize(
    "name, params, rig, expected",
    [
        ("pd", {"kp": [1.0, 2.0, 3.0]}, "two_cable", "'kp' has 3 values for a rig with 2 DOF"),
        ("pid", {"ki": [1.0, 2.0]}, "one_cable", "'ki' has 2 values for a rig with 1 DOF"),
        (
            "envelope",
            {"preset": "two_cable", "bB": [0.04, 0.04, 0.04], "bA": [0.3] * 3, "xi": [1] * 3},
            "two_cable",
            "envelope parameter 'bA' has 3 values for a rig with 2 DOF",
        ),
        (
            "mpc_linear",
            {"q_vel": [1.0, 2.0, 3.0]},
            "two_cable",
            "'q_vel' has 3 values for a rig with 2 DOF",
        ),
        (
            "mpc_tension",
            {"horizon": 5, "r": [1e-2, 1e-2]},  # one per DOF, but R weighs the 4 tensions
            "four_cable",
            "'r' has 2 values for a rig with 4 cables",
        ),
    ],
)
def test_every_controller_says_the_same_about_a_wrong_length(name, params, rig, expected):
    ctrl = make_controller(name, params)
    r = make_rig(rig)
    ctx = ControlContext(r, Limits(), Constant(np.zeros(r.n_dof)), H, 0.05)
    with pytest.raises(ValueError) as info:
        ctrl.reset(ctx)
    assert str(info.value).startswith(expected), str(info.value)
    n = r.n_cables if "cables" in expected else r.n_dof
    assert str(info.value).endswith(f"(give one number or {n})")
