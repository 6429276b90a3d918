"""The stepper (tfs.stepper.Stepper) driven by a hypothesis state machine: configure DOFs with pieces as fits produce
them, set the state, step by periods or by parts of a period, with the robot free or held.

Two steppers receive the same rules, one advanced period by period with ``step`` and one with ``run`` (the
compiled rollout): they must agree. Invariants after every rule: the state and the plan are finite (or the
stepper refused with a StepperError), theta = sum w_i x_i and theta' = sum w_i v_i (eqs. 3-4), the weights of
every DOF sum to 1, and nothing passed in is written to.
"""

from __future__ import annotations

import numpy as np
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from hypothesis.stateful import RuleBasedStateMachine, initialize, invariant, precondition, rule
from tests.strategies import finite, fitted_pieces
from tests.support import ATOL_SAME_MATH, ATOL_SUM_W

from tfs.params import PAPER
from tfs.stepper import Stepper, StepperError

MAX_DOFS = 3
N = PAPER.n_primitives  # one compiled step for every example (fitted_pieces draws N = 20)

states = arrays(np.float64, (MAX_DOFS, N), elements=st.floats(-0.5, 0.5, **finite))
holds = st.one_of(st.none(), st.lists(st.floats(-0.5, 0.5, **finite), min_size=MAX_DOFS, max_size=MAX_DOFS))


class StepperMachine(RuleBasedStateMachine):
    """``a`` steps period by period, ``b`` runs the same periods as one rollout; every other rule goes to both."""

    def __init__(self) -> None:
        super().__init__()
        self.a = self.b = None
        self.refused = False

    @initialize(n_dofs=st.integers(1, MAX_DOFS), rate_hz=st.sampled_from([100.0, 420.0, 1000.0]))
    def start(self, n_dofs, rate_hz):
        self.a = Stepper(n_dofs, PAPER, rate_hz=rate_hz)
        self.b = Stepper(n_dofs, PAPER, rate_hz=rate_hz)

    def _both(self):
        return (self.a, self.b)

    @rule(piece=fitted_pieces(), dof=st.one_of(st.none(), st.integers(0, MAX_DOFS - 1)))
    def configure(self, piece, dof):
        """A piece for one DOF or for all; the state is kept."""
        params, G, w, _ = piece
        dof = None if dof is None else dof % self.a.n_dofs
        w_in = w.copy()
        for s in self._both():
            x, v = s.x.copy(), s.v.copy()
            s.configure(G=G, w=w, params=params, dof=dof)
            np.testing.assert_array_equal(s.x, x)
            np.testing.assert_array_equal(s.v, v)
        np.testing.assert_array_equal(w, w_in)

    @rule(x=states, v=states)
    def reset(self, x, v):
        D = self.a.n_dofs
        x, v = x[:D], v[:D]
        x_in, v_in = x.copy(), v.copy()
        for s in self._both():
            s.reset(x, v)
            np.testing.assert_array_equal(s.x, x)
            np.testing.assert_array_equal(s.v, v)
        np.testing.assert_array_equal(x, x_in)
        np.testing.assert_array_equal(v, v_in)
        self.refused = False

    def _hold(self, hold):
        return None if hold is None else np.array(hold[:self.a.n_dofs])

    @precondition(lambda self: not self.refused)
    @rule(n_periods=st.integers(1, 30), hold=holds)
    def periods(self, n_periods, hold):
        """n periods with the realised angle (displacement coordinates) held, or free: step() n times vs run(n)."""
        tr = self._hold(hold)
        try:
            for _ in range(n_periods):
                self.a.step(None if tr is None else tr.copy())
            out = self.b.run(n_periods, theta_R=None if tr is None else np.tile(tr, (n_periods, 1)))
        except StepperError:
            self.refused = True  # too stiff: a refusal, never inf or NaN (checked by the invariants)
            return
        for k in ("theta", "theta_dot", "theta_ddot"):
            np.testing.assert_array_equal(getattr(out, k)[-1], getattr(self.b, k))

    @precondition(lambda self: not self.refused)
    @rule(fraction=st.floats(0.0, 1.0, **finite), hold=holds)
    def part_of_a_period(self, fraction, hold):
        """A stretch shorter than the period (up to a switch instant); zero length leaves the state as it is."""
        tr = self._hold(hold)
        h_s = fraction * self.a.h
        try:
            for s in self._both():
                x, v = s.x.copy(), s.v.copy()
                s.step(None if tr is None else tr.copy(), h_s=h_s)
                if h_s == 0.0:
                    np.testing.assert_array_equal(s.x, x)
                    np.testing.assert_array_equal(s.v, v)
        except StepperError:
            self.refused = True

    @invariant()
    def finite(self):
        for s in self._both():
            if s is not None:
                for name in ("x", "v", "theta", "theta_dot", "theta_ddot"):
                    assert np.all(np.isfinite(getattr(s, name))), name

    @invariant()
    def plan_is_the_weighted_sum_of_the_primitives(self):
        for s in self._both():
            if s is not None:
                scale = 1.0 + np.abs(s.w * s.x).sum(axis=1)
                assert np.all(np.abs(s.theta - (s.w * s.x).sum(axis=1)) <= ATOL_SAME_MATH * scale)
                scale = 1.0 + np.abs(s.w * s.v).sum(axis=1)
                assert np.all(np.abs(s.theta_dot - (s.w * s.v).sum(axis=1)) <= ATOL_SAME_MATH * scale)

    @invariant()
    def weights_sum_to_one(self):
        for s in self._both():
            if s is not None:
                np.testing.assert_allclose(s.w.sum(axis=1), 1.0, rtol=0, atol=ATOL_SUM_W)

    @invariant()
    def step_and_run_agree(self):
        if self.a is not None and not self.refused:
            for name in ("x", "v", "theta", "theta_dot"):
                a, b = getattr(self.a, name), getattr(self.b, name)
                np.testing.assert_allclose(a, b, rtol=0, atol=ATOL_SAME_MATH * (1.0 + np.abs(a).max()), err_msg=name)


TestStepperMachine = StepperMachine.TestCase
