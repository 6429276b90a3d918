"""Conditioning of a DOF's chain of pieces: how much it amplifies a perturbation of its state.

A chain of short pieces with large weights can amplify a tiny change of its start state, and so every step's
error and the robot's tracking error; the fit measures that gain on the chain's replay (:func:`chain_gain`) and
refits a DOF whose gain is too large (:mod:`tfs.model.fit_dof`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..driver import run_chain
from ..stepper import Stepper, StepperError
from .fit_piece import FittedPiece
from .settings import DEFAULT_FIT

__all__ = ["chain_gain", "chain_replay", "piece_map", "PieceMap", "GAIN_TIME_S"]

GAIN_TIME_S = 0.1
"""A start-velocity perturbation dv is compared with a start-angle perturbation of dv * GAIN_TIME_S [s]."""


@dataclass(frozen=True)
class PieceMap:
    """How one piece carries a perturbation of its start state (:func:`piece_map`).

    Attributes
    ----------
    M : ndarray, shape (2, 2)
        The linear map of (theta, GAIN_TIME_S theta') from the piece's start to its end, per unit perturbation.
    inside : float
        The largest change of the plan inside the piece per unit perturbation [-].
    theta_end, v_end : float
        The unperturbed plan's angle [rad] and velocity [rad/s] at the piece's end.
    """

    M: np.ndarray
    inside: float
    theta_end: float
    v_end: float


def chain_replay(pieces, theta0: float, v0: float, rate_hz: float) -> np.ndarray:
    """Replay of one DOF's fitted pieces from (theta0, v0), as the replay does it.

    Parameters
    ----------
    pieces : sequence of FittedPiece
        The DOF's pieces, in order.
    theta0, v0 : float
        Start angle [rad] and velocity [rad/s].
    rate_hz : float
        Sampling rate [Hz].

    Returns
    -------
    ndarray, shape (pieces[-1].k1 + 1,)
        The plan at every sample [rad].
    """
    run = run_chain([p.chain_piece(rate_hz) for p in pieces],
                    theta0=theta0, v0=v0, rate_hz=rate_hz, n_steps=pieces[-1].k1, t0_s=0.0)
    return run.theta


def chain_gain(pieces, theta0: float, v0: float, rate_hz: float, rom_rad: float, *, memo: dict | None = None
               ) -> float:
    """How much a DOF's chain of pieces amplifies a perturbation of its state anywhere along it (inf: it runs away).

    Each piece is run from the chain's state at its start, and from that state with the angle moved by d and
    with the velocity moved by d / :data:`GAIN_TIME_S`, d = 1e-3 x the piece's scale sqrt(eps / eps_rel) (small
    enough to stay linear, far above the stepper's tolerance): that gives the piece's 2x2 map M_j of
    (theta, GAIN_TIME_S theta') from its start to its end, and the largest change of the plan inside it, g_j, per
    unit perturbation (:func:`piece_map`). A perturbation entering at piece j (a step's error, the robot's
    tracking error) moves the plan inside piece k by up to :math:`g_k \\|M_{k-1} \\cdots M_j\\|_2`; the gain is
    the largest of these. 1 means a perturbation is carried, not amplified.

    Parameters
    ----------
    pieces : sequence of FittedPiece
        The DOF's pieces, in order.
    theta0, v0 : float
        The chain's start angle [rad] and velocity [rad/s].
    rate_hz : float
        Sampling rate [Hz].
    rom_rad : float
        The DOF's range of motion [rad]; floors d at 1e-6 of it.
    memo : dict, optional
        Keeps each piece's map between calls on chains that share pieces.

    Returns
    -------
    float
        The gain (``math.inf`` when a piece runs away).
    """
    th, v = float(theta0), float(v0)
    maps, inside = [], []
    memo = {} if memo is None else memo
    for p in pieces:
        key = ("map", p.k0, p.k1, p.goal, p.weights.tobytes(), id(p.params), th, v, rom_rad)
        if key not in memo:
            memo[key] = (p.params, piece_map(p, th, v, rate_hz, rom_rad))
        found = memo[key][1]
        if found is None:  # the piece runs away
            return math.inf
        th, v = found.theta_end, found.v_end
        maps.append(found.M)
        inside.append(found.inside)
    gain = 0.0
    for j in range(len(maps)):
        P = np.eye(2)
        for k in range(j, len(maps)):
            # ||P||_2 <= ||P||_F: the SVD only where the product could raise the gain (the same maximum, cheaper)
            if inside[k] * math.hypot(*P.ravel().tolist()) * (1.0 + 1e-9) >= gain:
                gain = max(gain, inside[k] * float(np.linalg.norm(P, 2)))
            P = maps[k] @ P
            if not np.all(np.isfinite(P)):
                return math.inf
    return gain


def piece_map(piece: FittedPiece, th: float, v: float, rate_hz: float, rom_rad: float) -> PieceMap | None:
    """One piece's part of :func:`chain_gain` from the chain state (th, v) [rad, rad/s]; None if it runs away."""
    k0, k1, params = piece.k0, piece.k1, piece.params
    d = max(1e-3 * math.sqrt(params.eps / DEFAULT_FIT.eps_rel), 1e-6 * rom_rad, 1e-9)
    starts = [(th + 0.0, v + 0.0), (th + d, v + 0.0), (th + 0.0, v + d / GAIN_TIME_S)]  # as run_chain got them
    try:
        theta, theta_dot = _runs(piece, starts, rate_hz, k1 - k0)
    except StepperError:  # the step limit counts the three rows together: each run alone decides
        try:
            runs = [run_chain([piece.chain_piece(rate_hz)], theta0=a, v0=b, rate_hz=rate_hz, n_steps=k1 - k0,
                              t0_s=k0 / rate_hz) for a, b in starts]
        except StepperError:
            return None
        theta, theta_dot = np.column_stack([r.theta for r in runs]), np.column_stack([r.theta_dot for r in runs])
    if not np.all(np.isfinite(theta)):
        return None
    dth, dthd = theta[:, 1:] - theta[:, :1], theta_dot[-1, 1:] - theta_dot[-1, 0]
    M = np.array([dth[-1], GAIN_TIME_S * dthd]) / d
    g = float(np.max(np.abs(dth), axis=0).max()) / d
    return PieceMap(M=M, inside=g, theta_end=float(theta[-1, 0]), v_end=float(theta_dot[-1, 0]))


def _runs(piece: FittedPiece, starts, rate_hz: float, n_steps: int) -> tuple[np.ndarray, np.ndarray]:
    """The piece run over ``n_steps`` samples from each (theta [rad], theta' [rad/s]) of ``starts`` at once, as
    :func:`tfs.driver.run_chain` runs it from each: one stepper row per start (the compiled loop chooses every
    row's steps on its own, so each row is that run to the last bit). Returns theta and theta' (absolute), shape
    (n_steps + 1, len(starts))."""
    n, N = len(starts), piece.params.n_primitives
    th0 = np.array([a for a, _ in starts])
    st = Stepper(n, piece.params, rate_hz=rate_hz)
    st.configure(G=[float(piece.goal) - a for a, _ in starts], w=np.tile(np.asarray(piece.weights, float), (n, 1)))
    st.reset(np.zeros((n, N)), np.repeat(np.array([b for _, b in starts], dtype=float)[:, None], N, axis=1))
    r = st.run(int(n_steps))
    return th0 + r.theta, r.theta_dot
