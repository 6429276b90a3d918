"""Property-based checks of the paper's claims on the running code (the paper's parameters always an example)."""

import numpy as np
from hypothesis import example, given
from hypothesis import strategies as st
from tests.support import scaled_examples

from tfs import PAPER, dynamics
from tfs.stepper import Stepper
from tests.strategies import goals, params_sets, primitive_states, weights_sum_one

RATE_HZ = 100.0  # coarse on purpose: the stepper must hold at the data rate


def _settle_time_s(G: float, params=PAPER) -> float:
    """A G-dependent horizon: the terminal rate is about beta for |G| >> sqrt(eps) and tau_min*gamma/2 at G = 0
    (VERIFICATION.md: from G + 0.5, |theta - G| < 1e-3 takes 1.5 s for G = 1, 18.9 s for G = 0)."""
    # linearisation at (G, 0): lambda^2 + k lambda + k beta = 0 with k = tau * gain(G); slowest decay rate:
    k = params.tau_min * (params.gamma + G**2 / (G**2 + params.eps))
    disc = k * k - 4 * k * params.beta
    slowest_rate = k / 2 if disc < 0 else (k - np.sqrt(disc)) / 2
    return float(np.clip(12.0 / slowest_rate, 3.0, 600.0))


@given(G=goals, w=weights_sum_one(), state=primitive_states())
@example(G=1.0, w=np.full(20, 0.05), state=(np.zeros(20), np.zeros(20)))
@example(G=0.0, w=np.full(20, 0.05), state=(np.full(20, 0.5), np.zeros(20)))
@example(G=1.25, w=np.full(20, 0.05), state=(np.r_[0.0, 0.46875, np.zeros(18)], np.r_[0.0, -2.25, np.zeros(18)]))
def test_mixture_converges_to_goal(G, w, state):
    """Every primitive reaches G. The horizon of the linearisation at G is not enough for a start that carries a
    primitive near x = 0, where its gain falls to gamma (the slowest rate, that of G = 0) and it lingers (the second
    example: x = 0.47 moving at -2.25 towards 0 turns at x = -0.11 after 1 s and is within 1e-3 after 3-6 s, not
    3 s). So it runs that horizon, then on in 1 s steps while any primitive is outside the tolerance, up to the
    horizons at G and at 0 together."""
    x0, v0 = state
    st = Stepper(1, PAPER, rate_hz=RATE_HZ)
    st.configure(G=[G], w=w[None, :])
    st.reset(x=x0[None, :], v=v0[None, :])
    tol = 1e-3 * (1 + abs(G))
    out = st.run(int(_settle_time_s(G) * RATE_HZ))
    assert np.all(np.isfinite(out.theta))
    for _ in range(int(_settle_time_s(0.0))):
        if np.max(np.abs(st.x - G)) < tol:
            break
        assert np.all(np.isfinite(st.run(int(RATE_HZ)).theta))
    assert np.max(np.abs(st.x - G)) < tol
    assert abs(st.theta[0] - w.sum() * G) < 1e-3 * (1 + abs(G)) * np.abs(w).sum()


@given(params=params_sets, G=goals, data=st.data())
@example(params=PAPER, G=1.0, data=None)
@scaled_examples(0.4)
def test_lyapunov_function_never_increases_along_the_stepper(params, G, data):
    """Eq. (5) along a computed trajectory of each primitive: V_{k+1} <= V_k up to round-off."""
    N = params.n_primitives
    if data is None:
        x0, v0 = np.zeros(N), np.zeros(N)
    else:
        x0, v0 = data.draw(primitive_states(n=N))
    st = Stepper(1, params, rate_hz=420.0)
    st.configure(G=[G], w=np.full((1, N), 1.0 / N))
    st.reset(x=x0[None, :], v=v0[None, :])
    out = st.run(1260, record_state=True)
    V = dynamics.lyapunov_function().map(out.x.shape[0])
    for i in range(N):
        Vi = np.asarray(V(out.x[:, 0, i], out.v[:, 0, i], G, params.tau[i], params.gamma, params.eps,
                          params.beta)).ravel()
        increase = np.diff(Vi)
        assert np.all(increase <= 1e-9 * (1.0 + Vi[:-1])), (i, increase.max())
