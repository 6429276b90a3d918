"""The blocked robot decided over the hold interval's alpha range by sub-intervals with common Lyapunov matrices
(tfs.stability.pieces.interval_cover, tfs.stability.exact.check_interval_lyapunov, proofs.pieces.recheck_blocked).

The system: w = (5, -4), tau 15..150, G = 1. A(alpha) is unstable for alpha below about 0.7 and Hurwitz above, so
no hold-free certificate exists (it would prove every alpha > 0); holds in [1, 6] rad give alpha in about
[1, 9.8] (stable), holds in [0, 2] rad reach alpha = 0.33 (unstable)."""

from __future__ import annotations

from fractions import Fraction

import numpy as np
import pytest

from proofs import Verdict
from proofs import pieces as PP
from proofs.pieces import PieceSystem, _alpha_range, decide_blocked, recheck_blocked
from tfs.params import TFSParams
from tfs.stability import exact as X
from tfs.stability import pieces as SP
from tfs.stability.pieces import blocked_matrix, check_interval_cover, hold_free_certificate, interval_proved

W = np.array([5.0, -4.0])


@pytest.fixture(autouse=True)
def _constant_matrices_only(monkeypatch):
    """These tests are about the constant-matrix sweep: the parameter-dependent cover tried before it
    (tests/proofs/test_pdl.py) is switched off."""
    from tfs.stability.pdl import PdlCover

    monkeypatch.setattr(PP, "pdl_cover", lambda *a, **k: PdlCover([], False, 0, "switched off", 0))
PARAMS = TFSParams(n_primitives=2, tau_min=15.0, tau_max=150.0)


def _q(text):
    return X.exact(Fraction(str(text)))


def _system(hold, w=W):
    return PieceSystem.from_params(w, PARAMS, G=1.0, theta_switch_rad=0.0, hold_rad=hold)


def _max_re(alpha, sys):
    return np.linalg.eigvals(blocked_matrix(alpha, sys)).real.max()


def test_only_the_interval_decision_proves_it_and_the_evidence_names_the_subintervals():
    sys = _system((1.0, 6.0))
    check = hold_free_certificate(sys)
    assert check is None or not check.ok  # no hold-free certificate: it is unstable at small alpha
    assert _max_re(0.1, sys) > 0
    verdict, ev, witness = decide_blocked(sys)
    assert verdict is Verdict.PROVED and witness is None
    assert ev["certificate"].startswith("common quadratic Lyapunov matrix")
    subs = ev["subintervals"]
    a_lo, a_hi, _ = _alpha_range(sys)
    assert len(subs) >= 1 and _q(subs[0][0]) == a_lo and _q(subs[-1][1]) == a_hi  # exact ends
    for (lo, hi, c), (lof, hif) in zip(subs, ev["subintervals_float"]):
        assert lof <= hif and float(_q(lo)) == lof and lof <= c <= hif
    assert recheck_blocked(sys, verdict, ev, witness) is Verdict.PROVED
    for a in np.linspace(float(a_lo), float(a_hi), 25):  # floats agree: Hurwitz over the range
        assert _max_re(a, sys) < 0


def test_a_hold_interval_reaching_the_unstable_alphas_is_refuted_with_an_exact_witness():
    sys = _system((0.0, 2.0))
    verdict, ev, witness = decide_blocked(sys)
    assert verdict is Verdict.REFUTED and witness["rhp_roots_exact"] >= 1
    assert sys.hold_rad[0] <= witness["hold_rad"] <= sys.hold_rad[1]
    assert recheck_blocked(sys, verdict, ev, witness) is Verdict.REFUTED


@pytest.mark.parametrize("tamper", ["drop_first", "drop_last", "shift_end", "gap", "bad_center", "nan_center",
                                    "junk", "other_system", "widen"])
def test_tampered_interval_evidence_is_not_proved(tamper):
    sys = _system((1.0, 6.0))
    verdict, ev, witness = decide_blocked(sys)
    assert verdict is Verdict.PROVED
    subs = [list(s) for s in ev["subintervals"]]
    if len(subs) < 2:  # make a two-piece cover to tamper with (still a valid one)
        lo, hi, c = subs[0]
        mid = str((_q(lo) + _q(hi)) / 2)
        subs = [[lo, mid, c], [mid, hi, c]]
        assert check_interval_cover(sys, *_alpha_range(sys)[:2], subs)[0]
    target = sys
    if tamper == "drop_first":
        subs = subs[1:]
    elif tamper == "drop_last":
        subs = subs[:-1]
    elif tamper == "shift_end":
        subs[-1][1] = str(_q(subs[-1][1]) * 2)  # the cover no longer ends at alpha_hi
    elif tamper == "gap":
        subs[1][0] = str(_q(subs[0][1]) * X.exact(1.01))
    elif tamper == "bad_center":
        subs = [[subs[0][0], subs[-1][1], 0.05]]  # one sub-interval, its P proposed at an unstable alpha
    elif tamper == "nan_center":
        subs[0][2] = float("nan")
    elif tamper == "junk":
        subs[0][0] = "one/two"
    elif tamper == "other_system":
        target = _system((0.0, 2.0))  # the evidence of [1, 6] presented for an interval it does not cover
    elif tamper == "widen":
        subs = [[str(X.exact(0.1)), subs[-1][1], subs[-1][2]]]
        target = _system((-1.0, 6.0))
    assert recheck_blocked(target, verdict, {**ev, "subintervals": subs}, witness) is not Verdict.PROVED


def test_tampered_witness_and_hold_free_evidence_are_not_accepted():
    sys = _system((-1.0, 1.0))  # the most unstable alpha (about 0.15) inside the range
    verdict, ev, witness = decide_blocked(sys)
    assert verdict is Verdict.REFUTED
    assert witness["exact"] == "alpha" and "alpha_exact" in witness
    assert recheck_blocked(sys, verdict, ev, {**witness, "alpha_exact": "100"}) is Verdict.OPEN  # outside the range
    assert recheck_blocked(_system((-1.0, 6.0)), verdict, ev, {**witness, "alpha_exact": "5"}) \
        is Verdict.OPEN  # a stable alpha: Routh counts no root with Re > 0
    assert recheck_blocked(_system((1.0, 6.0)), verdict, ev, witness) is Verdict.OPEN  # not in that range
    hold_only = {k: v for k, v in witness.items() if k != "alpha_exact"}
    assert recheck_blocked(sys, verdict, ev, hold_only) is Verdict.REFUTED  # the float hold, exactly
    assert recheck_blocked(sys, verdict, ev, {**hold_only, "hold_piece_coordinates_rad": 5.0}) is Verdict.OPEN
    assert recheck_blocked(_system((1.0, 6.0)), verdict, ev, {**hold_only, "hold_piece_coordinates_rad": 3.0}) \
        is Verdict.OPEN  # a stable hold
    assert recheck_blocked(sys, Verdict.PROVED, {"u": [1.0, 1.0]}, None) is Verdict.OPEN  # no hold-free u exists
    assert recheck_blocked(sys, Verdict.PROVED, {}, None) is Verdict.OPEN


def _float_proposal_failing_the_exact_check_is_rejected():
    """The assertions the mutation below must break: an interval with unstable alphas ([0.1, 10]) is not proved
    by the Lyapunov matrix floats propose at its center, nor by the sweep."""
    sys = _system((-1.0, 6.0))
    assert _max_re(0.1, sys) > 0
    assert not interval_proved(sys, X.exact(0.1), X.exact(10.0), 1.0)
    P = SP.propose_interval_P(1.0, sys.weights, sys.tau, sys.beta, sys.mu)
    assert P is not None  # the float proposal exists: only the exact check rejects it
    ok, why = X.check_interval_lyapunov([[X.exact(v) for v in row] for row in P], 0.1, 10.0, sys.weights,
                                        sys.tau, sys.beta, sys.mu)
    assert not ok and "a_lo" in why["failed"]
    cover = SP.interval_cover(sys, X.exact(0.1), X.exact(10.0))
    assert not cover.complete


def test_a_float_only_proposal_that_fails_the_exact_check_never_gives_proved():
    _float_proposal_failing_the_exact_check_is_rejected()


def test_the_rejection_rests_on_the_exact_check(monkeypatch):
    """Mutation: an exact positive-definiteness check that accepts everything makes the test above fail."""
    monkeypatch.setattr(X, "positive_definite", lambda M, **kw: (True, ""))
    with pytest.raises(AssertionError):
        _float_proposal_failing_the_exact_check_is_rejected()


def test_the_sweep_trusts_no_float_reach(monkeypatch):
    """Floats that claim every Lyapunov matrix reaches everywhere still give no PROVED over unstable alphas."""
    monkeypatch.setattr(SP, "interval_extent", lambda P, c, *a: (0.0, float("inf")))
    monkeypatch.setattr(SP, "_max_re", lambda a, sys: -1.0)  # and floats that never see the instability
    sys = _system((-1.0, 6.0))
    assert not interval_proved(sys, X.exact(0.1), X.exact(10.0), 1.0)  # only the exact check stands in the way
    cover = SP.interval_cover(sys, X.exact(0.1), X.exact(10.0))
    assert not cover.complete
    for lo, hi, c in cover.proved:
        assert all(_max_re(a, sys) < 0 for a in np.linspace(float(lo), float(hi), 9))


def test_a_range_the_float_plan_cannot_cover_spends_no_exact_check(monkeypatch):
    """The sweep is planned in floats first: with too few sub-intervals allowed, the range stays undecided
    and the exact check is never called (it is what costs); with enough, the exact sweep covers it."""
    sys = _system((1.0, 6.0))
    a_lo, a_hi, _ = _alpha_range(sys)
    full = SP.interval_cover(sys, a_lo, a_hi)
    assert full.complete and full.checks >= 2  # this range needs several sub-intervals
    calls = []
    real = X.check_interval_lyapunov
    monkeypatch.setattr(X, "check_interval_lyapunov", lambda *a, **k: calls.append(1) or real(*a, **k))
    short = SP.interval_cover(sys, a_lo, a_hi, max_leaves=1)
    assert not short.complete and short.checks == 0 and short.proved == [] and calls == []
    again = SP.interval_cover(sys, a_lo, a_hi)
    assert again.complete and len(calls) == again.checks
