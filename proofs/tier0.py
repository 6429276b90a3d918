"""Tier 0: the paper's stability claims (§2.1, eqs. 5-6, footnote 1), decided exactly on the CasADi graphs.

Every expression below is obtained by replaying the SX instruction tape of a :mod:`tfs.dynamics` Function
into sympy (:func:`proofs.tape.replay`); derivatives are CasADi ``jtimes`` of those graphs, replayed too. The
only hand-typed expressions are the *claims* (the bounds, the witness, the closed forms) that are checked
against the graph, never the equations themselves.

Exactness of the parameters. gamma, eps, beta, mu of a :class:`tfs.params.TFSParams` become exact rationals
by :func:`exact_param`: the shortest decimal that round-trips the double (``repr``), i.e. the number the user
wrote (0.005 -> 1/200). That is ``sympy.nsimplify(value, rational=True)`` for such decimals and differs from
the binary double by less than half an ulp. G, tau and the state stay symbolic: where a claim is stated for
all G and all tau > 0 it is proved for all of them at once. Every positivity argument used (``_positive``)
is a sign pattern of monomials (positive coefficients, even exponents in sign-indefinite variables), which is
decided exactly; no claim is accepted on a float.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import casadi as ca
import sympy as sp

from tfs.dynamics import dof_function, gain, lyapunov_function, primitive_function
from tfs.params import PAPER, TFSParams

from .obligations import Obligation, Verdict
from .tape import replay

__all__ = ["ExactParams", "exact_param", "exact_params", "tier0_obligations"]

METHOD = "exact: CasADi SX tape replayed into sympy; rational identities decided by cancel/expand to zero"

# Symbols. tau is positive by the TFSParams invariant; G is any real.
x, v, G, xb, th, thR, k = sp.symbols("x v G xb theta theta_R k", real=True)
tau = sp.Symbol("tau", positive=True)


def exact_param(value: float) -> sp.Rational:
    """The exact rational a parameter stands for: the shortest round-tripping decimal (``repr``) of the float."""
    return sp.Rational(repr(float(value)))


@dataclass(frozen=True)
class ExactParams:
    """gamma, eps, beta, mu as exact rationals; tau range as exact rationals; N."""

    gamma: sp.Rational
    eps: sp.Rational
    beta: sp.Rational
    mu: sp.Rational
    tau_min: sp.Rational
    tau_max: sp.Rational
    n_primitives: int

    def as_strings(self) -> dict:
        """The parameters as exact rational strings (``n_primitives`` an int), for evidence records."""
        return {k_: str(getattr(self, k_)) for k_ in ("gamma", "eps", "beta", "mu", "tau_min", "tau_max")} | {
            "n_primitives": self.n_primitives
        }


def exact_params(params: TFSParams) -> ExactParams:
    """``params`` with every float replaced by the rational it exactly is (:func:`exact_param`)."""
    return ExactParams(
        gamma=exact_param(params.gamma), eps=exact_param(params.eps), beta=exact_param(params.beta),
        mu=exact_param(params.mu), tau_min=exact_param(params.tau_min), tau_max=exact_param(params.tau_max),
        n_primitives=int(params.n_primitives),
    )


# ------------------------------------------------------------------------------------------------ helpers
def _is_zero(expr) -> bool:
    """Exact zero test of a rational function with rational coefficients."""
    return sp.cancel(sp.together(expr)) == 0


def _pattern_positive(poly_expr, free, positive, strict) -> bool:
    """Monomial sign pattern: all coefficients > 0, even exponents in ``free``; strict needs a term free of them."""
    gens = list(free) + list(positive)
    p = sp.Poly(sp.expand(poly_expr), *(gens or [sp.Dummy()]))
    terms = p.terms()
    if not terms:
        return False
    nfree = len(free)
    for monom, c in terms:
        if not (c.is_Rational and c > 0) or any(e % 2 for e in monom[:nfree]):
            return False
    return (not strict) or any(all(e == 0 for e in monom[:nfree]) for monom, _ in terms)


def _pd_quadratic_form(poly_expr, free) -> bool:
    """A homogeneous quadratic form in ``free`` with rational coefficients, positive definite (Sylvester)."""
    if not free:
        return False
    p = sp.Poly(sp.expand(poly_expr), *free)
    if not p.is_homogeneous or p.total_degree() != 2 or not all(c.is_Rational for c in p.coeffs()):
        return False
    M = sp.Matrix(len(free), len(free), lambda i, j: sp.Rational(1, 2) * sp.diff(poly_expr, free[i], free[j]))
    return all(M[:r, :r].det() > 0 for r in range(1, len(free) + 1))


def _positive(expr, *, free=(), positive=(), strict=True) -> bool:
    """Sign certificate of a rational function: True if it is > 0 (>= 0 if not strict) for all real ``free``
    and all positive ``positive`` symbols. Numerator and denominator are factored over the rationals; a factor
    with an even exponent is a square (>= 0), a factor with an odd exponent must show the monomial pattern of
    :func:`_pattern_positive` (positive coefficients, even exponents in ``free``). Strict positivity needs
    every factor strictly positive by that pattern; a positive definite binary quadratic form (leading minors
    exact) counts as >= 0. False means "not shown", never "negative"."""
    num, den = sp.fraction(sp.cancel(sp.together(expr)))
    gens = list(free) + list(positive)
    sign = 1
    for part in (num, den):
        c, factors = sp.factor_list(sp.expand(part), *(gens or [sp.Dummy()]))
        if c == 0:
            return False
        sign *= 1 if c > 0 else -1
        for f_, e_ in factors:
            fe = f_.as_expr()
            if _pattern_positive(fe, free, positive, True):
                continue
            if _pd_quadratic_form(fe, list(free)) and not strict:
                continue  # > 0 away from the origin of the free variables, 0 there
            if _pattern_positive(-fe, free, positive, True) and e_ % 2:
                sign = -sign
                continue
            if e_ % 2 == 0 and not strict:
                continue
            return False
    return sign > 0


def _det2(m) -> sp.Expr:
    return sp.expand(m[0][0] * m[1][1] - m[0][1] * m[1][0])


@functools.lru_cache(maxsize=16)
def _graphs(p: ExactParams) -> dict:
    """The replayed graphs for one parameter set (cached: tier 0 replays each graph once)."""
    pf = primitive_function()
    xd, vd = (o[0] for o in replay(pf, [x, v, G, th, th, tau, p.gamma, p.eps, p.beta, p.mu]))
    (V,) = replay(lyapunov_function(), [x, v, G, tau, p.gamma, p.eps, p.beta])[0]

    # V' = grad V . f and the strict V_s = V + k (x - G) v, derived on the SX graphs (jtimes) and replayed.
    sx = {n: ca.SX.sym(n) for n in ("x", "v", "G", "theta", "tau", "gamma", "eps", "beta", "mu", "k")}
    z = ca.vertcat(sx["x"], sx["v"])
    fx, fv = pf(sx["x"], sx["v"], sx["G"], sx["theta"], sx["theta"], sx["tau"], sx["gamma"], sx["eps"],
                sx["beta"], sx["mu"])
    Vsx = lyapunov_function()(sx["x"], sx["v"], sx["G"], sx["tau"], sx["gamma"], sx["eps"], sx["beta"])
    Vs_sx = Vsx + sx["k"] * (sx["x"] - sx["G"]) * sx["v"]
    fz = ca.vertcat(fx, fv)
    names = ["x", "v", "G", "theta", "tau", "gamma", "eps", "beta", "mu", "k"]
    lie = ca.Function("tfs_lyapunov_lie", [sx[n] for n in names],
                      [ca.jtimes(Vsx, z, fz), ca.jtimes(Vs_sx, z, fz)], names, ["V_dot", "Vs_dot"])
    Vdot, Vsdot = (o[0] for o in replay(lie, [x, v, G, th, tau, p.gamma, p.eps, p.beta, p.mu, k]))
    return {"x_dot": xd, "v_dot": vd, "V": V, "V_dot": Vdot, "Vs_dot": Vsdot, "n_instr_lie": lie.n_instructions()}


# ------------------------------------------------------------------------------------------------ deciders
def _decide_equilibrium(p: ExactParams):
    g = _graphs(p)
    if not _is_zero(g["x_dot"] - v):
        return Verdict.OPEN, {"reason": "x' is not v on the graph"}, None
    num, den = sp.fraction(sp.cancel(g["v_dot"].subs(v, 0)))
    q, r = sp.div(sp.Poly(num, x), sp.Poly(x - G, x))
    if not r.is_zero:
        return Verdict.OPEN, {"reason": "v'(x, 0) not divisible by (x - G)"}, None
    quot = q.as_expr() / den
    if not _positive(-quot, free=(x, G), positive=(tau,)):
        return Verdict.OPEN, {"reason": "sign of v'(x,0)/(x-G) not shown"}, None
    return Verdict.PROVED, {
        "x_dot": "x' = v on the graph, so v = 0 at any equilibrium",
        "v_dot_at_v0": f"v'(x, 0) = (x - G) * q(x, G, tau), q = {sp.factor(quot)}",
        "sign": "-q > 0 for all real x, G and tau > 0 (positive monomials, even powers)",
        "conclusion": "(G, 0) is the only equilibrium",
    }, None


def _decide_eq5(p: ExactParams):
    g = _graphs(p)
    V = g["V"].subs(x, xb + G)
    bmin = sp.Rational(2, 3) * (9 * p.gamma * G**2 + G**2 + 9 * p.gamma * p.eps)
    kq = p.beta * tau * bmin / (12 * (G**2 + p.eps))
    rest = p.beta * tau * (xb + sp.Rational(4, 3) * G) ** 2 * xb**2 / (4 * (G**2 + p.eps))
    if not _is_zero(V - (v**2 / 2 + kq * xb**2) - rest):
        return Verdict.REFUTED, {"reason": "the lower-bound identity fails on the graph of eq. (5)"}, None
    if not (_positive(kq, free=(G,), positive=(tau,)) and _positive(rest, free=(xb, G), positive=(tau,), strict=False)):
        return Verdict.OPEN, {"reason": "sign of k or of the remainder not shown"}, None
    return Verdict.PROVED, {
        "identity": "V - (v^2/2 + k xb^2) = beta*tau*(xb + 4G/3)^2 xb^2 / (4(G^2+eps))  (exact, on the graph)",
        "k": str(sp.factor(kq)),
        "bracket_min": str(sp.factor(bmin)),
        "conclusion": "V >= v^2/2 + k xb^2 with k > 0 for every G and tau > 0: positive definite, radially unbounded",
    }, None


def _decide_eq6_corrected(p: ExactParams):
    g = _graphs(p)
    a = gain(x, G, p.gamma, p.eps)
    if not _is_zero(g["V_dot"] + tau * a * v**2):
        return Verdict.REFUTED, {"reason": "V' != -tau a v^2"}, None
    return Verdict.PROVED, {
        "identity": "grad V . f = -tau*(gamma + x^2/(G^2+eps))*v^2 exactly (jtimes of the graphs, theta_R = theta)",
        "lie_derivative_instructions": g["n_instr_lie"],
    }, None


def _decide_eq6_literal(p: ExactParams):
    g = _graphs(p)
    a = gain(x, G, p.gamma, p.eps)
    printed = -tau * a * g["v_dot"] ** 2  # eq. (6) as printed: v'^2
    pt = {x: sp.Integer(1), G: sp.Integer(1), v: sp.Integer(1), tau: sp.Integer(15), th: sp.Integer(0)}
    true_val = sp.nsimplify(g["V_dot"].subs(pt))
    printed_val = sp.nsimplify(printed.subs(pt))
    witness = {"xb": "0", "x": "1", "G": "1", "v": "1", "tau": "15", "V_dot": str(true_val),
               "printed_eq6": str(printed_val), "V_dot_float": float(true_val), "printed_float": float(printed_val)}
    if true_val != printed_val:
        return Verdict.REFUTED, {"claim": "V' = -tau*a(x)*v'^2 (as printed)", "corrected": "v^2, see T0.eq6_corrected"}, witness
    return Verdict.OPEN, {"reason": "witness does not separate the two forms for these parameters"}, witness


def _decide_lasalle(p: ExactParams):
    verdicts = [d(p)[0] for d in (_decide_equilibrium, _decide_eq5, _decide_eq6_corrected)]
    if any(vd != Verdict.PROVED for vd in verdicts):
        return Verdict.OPEN, {"reason": "a prerequisite is not proved", "prerequisites": [str(x_) for x_ in verdicts]}, None
    g = _graphs(p)
    ratio = sp.cancel(g["V_dot"] / v**2)
    if not _positive(-ratio, free=(x, G), positive=(tau,)):
        return Verdict.OPEN, {"reason": "-V'/v^2 > 0 not shown"}, None
    return Verdict.PROVED, {
        "zero_set": "V'/v^2 < 0 everywhere, so {V' = 0} = {v = 0}",
        "invariance": "on v == 0 the graph gives v' = (x - G) q with q < 0 (T0.equilibrium): only xb = 0 stays",
        "conclusion": "largest invariant set {(G, 0)}; with V radially unbounded (T0.eq5): globally asymptotically stable",
    }, None


def _strict_bounds(p: ExactParams):
    kmax1 = tau * p.gamma * p.beta / (p.beta + tau * p.gamma / 4)
    kmax2 = sp.sqrt(tau * p.beta * p.gamma)
    return kmax1, kmax2


def _decide_strict(p: ExactParams):
    g = _graphs(p)
    a = gain(x, G, p.gamma, p.eps)
    e = x - G
    Q1 = k * tau * p.beta * e**2 + k * tau * e * v + tau * v**2
    # (1) -V_s' = a*Q1 - k v^2 = (a - gamma)*Q1 + (gamma*Q1 - k v^2), exactly on the graph.
    if not _is_zero(-g["Vs_dot"] - (a * Q1 - k * v**2)):
        return Verdict.REFUTED, {"reason": "-V_s' decomposition fails on the graph"}, None
    kmax1, kmax2 = _strict_bounds(p)
    M1 = [[k * tau * p.beta, k * tau / 2], [k * tau / 2, tau]]
    M2 = [[p.gamma * k * tau * p.beta, p.gamma * k * tau / 2], [p.gamma * k * tau / 2, p.gamma * tau - k]]
    ok = _positive(a - p.gamma, free=(x, G), strict=False)  # a - gamma = x^2/(G^2+eps) >= 0
    # M1 > 0 for 0 < k < 4 beta; kmax1 < 4 beta.
    ok &= _is_zero(_det2(M1) - k * tau**2 * (p.beta - k / 4))
    ok &= _positive(4 * p.beta - kmax1, positive=(tau,))
    # M2 > 0 for 0 < k < kmax1: det M2 = gamma k tau (beta + gamma tau/4) (kmax1 - k).
    ok &= _is_zero(_det2(M2) - p.gamma * k * tau * (p.beta + p.gamma * tau / 4) * (kmax1 - k))
    # (2) V_s >= v^2/2 + k xb v + tau beta gamma xb^2 / 2 (+ a nonnegative rest), P > 0 iff k^2 < tau beta gamma.
    rest = tau * p.beta * e**2 * (3 * (e + sp.Rational(4, 3) * G) ** 2 + sp.Rational(2, 3) * G**2) / (12 * (G**2 + p.eps))
    ok &= _is_zero(g["V"] - v**2 / 2 - tau * p.beta * p.gamma * e**2 / 2 - rest)
    ok &= _positive(rest, free=(x, G), positive=(tau,), strict=False)
    P = [[tau * p.beta * p.gamma / 2, k / 2], [k / 2, sp.Rational(1, 2)]]
    ok &= _is_zero(_det2(P) - (kmax2**2 - k**2) / 4)
    if not ok:
        return Verdict.OPEN, {"reason": "a step of the strict-Lyapunov certificate failed"}, None
    kk = {f"tau={t}": {"k_max": float(min(kmax1.subs(tau, t), kmax2.subs(tau, t))),
                       "k_max_exact": str(sp.Min(kmax1.subs(tau, t), kmax2.subs(tau, t)))}
          for t in (p.tau_min, p.tau_max)}
    return Verdict.PROVED, {
        "V_s": "V + k*(x - G)*v",
        "decay": "-V_s' = (a - gamma) Q1 + z^T M2 z with Q1 >= 0, M2 > 0 for 0 < k < tau gamma beta/(beta + tau gamma/4)",
        "lower_bound": "V_s >= z^T P z, P > 0 for k < sqrt(tau beta gamma), z = (x - G, v)",
        "det_M2": "gamma k tau (beta + gamma tau/4) (k_max1 - k)",
        "range": "all real G, all tau > 0, 0 < k < min(k_max1(tau), sqrt(tau beta gamma))",
        "k_max_at_tau_range": kk,
        "conclusion": "V_s is a strict Lyapunov function with quadratic bounds z^T P z <= V_s, -V_s' >= z^T M2 z (no LaSalle)",
    }, None


@functools.lru_cache(maxsize=8)
def _mixture_graph(p: ExactParams, feedback: bool):
    n = p.n_primitives
    X = sp.symbols(f"x0:{n}", real=True)
    Vv = sp.symbols(f"v0:{n}", real=True)
    W = sp.symbols(f"w0:{n}", real=True)
    T = sp.symbols(f"tau0:{n}", positive=True)
    mu_s = sp.Symbol("mu", real=True)
    outs = replay(dof_function(n, feedback=feedback), [X, Vv, W, G, thR, T, p.gamma, p.eps, p.beta,
                                                       mu_s if not feedback else p.mu])
    return X, Vv, W, T, mu_s, outs


def _decide_mixture(p: ExactParams):
    n = p.n_primitives
    X, Vv, W, T, mu_s, (xd, vd, theta, theta_d) = _mixture_graph(p, False)
    theta = theta[0]
    free_syms = set().union(*(sp.sympify(e).free_symbols for e in list(xd) + list(vd)))
    if mu_s in free_syms or thR in free_syms:
        return Verdict.REFUTED, {"reason": "mu or theta_R appear in the graph with feedback=False"}, None
    g = _graphs(p)
    for i in range(n):
        single = g["v_dot"].subs({x: X[i], v: Vv[i], tau: T[i]}, simultaneous=True)
        if not (_is_zero(vd[i] - single) and _is_zero(xd[i] - Vv[i])):
            return Verdict.REFUTED, {"reason": f"primitive {i} of the mixture is not the single primitive"}, None
    at_eq = {X[i]: G for i in range(n)} | {Vv[i]: 0 for i in range(n)}
    if not _is_zero(theta.subs(at_eq) - sum(W) * G):
        return Verdict.REFUTED, {"reason": "theta at the equilibrium is not (sum w) G"}, None
    return Verdict.PROVED, {
        "decoupling": f"with theta_R = theta the graph of the N = {n} mixture has no mu and no theta_R; primitive i "
        "is exactly the single primitive with tau_i (so T0.equilibrium..T0.strict_lyapunov apply to each)",
        "limit": "theta = w . x -> (sum w) G for any real weights; = G when sum w = 1",
    }, None


def _decide_footnote(p: ExactParams):
    n = p.n_primitives
    X, Vv, W, T, _, (xd, vd, theta, theta_d) = _mixture_graph(p, True)
    theta = theta[0]
    sumw1 = {W[-1]: 1 - sum(W[:-1])}
    xstar = (p.beta * G + p.mu * thR) / (p.beta + p.mu)
    # At v = 0: x_i' = v_i = 0 and v_i' = tau_i a(x_i) L_i(x) with a > 0 (T0.equilibrium), L affine in x.
    if not all(_is_zero(xd[i] - Vv[i]) for i in range(n)):
        return Verdict.REFUTED, {"reason": "x_i' is not v_i"}, None
    L = [sp.cancel(vd[i].subs({Vv[j]: 0 for j in range(n)}) / (T[i] * gain(X[i], G, p.gamma, p.eps))) for i in range(n)]
    if not all(sp.Poly(l_, *X).total_degree() <= 1 and not (sp.Poly(l_, *X).free_symbols & set(T)) for l_ in L):
        return Verdict.OPEN, {"reason": "v_i'/(tau_i a(x_i)) at v = 0 is not affine in x"}, None
    at = {X[i]: xstar for i in range(n)}
    if not all(sp.expand(l_.subs(at).subs(sumw1)) == 0 for l_ in L):
        return Verdict.REFUTED, {"reason": "x_i = (beta G + mu theta_R)/(beta + mu) is not an equilibrium"}, None
    if not _is_zero(theta.subs(at).subs(sumw1) - xstar):
        return Verdict.REFUTED, {"reason": "theta* differs from x*"}, None
    # Uniqueness: the affine equilibrium equations have the matrix -(beta I + mu 1 w^T).
    A = sp.Matrix(L).jacobian(sp.Matrix(X))
    target = -(p.beta * sp.eye(n) + p.mu * sp.ones(n, 1) * sp.Matrix([W]))
    if not all(sp.expand(e) == 0 for e in (A - target)):
        return Verdict.OPEN, {"reason": "structure of the equilibrium equations not shown"}, None
    return Verdict.PROVED, {
        "equilibrium": "x_i* = theta* = (beta G + mu theta_R)/(beta + mu) for constant theta_R and sum w = 1",
        "value": str(sp.simplify(xstar)),
        "uniqueness": "equilibrium equations L(x) = 0 are affine with matrix -(beta I + mu 1 w^T), "
        "det = (-1)^N beta^(N-1) (beta + mu sum w) != 0",
    }, None


# ------------------------------------------------------------------------------------------------ obligations
def tier0_obligations(params: TFSParams = PAPER) -> list[Obligation]:
    """The exact tier-0 obligations for ``params`` (gamma, eps, beta, mu exact; G and tau symbolic)."""
    p = exact_params(params)
    rng = f"gamma={p.gamma}, eps={p.eps}, beta={p.beta}, mu={p.mu} (exact); all real G; all tau > 0"
    base = ("theta_R = theta (no perturbation)", "tau > 0, gamma > 0, eps > 0, beta > 0 (TFSParams invariants)")

    def ob(id_, statement, decide, *, expected=Verdict.PROVED, assumptions=base, prange=rng):
        return Obligation.make(id=id_, statement=statement, assumptions=assumptions, parameter_range=prange,
                               method=METHOD, decide=functools.partial(decide, p), expected=expected)

    return [
        ob("T0.equilibrium", "(x, v) = (G, 0) is the unique equilibrium of one primitive", _decide_equilibrium),
        ob("T0.eq5_positive_definite", "eq. 5 is positive definite with V >= v^2/2 + k xb^2, k > 0; radially "
           "unbounded", _decide_eq5),
        ob("T0.eq6_corrected", "V' = -tau*(gamma + x^2/(G^2+eps))*v^2 along the flow (eq. 6 with v^2)",
           _decide_eq6_corrected),
        ob("T0.eq6_literal", "eq. 6 as printed: V' = -tau*(gamma + x^2/(G^2+eps))*v'^2", _decide_eq6_literal,
           expected=Verdict.REFUTED),
        ob("T0.lasalle_gas", "LaSalle: largest invariant set in {V' = 0} is {(G, 0)}; one primitive is GAS",
           _decide_lasalle),
        ob("T0.strict_lyapunov", "V_s = V + k xb v is a strict Lyapunov function for 0 < k < min(tau gamma beta/"
           "(beta + tau gamma/4), sqrt(tau beta gamma))", _decide_strict),
        ob("T0.mixture_decoupled", f"the N = {p.n_primitives} mixture with theta_R = theta decouples (no mu term) "
           "and theta -> (sum w) G", _decide_mixture),
        ob("T0.footnote_shifted_equilibrium", "constant theta_R, sum w = 1: unique equilibrium x_i* = theta* = "
           "(beta G + mu theta_R)/(beta + mu)", _decide_footnote,
           assumptions=("theta_R constant (robot blocked)", "sum w = 1", "TFSParams invariants")),
    ]
