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


@st.composite
def movement_models(draw, n_dofs=st.integers(1, 3), n_segments=st.integers(1, 3), max_pieces=st.integers(1, 3),
                    rate_hz: float = 100.0):
    """Movement models at ``rate_hz`` [Hz] built from drawn values (so that hypothesis can shrink them).

    Each segment lasts 20 to 149 samples and moves some DOFs (others keep G = 0); each DOF's segment is cut into up
    to ``max_pieces`` pieces at drawn samples, with drawn sub-goals [rad] and signed weights of sum 1.
    ``n_dofs``, ``n_segments`` and ``max_pieces`` are strategies of integers.
    """
    from tfs.model import MovementModel, Piece, Segment

    n_dofs, n_segments, max_pieces = draw(n_dofs), draw(n_segments), draw(max_pieces)
    N = PAPER.n_primitives
    floats_in = lambda lo, hi: st.floats(lo, hi, **finite)  # noqa: E731
    start = np.array(draw(st.lists(floats_in(-1.0, 1.0), min_size=n_dofs, max_size=n_dofs)))
    t, segs, prev = 0.0, [], start
    for _ in range(n_segments):
        n_samp = draw(st.integers(20, 149))
        dur = n_samp / rate_hz
        moves = draw(st.lists(st.one_of(st.just(0.0), floats_in(-1.5, 1.5)), min_size=n_dofs, max_size=n_dofs))
        goal = prev + np.array(moves)
        pieces = []
        for d in range(n_dofs):
            k = draw(st.integers(1, max_pieces))
            cuts = sorted(draw(st.lists(st.integers(1, n_samp - 1), min_size=k - 1, max_size=k - 1, unique=True)))
            edges = np.r_[0, cuts, n_samp]
            sub = [prev[d] + draw(floats_in(-0.9, 0.9)) for _ in range(edges.size - 2)] + [goal[d]]
            plist = []
            for j in range(edges.size - 1):
                w = draw(weights_sum_one(N, max_abs=1.5))
                plist.append(Piece(t_start_s=t + edges[j] / rate_hz, duration_s=(edges[j + 1] - edges[j]) / rate_hz,
                                   goal=float(sub[j]), weights=w, params=PAPER))
            pieces.append(tuple(plist))
        segs.append(Segment(t_start_s=t, duration_s=dur, start=prev, goal=goal, pieces=tuple(pieces)))
        t += dur
        prev = goal
    v0 = np.array(draw(st.lists(floats_in(-1.5, 1.5), min_size=n_dofs, max_size=n_dofs)))
    return MovementModel(joint_names=tuple(f"j{i}" for i in range(n_dofs)), rate_hz=rate_hz, start=start,
                         start_velocity=v0, segments=tuple(segs))
