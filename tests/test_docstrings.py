"""Docstrings of the public API, read from the source (no import): numpydoc that Sphinx can render.

Public API: the functions and classes of every module of tfs/, robots/, proofs/
whose names do not start with ``_`` (private modules ``_x.py`` excluded), and the methods and properties of those
classes whose names do not start with ``_``.

Rules, for each of them:

1. it has a docstring;
2. ``numpydoc.docscrape.NumpyDocString`` parses the docstring without warnings or errors (unknown or repeated
   sections, bad underlines);
3. every name in its Parameters section is a parameter of the signature (for a class: of ``__init__``, or one of
   its annotated fields when it has no ``__init__``, as dataclasses and NamedTuples);
4. no ad-hoc one-line parameter lists (``G : float — goal [rad]; w : (N,) weights``): a parameter is
   ``name : type`` on its own line, the description indented below.
"""

from __future__ import annotations

import ast
import re
import warnings
from pathlib import Path

import pytest

from tests.support import PROJECT_ROOT

numpydoc_docscrape = pytest.importorskip("numpydoc.docscrape", reason="numpydoc is in the test extra")

PACKAGES = ("tfs", "robots", "proofs")
AD_HOC = re.compile(r"\b\w+ : [^\n]*\s—\s")


def _modules() -> list[Path]:
    files = []
    for top in PACKAGES:
        for p in sorted((PROJECT_ROOT / top).rglob("*.py")) if (PROJECT_ROOT / top).is_dir() else []:
            if p.name == "__main__.py" or (p.name.startswith("_") and p.name != "__init__.py"):
                continue
            if any(part.startswith("_") and part != "__init__.py" for part in p.relative_to(PROJECT_ROOT).parts):
                continue
            files.append(p)
    return files


MODULES = _modules()


def _public(name: str) -> bool:
    return not name.startswith("_")


def _is_accessor(fn: ast.FunctionDef) -> bool:
    """A property's setter or deleter (documented by the property)."""
    return any(isinstance(d, ast.Attribute) and d.attr in ("setter", "deleter") for d in fn.decorator_list)


def _parameters(fn: ast.FunctionDef, *, method: bool) -> set[str]:
    a = fn.args
    names = [x.arg for x in a.posonlyargs + a.args + a.kwonlyargs]
    static = any(isinstance(d, ast.Name) and d.id == "staticmethod" for d in fn.decorator_list)
    if method and not static and names:
        names = names[1:]  # self / cls
    names += [x.arg for x in (a.vararg, a.kwarg) if x is not None]
    return set(names)


def _class_parameters(cls: ast.ClassDef) -> set[str] | None:
    """Names a class's Parameters may document: ``__init__``'s, else its annotated fields; None: unknown."""
    for node in cls.body:
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and node.name in ("__init__", "__new__"):
            return _parameters(node, method=True)
    fields = {n.target.id for n in cls.body if isinstance(n, ast.AnnAssign) and isinstance(n.target, ast.Name)}
    return fields or None


def public_api(path: Path):
    """(qualified name, line, docstring or None, allowed parameter names or None) of the module's public API."""
    tree = ast.parse(path.read_text())
    for node in tree.body:
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and _public(node.name):
            yield node.name, node.lineno, ast.get_docstring(node), _parameters(node, method=False)
        elif isinstance(node, ast.ClassDef) and _public(node.name):
            yield node.name, node.lineno, ast.get_docstring(node), _class_parameters(node)
            for sub in node.body:
                if (isinstance(sub, (ast.FunctionDef, ast.AsyncFunctionDef)) and _public(sub.name)
                        and not _is_accessor(sub)):
                    yield f"{node.name}.{sub.name}", sub.lineno, ast.get_docstring(sub), _parameters(sub, method=True)


def violations(path: Path) -> list[str]:
    rel = path.relative_to(PROJECT_ROOT)
    out = []
    for name, line, doc, allowed in public_api(path):
        where = f"{rel}:{line} {name}"
        if not doc:
            out.append(f"{where}: no docstring")
            continue
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            try:
                parsed = numpydoc_docscrape.NumpyDocString(doc)
            except Exception as exc:  # noqa: BLE001 - numpydoc raises ValueError and others on malformed text
                out.append(f"{where}: numpydoc cannot parse it: {str(exc).splitlines()[0]}")
                continue
        out += [f"{where}: numpydoc: {w.message}" for w in caught]
        if allowed is not None:
            documented = {n.strip().lstrip("*") for p in parsed["Parameters"] for n in p.name.split(",")}
            unknown = sorted(n for n in documented - allowed if n)
            if unknown:
                out.append(f"{where}: Parameters names {unknown} not in the signature {sorted(allowed)}")
        if AD_HOC.search(doc):
            out.append(f"{where}: ad-hoc one-line parameter list: {AD_HOC.search(doc).group(0).strip()!r}")
    return out


def test_the_public_api_is_found():
    assert len(MODULES) > 20
    assert sum(1 for p in MODULES for _ in public_api(p)) > 100


@pytest.mark.parametrize("path", MODULES, ids=lambda p: str(p.relative_to(PROJECT_ROOT)))
def test_public_docstrings_are_numpydoc(path):
    found = violations(path)
    assert not found, f"{len(found)} docstring problems:\n" + "\n".join(found)
