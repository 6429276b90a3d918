"""piece_map runs a piece from its three start states in one stepper: bit for bit the three runs of run_chain."""

import math

import numpy as np
import pytest

from tfs import PAPER
from tfs.driver import run_chain
from tfs.model.conditioning import GAIN_TIME_S, piece_map
from tfs.model.fit_piece import FittedPiece
from tfs.model.settings import DEFAULT_FIT

RATE = 100.0


def _separately(piece, th, v, rom):
    """piece_map as first written: one run_chain per start state."""
    d = max(1e-3 * math.sqrt(piece.params.eps / DEFAULT_FIT.eps_rel), 1e-6 * rom, 1e-9)
    base, a, b = (run_chain([piece.chain_piece(RATE)], theta0=th + dth, v0=v + dv, rate_hz=RATE,
                            n_steps=piece.k1 - piece.k0, t0_s=piece.k0 / RATE)
                  for dth, dv in ((0.0, 0.0), (d, 0.0), (0.0, d / GAIN_TIME_S)))
    M = np.array([[a.theta[-1] - base.theta[-1], b.theta[-1] - base.theta[-1]],
                  [GAIN_TIME_S * (a.theta_dot[-1] - base.theta_dot[-1]),
                   GAIN_TIME_S * (b.theta_dot[-1] - base.theta_dot[-1])]]) / d
    g = max(float(np.max(np.abs(a.theta - base.theta))), float(np.max(np.abs(b.theta - base.theta)))) / d
    return M, g, float(base.theta[-1]), float(base.theta_dot[-1])


@pytest.mark.parametrize("seed", range(4))
def test_piece_map_is_the_three_runs_bit_for_bit(seed):
    rng = np.random.default_rng(seed)
    N = PAPER.n_primitives
    w = rng.uniform(-3.0, 3.0, N)
    w += (1.0 - w.sum()) / N
    params = PAPER.time_scaled(float(rng.uniform(0.5, 2.0)))
    k0 = int(rng.integers(0, 200))
    piece = FittedPiece(k0=k0, k1=k0 + int(rng.integers(5, 120)), goal=float(rng.uniform(-1.0, 1.0)), weights=w,
                        params=params)
    th, v, rom = float(rng.uniform(-1.0, 1.0)), float(rng.uniform(-2.0, 2.0)), 1.5
    found = piece_map(piece, th, v, RATE, rom)
    M, g, th_end, v_end = _separately(piece, th, v, rom)
    assert found is not None
    assert np.array_equal(found.M, M) and found.inside == g
    assert found.theta_end == th_end and found.v_end == v_end


def _gain_every_norm(maps, inside):
    """chain_gain's maximum as first written: the spectral norm of every product."""
    gain = 0.0
    for j in range(len(maps)):
        P = np.eye(2)
        for k in range(j, len(maps)):
            gain = max(gain, inside[k] * float(np.linalg.norm(P, 2)))
            P = maps[k] @ P
    return gain


@pytest.mark.parametrize("seed", [0, 1, 2, "rank_one"])
def test_chain_gain_is_the_maximum_over_every_product(seed, monkeypatch):
    """chain_gain skips the SVD of a product whose Frobenius norm cannot raise the gain: the same gain exactly
    (rank one: the Frobenius norm is the spectral norm, and every longer product raises the gain by 1e-6)."""
    import tfs.model.conditioning as conditioning
    from tfs.model.conditioning import PieceMap, chain_gain

    rng = np.random.default_rng(0 if seed == "rank_one" else seed)
    n = 25
    u = np.array([0.6, 0.8])
    maps = [(1.0 + 1e-6) * np.outer(u, u) if seed == "rank_one" else rng.normal(0.0, 0.8, (2, 2)) for _ in range(n)]
    inside = [1.0] * n if seed == "rank_one" else rng.uniform(0.1, 3.0, n).tolist()
    fake = iter([PieceMap(M=m, inside=g, theta_end=float(i), v_end=0.0) for i, (m, g) in enumerate(zip(maps, inside))])
    monkeypatch.setattr(conditioning, "piece_map", lambda *a: next(fake))
    pieces = [FittedPiece(k0=i, k1=i + 1, goal=0.0, weights=np.full(20, 0.05), params=PAPER) for i in range(n)]
    assert chain_gain(pieces, 0.0, 0.0, RATE, 1.0) == _gain_every_norm(maps, inside)
