"""Stability of the pieces a movement model runs: the tests the fit makes, and the maths the proofs build on.

* :mod:`tfs.stability.jacobians`: float Jacobians of one DOF's mu-coupled mixture from the CasADi graph (robot
  blocked, PD servo) and :func:`weights_locally_stable`, the fit's float screening (``stable_weights``);
* :mod:`tfs.stability.exact`: exact rational decisions on a piece's linearisation (characteristic polynomials,
  Routh's count, the hold-free Lyapunov certificate);
* :mod:`tfs.stability.pieces`: the system a piece runs and the decisions of its three closed loops, with
  :func:`fit_piece_proved`, the fit's exact safeguard (``proved_pieces``).

The proofs package turns these decisions into certificates; nothing here imports it. The names of
:mod:`tfs.stability.jacobians` are loaded on first use (it needs CasADi; the exact decisions do not).
"""

from __future__ import annotations

from .pieces import (PREFILTER_ALPHAS, HoldFreeCheck, PieceSystem, ServoDecision, alpha_at_goal, blocked_matrix,
                     computed_torque_rhp_counts, fit_piece_candidate, fit_piece_proved, hold_free_certificate,
                     servo_decision, servo_matrix)

_JACOBIANS = ("SCREENING_GAINS", "RE_TOL", "jacobian_functions", "jacobian_evaluators", "equilibria",
              "mixture_jacobians", "weights_locally_stable")

__all__ = ["PieceSystem", "HoldFreeCheck", "ServoDecision", "alpha_at_goal", "blocked_matrix", "servo_matrix",
           "hold_free_certificate", "servo_decision", "computed_torque_rhp_counts", "fit_piece_candidate",
           "fit_piece_proved", "PREFILTER_ALPHAS", *_JACOBIANS]


def __getattr__(name: str):
    if name in _JACOBIANS:
        from . import jacobians

        return getattr(jacobians, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
