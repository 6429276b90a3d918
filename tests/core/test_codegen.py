"""C generated from the CasADi graphs: the compiled functions give CasADi's numbers, and refuse bad input."""

import casadi as ca
import numpy as np
import pytest

from tfs.stability.jacobians import jacobian_evaluators as _jac_evaluators, jacobian_functions as _jac_functions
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


# -- the cache verifies what it loads and falls back when it cannot write ----------------------------------------
_BUILD_AND_CALL = """
import casadi as ca, warnings
from tfs.codegen import CompiledFunction, compile_library
a = ca.SX.sym("a", 2)
f = ca.Function("tfs_test_cache", [a], [ca.sum1(a * a)])
with warnings.catch_warnings(record=True) as caught:
    warnings.simplefilter("always")
    lib = compile_library("tfs_test_cache", [f], what="a test function")
    lib2 = compile_library("tfs_test_cache2", [f], what="another test function")
print("value", float(CompiledFunction(f, lib)([1.0, 2.0])[0][0, 0]) if lib is not None else None)
print("warnings", len(caught), *[str(w.message) for w in caught])
"""


def _child(cache, **env):
    import os
    import subprocess
    import sys

    full = dict(os.environ, PYTHONPATH=os.getcwd(), TFS_CACHE_DIR=str(cache), **env)
    return subprocess.run([sys.executable, "-c", _BUILD_AND_CALL], capture_output=True, text=True, timeout=300,
                          env=full)


@needs_cc
@pytest.mark.parametrize("damage", ["truncate", "zeros", "no marker"])
def test_a_damaged_cache_entry_is_rebuilt_not_loaded(tmp_path, damage):
    import hashlib

    first = _child(tmp_path)
    assert first.returncode == 0 and "value 5.0" in first.stdout, first.stderr
    (so,) = tmp_path.glob("tfs_test_cache_*.so")
    marker = so.with_name(so.name + ".sha256")
    assert marker.read_text().strip() == hashlib.sha256(so.read_bytes()).hexdigest()
    data = so.read_bytes()
    if damage == "truncate":
        so.write_bytes(data[: len(data) // 3])  # a build cut short: dlopen of it crashed with SIGBUS
    elif damage == "zeros":
        so.write_bytes(data[:4096] + bytes(len(data) - 4096))  # SIGSEGV
    else:
        marker.unlink()  # a library from before the marker, or whose build stopped before it
    again = _child(tmp_path)
    assert again.returncode == 0 and "value 5.0" in again.stdout and "warnings 0" in again.stdout, again.stderr
    assert marker.read_text().strip() == hashlib.sha256(so.read_bytes()).hexdigest()
    assert so.read_bytes() == data  # rebuilt (the build is deterministic)


@needs_cc
def test_an_unwritable_cache_falls_back_to_a_temporary_folder_with_one_warning(tmp_path):
    afile = tmp_path / "afile"
    afile.write_text("not a folder")
    out = _child(afile)
    assert out.returncode == 0 and "value 5.0" in out.stdout, out.stderr
    assert "warnings 1 " in out.stdout and "is a file, not a folder" in out.stdout
    assert "temporary folder" in out.stdout and afile.read_text() == "not a folder"
    home = _child("", HOME="/proc/self", XDG_CACHE_HOME="")  # a HOME where nothing can be created
    assert home.returncode == 0 and "value 5.0" in home.stdout and "warnings 1 " in home.stdout, home.stderr


@needs_cc
def test_without_any_writable_folder_casadi_evaluation_serves_with_one_warning(tmp_path, monkeypatch):
    import warnings

    import tfs.codegen as CG

    def no_temporary():
        raise OSError(30, "Read-only file system")

    afile = tmp_path / "afile"
    afile.write_text("x")
    monkeypatch.setenv("TFS_CACHE_DIR", str(afile))
    monkeypatch.setattr(CG, "_temporary_cache", no_temporary)
    monkeypatch.setattr(CG, "_warned", set())
    a = ca.SX.sym("a", 2)
    f = ca.Function("tfs_test_nowhere", [a], [ca.sum1(a)])
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        assert compile_library("tfs_test_nowhere", [f], what="a test function") is None
        assert compile_library("tfs_test_nowhere2", [f], what="a test function") is None
    assert len(caught) == 1 and "falls back to CasADi evaluation" in str(caught[0].message)
    assert "Read-only file system" in str(caught[0].message)
