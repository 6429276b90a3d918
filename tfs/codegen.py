"""C code generated from CasADi graphs, compiled once and cached on disk.

The equations exist once, as CasADi SX graphs (:mod:`tfs.dynamics`); where a graph is evaluated in a hot loop
(the stepper's tick, the per-piece stability check of a fit), CasADi's code generator turns it into C, which
is compiled with the system's C compiler into a shared library under the cache folder (``$TFS_CACHE_DIR``,
else ``$XDG_CACHE_HOME/tfs`` or ``~/.cache/tfs``), keyed by a hash of the source, the compiler and the flags. An entry is loaded only when its
checksum marker (written after the library is complete) matches its bytes; a partial or corrupt entry is rebuilt. When the
cache folder cannot be written, a temporary folder of the process serves instead, and when that fails too,
CasADi evaluation (one warning each).
Without a compiler :func:`compile_library` returns None (a failed compile also warns) and callers fall back to
CasADi's own evaluation of the same graph (same numbers to round-off).
"""

from __future__ import annotations

import atexit
import ctypes
import hashlib
import os
import shutil
import subprocess
import sys
import tempfile
import warnings
from pathlib import Path
from typing import Sequence

import casadi as ca
import numpy as np

from .files import atomic_path, atomic_write

__all__ = ["CodegenWarning", "cache_dir", "compiler", "compile_library", "CompiledFunction", "compiled_functions"]

FLAGS = ("-O3", "-fPIC", "-shared", "-std=c99", "-fno-fast-math")
CODEGEN_OPTIONS = {"with_header": True, "casadi_real": "double", "casadi_int": "long long int"}


class CodegenWarning(UserWarning):
    """Compiling generated code failed or no compiler was found: the slower CasADi evaluation is used."""


def cache_dir() -> Path:
    """Folder of the compiled libraries."""
    root = os.environ.get("TFS_CACHE_DIR")
    if root:
        return Path(root)
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "tfs"


def compiler() -> str | None:
    """The C compiler to use ($CC, cc, gcc or clang), or None."""
    for cc in (os.environ.get("CC"), "cc", "gcc", "clang"):
        if cc and shutil.which(cc):
            return cc
    return None


MARKER_SUFFIX = ".sha256"
"""A cache entry ``NAME.so`` is trusted only beside ``NAME.so.sha256`` holding its SHA-256, written after the
library is complete; an entry without it, or whose bytes do not match, is rebuilt (never loaded)."""

_session_folder: Path | None = None
_warned: set[str] = set()


def _warn_once(message: str) -> None:
    if message not in _warned:
        _warned.add(message)
        warnings.warn(message, CodegenWarning, stacklevel=4)


def _temporary_cache() -> Path:
    """A folder of this process for compiled libraries, removed when it exits."""
    global _session_folder
    if _session_folder is None or not _session_folder.is_dir():
        _session_folder = Path(tempfile.mkdtemp(prefix="tfs-cache-"))
        atexit.register(shutil.rmtree, _session_folder, ignore_errors=True)
    return _session_folder


def _writable(folder: Path) -> str | None:
    """None if ``folder`` is (or could be made) a writable folder, else the reason."""
    if folder.exists() and not folder.is_dir():
        return "is a file, not a folder"
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        return f"cannot be created ({exc.strerror or exc})"
    if not os.access(folder, os.W_OK | os.X_OK):
        return "not writable"
    return None


def _load_verified(lib_path: Path) -> ctypes.CDLL | None:
    """The library at ``lib_path`` if its marker matches its bytes, else None (missing, partial or corrupt)."""
    try:
        expected = lib_path.with_name(lib_path.name + MARKER_SUFFIX).read_text().strip()
        actual = hashlib.sha256(lib_path.read_bytes()).hexdigest()
    except (OSError, UnicodeDecodeError):
        return None
    if expected != actual:
        return None
    try:
        return ctypes.CDLL(str(lib_path))
    except OSError:
        return None


def _store(built: Path, lib_path: Path) -> None:
    """Copy the library ``built`` into the cache, then its marker (each atomically: a concurrent process finds
    either no entry, an entry it rebuilds, or a complete one)."""
    with atomic_path(lib_path) as tmp:
        shutil.copyfile(built, tmp)
    atomic_write(lib_path.with_name(lib_path.name + MARKER_SUFFIX),
                 hashlib.sha256(built.read_bytes()).hexdigest() + "\n")


def _install(built: Path, folder: Path | None, name: str) -> tuple[ctypes.CDLL | None, str]:
    """Store ``built`` as ``folder/name`` (None: this process's temporary folder) and load it; (library, "") or
    (None, why not)."""
    try:
        folder = _temporary_cache() if folder is None else folder
        reason = _writable(folder)
        if reason is None:
            _store(built, folder / name)
            lib = _load_verified(folder / name)
            return (lib, "") if lib is not None else (None, f"{folder}: the stored library does not load")
    except OSError as exc:
        reason = f"cannot be written ({exc.strerror or exc})"
    return None, f"{folder or 'a temporary folder'} {reason}"


def compile_library(stem: str, functions: Sequence[ca.Function], extra_c: str = "", *,
                    what: str = "generated code") -> ctypes.CDLL | None:
    """Generate C for ``functions`` (one file ``stem.c`` with header ``stem.h``), add ``extra_c`` (it may
    ``#include "stem.h"``), compile and load it; cached by content hash and verified before it is loaded.

    The cache is :func:`cache_dir`; when it cannot be written the library goes to a temporary folder of this
    process, and when that fails too the caller falls back to CasADi evaluation, each with one warning.
    None (with a warning) when no compiler is found or compiling fails."""
    cc = compiler()
    if cc is None:  # the caller says so (or stays quiet where only speed is at stake)
        return None
    with tempfile.TemporaryDirectory() as tmp:
        gen = ca.CodeGenerator(f"{stem}.c", CODEGEN_OPTIONS)
        for f in functions:
            gen.add(f)
        gen.generate(tmp + os.sep)
        source = Path(tmp, f"{stem}.c").read_text()
        header = Path(tmp, f"{stem}.h").read_text()
        key = hashlib.sha256((source + header + extra_c + cc + " ".join(FLAGS) + sys.platform).encode()).hexdigest()[:16]
        name = f"{stem}_{key}.so"
        cached = _load_verified(cache_dir() / name)
        if cached is not None:
            return cached
        srcs = [str(Path(tmp, f"{stem}.c"))]
        if extra_c:
            Path(tmp, "extra.c").write_text(extra_c)
            srcs.append(str(Path(tmp, "extra.c")))
        out = Path(tmp, "lib.so")
        proc = subprocess.run([cc, *FLAGS, "-o", str(out), *srcs], capture_output=True, text=True)
        if proc.returncode != 0:
            warnings.warn(f"compiling {what} failed ({cc}): {proc.stderr.strip()[:500]}; falling back to "
                          "CasADi evaluation (slower)", CodegenWarning, stacklevel=3)
            return None
        lib, reason = _install(out, cache_dir(), name)
        if lib is None:
            lib, reason_tmp = _install(out, None, name)
            if lib is None:
                _warn_once(f"the compile cache {reason}, and {reason_tmp}: {what} falls back to CasADi evaluation "
                           "(slower)")
                return None
            _warn_once(f"the compile cache {reason}; compiled code goes to a temporary folder for this run (set "
                       "TFS_CACHE_DIR to a writable folder to keep it)")
    return lib


class CompiledFunction:
    """A CasADi Function with dense inputs and outputs, called through its generated C code.

    ``f(*args)`` takes one float or array per input (converted to contiguous float64 of the input's size) and
    returns a list of ndarrays, each of the output's dense shape. Not thread-safe (one work buffer).
    """

    def __init__(self, f: ca.Function, lib: ctypes.CDLL) -> None:
        for i in range(f.n_in()):
            if not f.sparsity_in(i).is_dense():
                raise ValueError(f"{f.name()}: input {i} is not dense")
        for i in range(f.n_out()):
            if not f.sparsity_out(i).is_dense():
                raise ValueError(f"{f.name()}: output {i} is not dense; wrap it in casadi.densify")
        self.name = f.name()
        self._fn = getattr(lib, self.name)
        self._fn.restype = ctypes.c_int
        self._fn.argtypes = [ctypes.c_void_p] * 4 + [ctypes.c_int]
        self._lib = lib
        self._n_in = [f.nnz_in(i) for i in range(f.n_in())]
        self._shape_out = [f.size_out(i) for i in range(f.n_out())]
        self._arg = (ctypes.c_void_p * max(1, f.sz_arg()))()
        self._res = (ctypes.c_void_p * max(1, f.sz_res()))()
        self._iw = np.zeros(max(1, f.sz_iw()), dtype=np.int64)
        self._w = np.zeros(max(1, f.sz_w()))

    def __call__(self, *args) -> list[np.ndarray]:
        if len(args) != len(self._n_in):
            raise TypeError(f"{self.name} takes {len(self._n_in)} inputs, got {len(args)}")
        keep = []
        for i, (a, n) in enumerate(zip(args, self._n_in)):
            arr = np.ascontiguousarray(a, dtype=float).reshape(-1)
            if arr.size != n:
                raise ValueError(f"{self.name}: input {i} must have {n} element(s), got {arr.size}")
            keep.append(arr)
            self._arg[i] = arr.ctypes.data
        outs = [np.empty(r * c) for r, c in self._shape_out]
        for i, o in enumerate(outs):
            self._res[i] = o.ctypes.data
        if self._fn(self._arg, self._res, self._iw.ctypes.data, self._w.ctypes.data, 0) != 0:
            raise FloatingPointError(f"{self.name}: the generated code reported an error")
        # CasADi stores dense matrices column-major
        return [o.reshape((c, r)).T for o, (r, c) in zip(outs, self._shape_out)]


def compiled_functions(stem: str, functions: Sequence[ca.Function], *, what: str) -> list | None:
    """``[CompiledFunction, ...]`` for ``functions`` compiled into one library, or None without a compiler."""
    lib = compile_library(stem, functions, what=what)
    if lib is None:
        return None
    return [CompiledFunction(f, lib) for f in functions]
