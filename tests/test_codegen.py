"""C generated from the CasADi graphs: the compiled functions give CasADi's numbers, and refuse bad input."""

import casadi as ca
import numpy as np
import pytest

from proofs.tier2 import _jac_evaluators, _jac_functions
from tfs.codegen import CompiledFunction, compile_library, compiler
from tfs.params import PAPER

needs_cc = pytest.mark.skipif(compiler() is None, reason="no C compiler: the CasADi fallback is used instead")


@needs_cc
def test_compiled_tier2_jacobians_equal_casadi():
    rng = np.random.default_rng(3)
    n = PAPER.n_primitives
    Jb, Js = _jac_functions(n)
    cb, cs = _jac_evaluators(n)
    for _ in range(5):
        x, v, w = rng.normal(size=(3, n))
        G, thR, q = rng.normal(size=3)
        pars = [w, G, PAPER.tau, PAPER.gamma, PAPER.eps, PAPER.beta, PAPER.mu]
        np.testing.assert_allclose(cb(x, v, thR, *pars), np.array(Jb(x, v, thR, *pars)), rtol=1e-13, atol=1e-12)
        np.testing.assert_allclose(cs(x, v, q, 0.3, *pars, 400.0, 40.0),
                                   np.array(Js(x, v, q, 0.3, *pars, 400.0, 40.0)), rtol=1e-13, atol=1e-12)


@needs_cc
def test_compiled_function_shapes_and_errors():
    a = ca.SX.sym("a", 2)
    b = ca.SX.sym("b")
    f = ca.Function("tfs_test_outer", [a, b], [ca.densify(b * ca.mtimes(a, ca.DM([[1, 2, 3]]))), ca.sum1(a)])
    lib = compile_library("tfs_test_outer", [f], what="a test function")
    c = CompiledFunction(f, lib)
    M, s = c([1.0, 2.0], 2.0)
    np.testing.assert_array_equal(M, [[2, 4, 6], [4, 8, 12]])  # column-major storage handled
    assert s.shape == (1, 1) and s[0, 0] == 3
    with pytest.raises(ValueError, match="input 0 must have 2 element"):
        c([1.0, 2.0, 3.0], 1.0)
    with pytest.raises(TypeError, match="takes 2 inputs"):
        c([1.0, 2.0])
    sparse = ca.Function("tfs_test_sparse", [a], [ca.jacobian(a * a, a)])
    with pytest.raises(ValueError, match="densify"):
        CompiledFunction(sparse, lib)
