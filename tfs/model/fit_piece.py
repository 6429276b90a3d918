"""The fit of one piece: the weights of one DOF's mixture over one stretch of samples.

A piece starts with every primitive at x_i = 0 and v_i equal to the plan's theta' at the switch, from the plan's
theta (not the recorded one): since sum w = 1, theta and theta' are continuous at every switch, and the fit
simulates its regressors with exactly that initial condition, so fit and replay run the same numbers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..driver import ChainPiece
from ..learning import fit_constrained, primitive_regressors
from ..params import TFSParams
from ..stability import pieces as safeguard
from ..stability.jacobians import weights_locally_stable
from .errors import FitError
from .settings import FitSettings, piece_params

__all__ = ["FittedPiece", "PieceFit", "fit_piece", "MAX_RIDGE_REL", "SAFEGUARD_RIDGE_STEP"]

MAX_RIDGE_REL = 1e6
"""Largest relative ridge a piece's fit escalates to (weights then within ~1e-6 of the uniform mixture)."""

SAFEGUARD_RIDGE_STEP = 2.0
"""Factor by which the stability safeguard raises a piece's ridge per try: the first proved weights are within this
factor of the smallest proved ridge (a coarser step costs accuracy: bench/README.md)."""


@dataclass(frozen=True)
class FittedPiece:
    """A piece of one DOF as the fit keeps it, in samples of the recording.

    Attributes
    ----------
    k0, k1 : int
        First and last sample of the piece (the next piece starts at k1).
    goal : float
        The sub-goal, an absolute angle [rad].
    weights : ndarray, shape (N,)
        w, summing to 1.
    params : TFSParams
        The piece's parameters (:func:`tfs.model.piece_params`).
    """

    k0: int
    k1: int
    goal: float
    weights: np.ndarray
    params: TFSParams

    def chain_piece(self, rate_hz: float) -> ChainPiece:
        """The piece as the stepping driver runs it: taking over at sample ``k0`` of a ``rate_hz`` recording."""
        return ChainPiece(t_start_s=self.k0 / rate_hz, goal=self.goal, weights=self.weights, params=self.params)


@dataclass(frozen=True)
class PieceFit:
    """The result of :func:`fit_piece`.

    Attributes
    ----------
    goal : float
        The sub-goal: the last recorded angle of the stretch [rad].
    weights : ndarray, shape (N,)
        w, summing to 1.
    params : TFSParams
        The piece's parameters.
    plan : ndarray, shape (L + 1,)
        The piece's plan over the stretch [rad].
    v_end : float
        The plan's velocity at the stretch's last sample [rad/s].
    """

    goal: float
    weights: np.ndarray
    params: TFSParams
    plan: np.ndarray
    v_end: float


def fit_piece(q, qd, theta0: float, v0: float, rate_hz: float, base: TFSParams, settings: FitSettings, *,
              jump: bool = False, sensitivity: float = 0.0, rom_rad: float = 0.0, exact: bool = False,
              solver=None) -> PieceFit:
    """Fit one piece over the samples q from the plan state (theta0, v0), under sum w = 1.

    The target is the position and the velocity,

    .. math:: \\min_w \\|X w - (q - \\theta_0)\\|^2 + a^2 \\|V w - \\dot q\\|^2 + \\rho \\|w\\|^2
              \\quad \\text{s.t.} \\ \\textstyle\\sum_i w_i = 1,

    with X, V the primitives' regressors run from x_i = 0, v_i = v0 (:func:`tfs.learning.primitive_regressors`:
    the replay's initial condition) and a = ``velocity_weight_s``; optional rows pull the exit-velocity
    sensitivities towards 0 (``sensitivity``) and match the exit state (``end_weight``). The ridge rho is raised
    until sum |w| <= ``max_weight_l1`` and the stability safeguard accepts the weights.

    Parameters
    ----------
    q, qd : ndarray, shape (L + 1,)
        Recorded angle [rad] and velocity [rad/s] over the piece's samples.
    theta0, v0 : float
        The plan's angle [rad] and velocity [rad/s] at the piece's start.
    rate_hz : float
        Sampling rate [Hz].
    base : TFSParams
        The model's base bank (:func:`tfs.model.piece_params` derives the piece's).
    settings : FitSettings
        The fit's settings.
    jump : bool
        The piece spans a jump (its bank is time-scaled to it).
    sensitivity : float
        Weight of the exit-sensitivity rows (0: none).
    rom_rad : float
        The DOF's range of motion [rad].
    exact : bool
        With ``proved_pieces``: decide each try exactly (:func:`tfs.stability.fit_piece_proved`); otherwise by
        the float screening (:func:`tfs.stability.fit_piece_candidate`), and :func:`tfs.model.fit_dof.fit_dof`
        checks the pieces it keeps exactly.
    solver : callable, optional
        ``solver(A, b, ridge=rho, sample=k) -> w``, the constrained least-squares solve of the rows, ``k`` giving
        the sample (0 .. L) each row belongs to (default :func:`tfs.learning.fit_constrained`, which needs no
        order; the online learner passes recursive least squares, which runs the rows in time order:
        :mod:`tfs.online`).

    Returns
    -------
    PieceFit
    """
    L = q.size - 1
    G = float(q[-1] - theta0)
    params = piece_params(base, G, L / rate_hz, settings, excursion=float(np.max(np.abs(q - theta0))), jump=jump,
                          rom_rad=rom_rad)
    cs = sensitivity
    Gs, v0s = [G], [v0]
    if cs > 0:  # two more runs, for the exit-state sensitivities d v_i(T) / d v0 and d v_i(T) / dG
        dv, dG = 1e-6 * max(1.0, abs(v0)), 1e-6 * max(1e-3, abs(G))
        Gs, v0s = [G, G, G + dG], [v0, v0 + dv, v0]
    Xs, Vs = primitive_regressors(params, Gs, n_samples=L + 1, rate_hz=rate_hz, v0=v0s)
    X, V = Xs[:, 0, :], Vs[:, 0, :]
    a = settings.velocity_weight_s
    A = np.vstack([X, a * V]) if a > 0 else X
    b = np.concatenate([q - theta0, a * qd]) if a > 0 else q - theta0
    if cs > 0:
        # The piece's exit velocity moves by (S_v . w) dv0 - (S_G . w) dtheta0 when its start state moves: rows
        # that pull both towards 0 (made dimensionless with the piece's duration T), weighted like a velocity
        # error of the piece's RMS speed on every sample.
        S_v = (Vs[-1, 1] - Vs[-1, 0]) / dv
        S_G = (Vs[-1, 2] - Vs[-1, 0]) / dG
        T = L / rate_hz
        vs = max(float(np.sqrt(np.mean(qd * qd))), 1e-3)
        c = cs * math.sqrt(L + 1) * a * vs
        A = np.vstack([A, c * S_v, c * T * S_G])
        b = np.concatenate([b, [0.0, 0.0]])
    c = settings.end_weight * math.sqrt(L + 1)
    if c > 0:  # the exit state: the next piece starts from it
        A = np.vstack([A, c * X[-1], c * settings.end_velocity_weight_s * V[-1]])
        b = np.concatenate([b, [c * (q[-1] - theta0), c * settings.end_velocity_weight_s * qd[-1]]])
    scale = float(np.mean(np.sum(A * A, axis=0)))
    base = scale if scale > 0 else 1.0
    ridge = settings.ridge_rel
    if solver is None:
        solve = fit_constrained
    else:  # the sample of each row: X, then a V, then the extra rows (taken at the last sample)
        n_per = 2 if a > 0 else 1
        rows = np.concatenate([np.tile(np.arange(L + 1), n_per), np.full(A.shape[0] - n_per * (L + 1), L)])
        solve = lambda A_, b_, ridge: solver(A_, b_, ridge=ridge, sample=rows)  # noqa: E731
    w = solve(A, b, ridge=ridge * base)
    while np.abs(w).sum() > settings.max_weight_l1 and ridge < MAX_RIDGE_REL:
        ridge *= 10.0  # more weight towards the uniform mixture (sum |w| = 1) until the bound holds
        w = solve(A, b, ridge=ridge * base)
    if settings.proved_pieces:
        accept = safeguard.fit_piece_proved if exact else safeguard.fit_piece_candidate
        while not accept(w, G, params):
            if ridge >= MAX_RIDGE_REL:
                raise FitError(f"a piece of {L} samples (G = {G:.6g} rad) has no weights up to the relative ridge "
                               f"{MAX_RIDGE_REL:g} proved stable (blocked at every hold, PD servo, computed torque); "
                               "fit with proved_pieces=False to keep pieces tfs verify may refute")
            ridge *= SAFEGUARD_RIDGE_STEP  # towards the uniform mixture, whose positive weights are proved
            w = solve(A, b, ridge=ridge * base)
    elif settings.stable_weights:
        while ridge < MAX_RIDGE_REL and not weights_locally_stable(w, G, params):
            ridge *= 10.0  # towards the uniform mixture, whose blocked-robot equilibrium is stable (w_i > 0)
            w = solve(A, b, ridge=ridge * base)
    return PieceFit(goal=float(q[-1]), weights=w, params=params, plan=theta0 + X @ w, v_end=float(V[-1] @ w))
