"""Goals changed while a :class:`tfs.replay.Planner` runs: ``planner.set_goal(...)`` (a DOF's goal, a segment's
sub-goal, or the final posture).

**Continuity.** A goal enters eq. (1) only through G in the primitives' accelerations: theta = start + sum w_i x_i
and theta' = sum w_i v_i (eqs. 3-4) are functions of the state (x, v), which a goal change keeps. So theta and
theta' are continuous at the change (theta'' jumps). ``proofs.live_goals.continuity_obligation`` checks this on
the CasADi graph, exactly: its theta and theta' outputs do not depend on G.

**The active piece** of a DOF whose goal changes runs from then on as the same piece (weights, tau bank, eps,
beta, mu) with G' = the new goal - the piece's start angle (the offset its primitives are measured from); a
later piece takes the new goal when it switches in, with its G taken at its switch as always. Nothing else
changes: the timing (each piece's recorded instant, or the triggered policy's wait), the weights, eps (fitted for
the old G; it is not rescaled).

**Stability of the switched system.** Each change starts a new system: the piece at G'. The obligation, decided
by ``proofs.live_goals.goal_change_certificates`` with the exact per-piece machinery of ``tfs verify``
(:mod:`proofs.pieces`): *that piece is PROVED at G'*, blocked at every hold of its interval (which the new goal
widens), PD-servoed and under computed torque. With finitely many changes the last one decides where the plan
ends: after it the system is one piece, and its verdict is the piece's. Before it, each piece runs for a
finite time from a finite state and the field is smooth with no finite escape for the unperturbed plan (eq. 5's
V never grows along it), so the state at each change is finite. Nothing is claimed for goals changed without end
(arbitrarily fast switching between stable systems can be unstable; that would need a common Lyapunov function
or a dwell time).

The changed goals stay through :meth:`tfs.replay.Planner.reset`. A planner with re-anchored switches (``rejoin_rate_per_s``) refuses a goal change: its switch states are those
of the recorded plan, which a new goal leaves.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

__all__ = ["set_goal", "goal"]


def _goal(planner) -> np.ndarray:
    return np.array([lst[-1][1].goal for lst in planner._pieces])


goal = property(_goal, doc="The final posture the planner now runs towards (D,) [rad] (after :meth:`set_goal`).")


def set_goal(planner, goal_rad, *, dof=None, segment: int | None = None) -> None:
    """Change a goal while the planner runs, theta and theta' continuous (module docstring).

    Parameters
    ----------
    goal_rad : float or array_like, shape (D,)
        The new goal, absolute [rad]: one angle with ``dof``, else one per DOF.
    dof : str or int, optional
        The DOF (name or index) whose goal changes; default every DOF.
    segment : int, optional
        The segment whose sub-goal (its end posture) changes; default the last one (the final posture). A
        segment the DOF has already finished is refused.

    Raises
    ------
    tfs.replay.ReplayError
        An unknown DOF or segment, a goal that is not a finite angle within 7 rad, a finished segment, or a planner
        with re-anchored switches.
    """
    from .replay import ReplayError

    m = planner.model
    if planner._rejoin is not None:
        raise ReplayError("set_goal: this planner re-anchors its switches on the recorded plan "
                          "(rejoin_rate_per_s); make one without it to change goals while it runs")
    if dof is None:
        dofs = list(range(m.n_dofs))
    elif isinstance(dof, str):
        if dof not in m.joint_names:
            raise ReplayError(f"set_goal: unknown DOF {dof!r}; the model's DOFs are {', '.join(m.joint_names)}")
        dofs = [m.joint_names.index(dof)]
    elif isinstance(dof, (int, np.integer)) and not isinstance(dof, bool) and 0 <= dof < m.n_dofs:
        dofs = [int(dof)]
    else:
        raise ReplayError(f"set_goal: dof must be a DOF name or an index in 0..{m.n_dofs - 1}, got {dof!r}")
    values = np.atleast_1d(np.asarray(goal_rad, dtype=float)).reshape(-1)
    if values.size != len(dofs) or not np.all(np.isfinite(values)) or np.any(np.abs(values) > 7.0):
        raise ReplayError(f"set_goal: expected {len(dofs)} finite goal angle(s) within 7 rad, got {goal_rad!r}")
    k = len(m.segments) - 1 if segment is None else segment
    if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or not 0 <= k < len(m.segments):
        raise ReplayError(f"set_goal: segment must be an index in 0..{len(m.segments) - 1}, got {segment!r}")
    targets = []
    for d in dofs:
        lst = planner._pieces[d]
        j = max(i for i, (seg, _) in enumerate(lst) if seg == k)  # the DOF's piece that ends segment k
        if j < planner._j[d]:
            raise ReplayError(f"set_goal: {m.joint_names[d]} has finished segment {k} (t = {planner.time_s:.3f} s); "
                              "change a later segment's goal")
        targets.append((d, j))
    for (d, j), g in zip(targets, values):
        seg, piece = planner._pieces[d][j]
        planner._pieces[d][j] = (seg, replace(piece, goal=float(g)))
        if j == planner._j[d]:  # the active piece: the new G from its start angle, the state kept
            planner._stepper.configure(G=float(g) - float(planner._offset[d]), dof=d)
    planner._theta_ddot = planner._stepper.theta_ddot.copy()  # theta and theta' unchanged: they do not depend on G
