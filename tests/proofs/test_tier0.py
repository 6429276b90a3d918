"""Tier 0: the exact proofs on the CasADi graphs, for the paper's and a user's parameters."""

from __future__ import annotations

import casadi as ca
import pytest
import sympy as sp

from proofs import Verdict
from proofs.tape import replay
from proofs.tier0 import _positive, exact_param, tier0_obligations
from tfs.dynamics import primitive_function
from tfs.params import PAPER, TFSParams

USER = TFSParams(n_primitives=5, gamma=0.02, eps=0.01, beta=6.0, mu=1.5, tau_min=5.0, tau_max=800.0)


@pytest.fixture(scope="module", params=[PAPER, USER], ids=["paper", "user"])
def certs(request):
    return {c.obligation_id: c for c in (ob.check() for ob in tier0_obligations(request.param))}


def test_every_tier0_obligation_gets_its_expected_verdict(certs):
    for oid, c in certs.items():
        assert c.ok, (oid, c.verdict, c.evidence)
        assert c.verdict in (Verdict.PROVED, Verdict.REFUTED)


def test_literal_eq6_witness_is_the_documented_one():
    (c,) = [ob.check() for ob in tier0_obligations(PAPER) if ob.id == "T0.eq6_literal"]
    assert c.verdict == Verdict.REFUTED
    assert c.witness["V_dot"] == "-40201/2680"
    assert c.witness["printed_float"] == pytest.approx(-3375.25, abs=0.01)


def test_strict_lyapunov_bounds_reported():
    (c,) = [ob.check() for ob in tier0_obligations(PAPER) if ob.id == "T0.strict_lyapunov"]
    assert c.evidence["k_max_at_tau_range"]["tau=15"]["k_max"] == pytest.approx(0.0746, abs=1e-4)
    assert c.evidence["k_max_at_tau_range"]["tau=2000"]["k_max"] == pytest.approx(6.15, abs=0.01)


def test_certificate_to_dict_is_json():
    import json

    for ob in tier0_obligations(PAPER)[:4]:
        json.dumps(ob.check().to_dict())


def test_replay_matches_numeric_casadi():
    f = primitive_function()
    args = [0.3, -0.7, 1.1, 0.2, 0.25, 15.0, 0.005, 0.005, 4.0, 3.0]
    num = [float(o) for o in f(*args)]
    sym = [float(o[0]) for o in replay(f, [exact_param(a) for a in args])]
    assert sym == pytest.approx(num, rel=1e-14)


def test_replay_rejects_unknown_ops():
    x = ca.SX.sym("x")
    f = ca.Function("f", [x], [ca.floor(x)])
    with pytest.raises(ValueError, match="not supported"):
        replay(f, [sp.Symbol("x")])


def test_exact_param_is_the_written_decimal():
    assert exact_param(0.005) == sp.Rational(1, 200)
    assert exact_param(4.0) == 4


def test_positivity_helper_can_say_no():
    x, G = sp.symbols("x G", real=True)
    assert _positive(x**2 + 1, free=(x,))
    assert not _positive(x**2 - 1, free=(x,))
    assert not _positive(x, free=(x,))
    assert _positive((x + G) ** 2, free=(x, G), strict=False)
    assert not _positive((x + G) ** 2, free=(x, G), strict=True)


def test_a_wrong_claim_is_not_proved(monkeypatch):
    """The checks can fail: break the graph's gain (a retyped field) and the eq. 6 identity is refuted."""
    import proofs.tier0 as t0

    monkeypatch.setattr(t0, "gain", lambda x, G, gamma, eps: gamma + 2 * x**2 / (G**2 + eps))
    t0._graphs.cache_clear()
    (c,) = [ob.check() for ob in t0.tier0_obligations(PAPER) if ob.id == "T0.eq6_corrected"]
    assert c.verdict == Verdict.REFUTED and not c.ok
