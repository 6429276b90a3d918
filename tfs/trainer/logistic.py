r"""L2-regularised logistic regression, the learner of the trainer's learned direction.

The coefficients minimise the negative log-likelihood plus a ridge on the weights (the intercept is not
penalised, up to a :math:`10^{-9}` term that keeps the Hessian definite):

.. math::

    f(w, c) = \sum_i \left[\log\left(1 + e^{\eta_i}\right) - y_i \eta_i\right]
              + \frac{\ell_2}{2} \lVert w \rVert^2 + \frac{10^{-9}}{2} c^2,
    \qquad \eta_i = x_i \cdot w + c .

The problem is smooth and strictly convex, so :func:`scipy.optimize.minimize`'s Newton conjugate-gradient
method (``Newton-CG``, with the exact Hessian-vector product) reaches its unique minimum; the result is accepted
when the gradient is below :data:`GTOL` (scipy reports a "precision loss" when the last steps are at rounding
level, which at this tolerance is the converged solution).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize
from scipy.special import expit

__all__ = ["LogisticFit", "fit_logistic", "XTOL", "GTOL", "INTERCEPT_RIDGE"]

XTOL = 1e-12
"""Newton-CG's stopping tolerance on the mean relative step."""

GTOL = 1e-6
"""Largest gradient component of an accepted minimum (the objective is a sum over the executions, of order
10-100; converged fits end near 1e-8)."""

INTERCEPT_RIDGE = 1e-9
"""The intercept's ridge weight: not penalised, but the Hessian stays definite for a constant feature."""


@dataclass(frozen=True, kw_only=True, eq=False)
class LogisticFit:
    """A fitted logistic regression :math:`P(y = 1 \\mid x) = \\sigma(x \\cdot w + c)`.

    Parameters
    ----------
    weights : ndarray, shape (p,)
        w, one per feature.
    intercept : float
        c.
    """

    weights: np.ndarray
    intercept: float


def fit_logistic(X, y, l2: float) -> LogisticFit:
    """Fit an L2-regularised logistic regression (module docstring: the objective).

    Parameters
    ----------
    X : ndarray, shape (n, p)
        Features, one row per sample.
    y : ndarray, shape (n,)
        Labels, 0 or 1.
    l2 : float
        Ridge weight on w (> 0).

    Returns
    -------
    LogisticFit

    Raises
    ------
    RuntimeError
        The minimiser did not converge (gradient above :data:`GTOL`).
    """
    X = np.asarray(X, dtype=float)
    y = np.asarray(y, dtype=float)
    n, p = X.shape
    Xa = np.column_stack([X, np.ones(n)])
    r = np.full(p + 1, float(l2))
    r[-1] = INTERCEPT_RIDGE

    def objective(beta):
        """f and its gradient."""
        eta = Xa @ beta
        f = float(np.sum(np.logaddexp(0.0, eta) - y * eta) + 0.5 * np.sum(r * beta * beta))
        return f, Xa.T @ (expit(eta) - y) + r * beta

    def hessian_product(beta, v):
        """The Hessian of f at ``beta`` times ``v``."""
        pr = expit(Xa @ beta)
        return Xa.T @ ((pr * (1.0 - pr)) * (Xa @ v)) + r * v

    res = minimize(objective, np.zeros(p + 1), jac=True, hessp=hessian_product, method="Newton-CG",
                   options={"xtol": XTOL, "maxiter": 200})
    if not np.all(np.isfinite(res.x)) or float(np.max(np.abs(res.jac))) > GTOL:
        raise RuntimeError(f"logistic regression did not converge: {res.message}")
    return LogisticFit(weights=res.x[:-1], intercept=float(res.x[-1]))
