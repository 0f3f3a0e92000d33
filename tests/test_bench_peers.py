"""The bench's peers pose the same QP as the linear MPC: their first inputs match the exact one.

(Speed is measured in ``cdr-study bench``, never here; this checks that the comparison is fair.)
"""

import numpy as np
import pytest

from controllers.base import ControlContext, Observation
from controllers.mpc_linear import LinearMPC
from study.bench.mpc import DoMPCLinear, OptiLinear, _scenario
from study.loop import simulate


def _observations(ref, n=6):
    rng = np.random.default_rng(7)
    out = []
    for k, t in enumerate(0.01 * np.arange(90, 90 + n)):  # the lift: the z box binds
        s = ref.sample(t)
        p = s.p + np.array([0.0, -0.004]) + rng.normal(0, 1e-3, 2)
        out.append(Observation(k, t, p, s.v, s, np.full(2, np.nan), np.full(2, np.nan)))
    return out


@pytest.mark.parametrize(
    "make",
    [
        lambda: OptiLinear(plugin="qrqp", horizon=30),
        lambda: DoMPCLinear(tuned=True, compile_nlp=False, horizon=30),
        lambda: DoMPCLinear(tuned=False, horizon=30),
    ],
    ids=["opti-qrqp", "dompc-tuned", "dompc-naive"],
)
def test_peer_first_input_matches_the_exact_qp(make):
    try:
        peer = make()
        rig, limits, ref = _scenario("two_cable")
        ctx = ControlContext(rig, limits, ref, 0.01, 3.0)
        peer.reset(ctx)
    except ImportError:
        pytest.skip("do-mpc is an optional bench dependency")
    exact = LinearMPC(horizon=30)
    exact.reset(ctx)
    on_bound = 0
    for obs in _observations(ref):
        w, we = np.asarray(peer.step(obs).value), np.asarray(exact.step(obs).value)
        assert np.abs(w - we).max() < 1e-3
        on_bound += bool(np.isclose(we[1], 29.42, atol=1e-6) or np.isclose(we[1], 28.9, atol=1e-6))
    assert on_bound >= 1  # the comparison covers the constrained case


def test_dompc_peer_keeps_controller_compiled_callable():
    # The loop asks every controller for a compiled law (``ctrl.compiled()``): an instance
    # attribute named ``compiled`` (do-mpc's NLP flag) would make that call a TypeError and
    # end every do-mpc run in ``controller_error``.
    peer = DoMPCLinear(tuned=True, compile_nlp=False, horizon=10)
    assert callable(peer.compiled) and peer.compiled() is None
    assert peer.nlp_compiled is False
    # The run needs do-mpc itself (the bench extra); a missing import would end the run in
    # controller_error, not raise here.
    pytest.importorskip("do_mpc", reason="do-mpc is an optional bench dependency")
    rig, limits, ref = _scenario("two_cable")
    rec = simulate(rig, limits, peer, ref, 0.05, 1e-3)
    assert rec.status == "ok", rec.message
    assert callable(peer.compiled) and peer.compiled() is None
