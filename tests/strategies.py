"""Hypothesis strategies shared by the property tests (one module, as xarray's ``properties/`` does)."""

from __future__ import annotations

import numpy as np
from hypothesis import strategies as st

from tfs import PAPER, TFSParams

finite = dict(allow_nan=False, allow_infinity=False)

#: Goal displacements [rad]: negative, tiny (the small-displacement regime |G| < sqrt(eps)), zero and large.
goals = st.one_of(
    st.floats(-3.0, 3.0, **finite),
    st.floats(-0.05, 0.05, **finite),
    st.just(0.0),
    st.sampled_from([-2.5, -1.0, 1e-4, 1.0, 2.5]),
)


@st.composite
def weights_sum_one(draw, n: int = PAPER.n_primitives, max_abs: float = 3.0) -> np.ndarray:
    """Real weights of length n with sum exactly 1 up to round-off (signed weights included)."""
    raw = np.array(draw(st.lists(st.floats(-max_abs, max_abs, **finite), min_size=n, max_size=n)))
    return raw - raw.mean() + 1.0 / n


@st.composite
def primitive_states(draw, n: int = PAPER.n_primitives, max_x: float = 2.0, max_v: float = 3.0):
    """Initial primitive states (x, v), each of shape (n,) [rad], [rad/s]."""
    x = np.array(draw(st.lists(st.floats(-max_x, max_x, **finite), min_size=n, max_size=n)))
    v = np.array(draw(st.lists(st.floats(-max_v, max_v, **finite), min_size=n, max_size=n)))
    return x, v


#: User parameter sets around the paper's.
params_sets = st.builds(
    TFSParams,
    n_primitives=st.integers(2, 25),
    gamma=st.floats(0.001, 0.05),
    eps=st.floats(0.001, 0.05),
    beta=st.floats(1.0, 10.0),
    mu=st.floats(0.0, 6.0),
    tau_min=st.floats(5.0, 30.0),
    tau_max=st.floats(100.0, 2000.0),
)


@st.composite
def fitted_pieces(draw, n: int = PAPER.n_primitives, max_weight_l1: float = 64.0):
    """A piece as fits produce them (tfs.model): (params, G [rad], w (n,), v0 [rad/s]).

    eps from the floor fits use (5e-9 rad^2) to 0.05, a bank time-scaled from 0.25 (pieces of 8 s) to 200 (one
    10 ms sample of a jump), G within the piece's scale (|G| <= sqrt(eps / eps_rel)) or 0, signed weights with
    sum 1 and sum |w| up to the fit's bound, and the plan's velocity at the switch as every v_i.
    """
    eps = 10.0 ** draw(st.floats(np.log10(5e-9), np.log10(0.05)))
    speed = 10.0 ** draw(st.floats(np.log10(0.25), np.log10(200.0)))
    params = TFSParams(n_primitives=n, eps=eps).time_scaled(speed)
    scale = float(np.sqrt(eps / 0.005))
    G = draw(st.one_of(st.just(0.0), st.floats(-1.0, 1.0, **finite).map(lambda u: u * scale)))
    l1 = draw(st.floats(1.0, max_weight_l1))
    raw = np.array(draw(st.lists(st.floats(-1.0, 1.0, **finite), min_size=n, max_size=n)))
    w = raw - raw.mean()
    if np.abs(w).sum() > 0:
        w *= (l1 - 1.0) / np.abs(w).sum()
    w = w + 1.0 / n
    w -= (w.sum() - 1.0) / n
    v0 = draw(st.floats(-3.0, 3.0, **finite))
    return params, float(G), w, float(v0)
