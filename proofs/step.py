"""The discrete step at every rate it runs: the ROS2 step of :mod:`tfs.stepper` near a piece's equilibrium.

At an equilibrium y* of the field (f(y*) = 0, theta_R held over the step) the derivative of one ROS2 step with
the exact Jacobian J = f'(y*) is ``R(h J)``: the stages are k1 = W^-1 f(y), k2 = W^-1 (f(y + h k1) - 2 k1),
W = I - g h J(y), and every derivative of W(y) multiplies f(y*) = 0. With g the stepper's GAMMA_ROS2,

    R(z) = 1 + 2 z / (1 - g z) + (z^2 / 2 - z) / (1 - g z)^2.

:func:`step_identity` checks ``d step / d y (y*) = R(h J)`` on the step's CasADi graph in exact rationals at
given points (the construction, :func:`tfs.stepper.ros2_step_function`); :func:`stability_function_obligation`
proves exactly that |R(z)| < 1 on the open left half-plane (its pole 1/g lies right, |R| <= 1 on the imaginary
axis and at infinity, maximum modulus). Hence at a piece whose linearisation is Hurwitz (PROVED), every step of
every length h > 0 maps a neighbourhood of y* into itself contracting in the linearisation: the spectrum of
R(h J) is {R(h lambda)}, inside the unit disc; steps of different lengths commute (all are functions of J), so
any sequence of them (the error-controlled stepper's) converges too. No rate bound is needed: the step is
L-stable at every rate. What is not covered: the sampled-data loop with the robot (theta_R held over a 420 Hz
period while the robot moves), and the step far from the equilibrium.
"""

from __future__ import annotations

import functools

import casadi as ca
import sympy as sp

from tfs.stepper import GAMMA_ROS2, ros2_step_function

from .obligations import Obligation, lemma_obligation
from .tape import exact_rational, replay

__all__ = ["stability_function", "stability_function_obligation", "step_identity", "ros2_a_stable"]


def stability_function(z, g=None):
    """R(z) of ROS2 with the stepper's g (exact rational of GAMMA_ROS2 unless given)."""
    g = exact_rational(GAMMA_ROS2) if g is None else g
    return 1 + 2 * z / (1 - g * z) + (z**2 / 2 - z) / (1 - g * z) ** 2


@functools.lru_cache(maxsize=1)
def ros2_a_stable() -> tuple[bool, dict]:
    """Whether |R(z)| < 1 on Re z < 0 for the stepper's ROS2, decided exactly (module docstring).

    Returns
    -------
    ok : bool
        True when R's only pole is 1/g > 0, |D(iy)|^2 - |N(iy)|^2 >= 0 for every real y and |R(infinity)| < 1.
    evidence : dict
        g, the polynomial E(y) = |D(iy)|^2 - |N(iy)|^2 and R(infinity), or the failed condition.
    """
    g = exact_rational(GAMMA_ROS2)
    z = sp.Symbol("z")
    y = sp.Symbol("y", real=True)
    num, den = sp.fraction(sp.cancel(sp.together(stability_function(z, g))))
    if sp.Poly(den, z).degree() != 2 or sp.solve(den, z) != [1 / g]:
        return False, {"failed": f"denominator {den} does not vanish only at 1/g"}
    on_axis = sp.expand((den * sp.conjugate(den) - num * sp.conjugate(num)).subs(z, sp.I * y))
    E = sp.Poly(sp.expand(sp.re(on_axis)), y)
    if sp.im(on_axis) != 0:
        return False, {"failed": "|D|^2 - |N|^2 is not real on the axis"}
    coeffs = E.all_coeffs()
    # E(y) >= 0 for every real y: no real root of odd multiplicity and E > 0 at y = 1
    real_roots = sp.Poly(E, y).count_roots() if E.degree() > 0 else 0
    nonneg = all(c >= 0 for c in coeffs) or (real_roots == 0 and E.eval(1) > 0)
    lead_n, lead_d = sp.Poly(num, z).LC(), sp.Poly(den, z).LC()
    at_infinity = abs(lead_n / lead_d) if sp.Poly(num, z).degree() == 2 else 0
    ok = bool(nonneg and at_infinity < 1)
    return ok, {"g": str(g), "E(y) = |D(iy)|^2 - |N(iy)|^2": str(E.as_expr()), "R(infinity)": str(at_infinity)}


def stability_function_obligation() -> Obligation:
    """'|R(z)| < 1 for Re z < 0' for the stepper's ROS2 (expected PROVED)."""
    return lemma_obligation(
        id="T2.ros2_a_stable",
        statement="the stepper's ROS2 stability function satisfies |R(z)| < 1 on Re z < 0 (A-stable), so its step "
                  "contracts the linearisation of every Hurwitz piece for every step length h > 0",
        assumptions=("g = the double GAMMA_ROS2, exactly", "the step's linearisation is R(hJ) (step_identity)"),
        parameter_range="every h > 0",
        method="exact: |D(iy)|^2 - |N(iy)|^2 >= 0 (coefficients or Sturm), |R(inf)| < 1, pole at 1/g > 0",
        holds=ros2_a_stable,
    )


@functools.lru_cache(maxsize=8)
def _step_jacobian(n: int) -> ca.Function:
    f = ros2_step_function(n, feedback=True)
    ins = [ca.SX.sym(f.name_in(i), f.sparsity_in(i)) for i in range(f.n_in())]
    out = f(*ins)
    z = ca.vertcat(ins[0], ins[1])
    return ca.Function("tfs_step_jacobian", ins, [ca.densify(ca.jacobian(ca.vertcat(out[0], out[1]), z))])


def step_identity(w, tau, G, hold, gamma, eps, beta, mu, h) -> bool:
    """True when the derivative of the step graph at the blocked equilibrium equals R(h J) exactly, at these
    (rational) values; J the structured Jacobian A(alpha) (:mod:`tfs.stability.exact`)."""
    q = [exact_rational(v) if not isinstance(v, sp.Basic) else v for v in (G, hold, gamma, eps, beta, mu, h)]
    G, hold, gamma, eps, beta, mu, h = q
    w = [exact_rational(v) for v in w]
    tau = [exact_rational(v) for v in tau]
    n = len(w)
    c = (beta * G + mu * hold) / (beta + mu * sum(w))
    Jf = _step_jacobian(n)
    (vals,) = replay(Jf, [[c] * n, [0] * n, w, G, hold, tau, gamma, eps, beta, mu, h])
    M = sp.zeros(2 * n, 2 * n)
    for val, i, j in zip(vals, Jf.sparsity_out(0).row(), Jf.sparsity_out(0).get_col()):
        M[i, j] = val
    a = gamma + c**2 / (G**2 + eps)
    T = sp.diag(*tau)
    K = beta * sp.eye(n) + mu * sp.ones(n, 1) * sp.Matrix([w])
    A = sp.Matrix(sp.BlockMatrix([[sp.zeros(n), sp.eye(n)], [-a * T * K, -a * T]]))
    g = exact_rational(GAMMA_ROS2)
    Winv = (sp.eye(2 * n) - g * h * A).inv()
    R = sp.eye(2 * n) + 2 * h * A * Winv + (h**2 * A * A / 2 - h * A) * Winv * Winv
    return all(sp.cancel(e) == 0 for e in (M - R))
