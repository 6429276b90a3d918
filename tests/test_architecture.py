"""The architecture, checked from the source tree: the import contract between the layers, and module sizes.

Layers (by path):

- core:   ``tfs/`` except ``tfs/app/``  (the maths: primitives, models, fit, replay, datasets, trainer)
- robots: ``robots/``                   (the humanoid: Pinocchio models, computed-torque control)
- proofs: ``proofs/``                   (exact stability proofs and certificates)
- app:    ``tfs/app/``                  (composition: command line, demo, report, plots of robots and proofs)

Rules (every ``import`` / ``from ... import`` anywhere in a module, function bodies included, and every
``importlib.import_module("...")`` / ``__import__("...")`` with a literal name):

1. the core imports none of robots, proofs, tfs.app;
2. robots imports neither proofs nor tfs.app;
3. proofs imports neither robots nor tfs.app;
4. nothing outside the app layer imports it (tests excluded; bench/ is checked too);
5. no private import across layers: no ``from x import _name`` (nor a private module ``x._y``) where x is in
   another layer than the importing module;
6. ``import tfs`` (in a fresh interpreter) loads no robots, proofs or tfs.app module;
7. no module of tfs/, robots/, proofs/ is over MAX_MODULE_LINES lines;
8. every name of the package face (``tfs.__all__``) resolves, to a core object.
"""

from __future__ import annotations

import ast
import json
import os
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

from tests.support import PROJECT_ROOT

MAX_MODULE_LINES = 450

APP = ("tfs.app",)  # the composition layer
FORBIDDEN = {  # layer -> module prefixes it may not import
    "core": ("robots", "proofs") + APP,
    "robots": ("proofs",) + APP,
    "proofs": ("robots",) + APP,
}
PACKAGES = ("tfs", "robots", "proofs")  # the installed packages (rules 1-5, 7)
ALSO_CHECKED_FOR_APP_IMPORTS = ("bench",)  # rule 4 only


def _within(module: str, prefix: str) -> bool:
    return module == prefix or module.startswith(prefix + ".")


def layer_of(module: str) -> str | None:
    """The layer of a dotted module name (None: outside the layers, e.g. numpy, bench)."""
    if any(_within(module, a) for a in APP):
        return "app"
    for top, layer in (("tfs", "core"), ("robots", "robots"), ("proofs", "proofs")):
        if _within(module, top):
            return layer
    return None


@dataclass(frozen=True)
class Import:
    """One import statement: the importing module, its line, the module imported and the names taken from it."""

    source: str
    path: str
    line: int
    target: str
    names: tuple[str, ...] = ()

    def __str__(self) -> str:
        what = f"from {self.target} import {', '.join(self.names)}" if self.names else f"import {self.target}"
        return f"{self.path}:{self.line}: {what}"


def module_name(path: Path) -> str:
    rel = path.relative_to(PROJECT_ROOT).with_suffix("")
    parts = rel.parts[:-1] if rel.name == "__init__" else rel.parts
    return ".".join(parts)


def source_files(*tops: str) -> list[Path]:
    return sorted(p for top in tops if (PROJECT_ROOT / top).is_dir() for p in (PROJECT_ROOT / top).rglob("*.py"))


def imports_of(path: Path) -> list[Import]:
    """Every import of a file, absolute names resolved (relative imports against the file's package)."""
    name = module_name(path)
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    rel = str(path.relative_to(PROJECT_ROOT))
    out = []
    for node in ast.walk(ast.parse(path.read_text(), filename=rel)):
        if isinstance(node, ast.Import):
            out += [Import(name, rel, node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[:len(base) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module
            names = tuple(a.name for a in node.names)
            out.append(Import(name, rel, node.lineno, target, names))
            if node.module is None:  # from . import x: x may be a submodule
                out += [Import(name, rel, node.lineno, f"{target}.{n}") for n in names]
        elif (isinstance(node, ast.Call) and node.args and isinstance(node.args[0], ast.Constant)
              and isinstance(node.args[0].value, str)
              and ((isinstance(node.func, ast.Attribute) and node.func.attr == "import_module")
                   or (isinstance(node.func, ast.Name) and node.func.id in ("__import__", "import_module")))):
            out.append(Import(name, rel, node.lineno, node.args[0].value))
    return out


ALL_IMPORTS = [imp for p in source_files(*PACKAGES) for imp in imports_of(p)]


def _private(name: str) -> bool:
    return name.startswith("_") and not (name.startswith("__") and name.endswith("__"))


def test_the_layers_are_found():
    layers = {layer_of(module_name(p)) for p in source_files(*PACKAGES)}
    assert {"core", "robots", "proofs"} <= layers
    assert len(ALL_IMPORTS) > 100


@pytest.mark.parametrize("layer", sorted(FORBIDDEN))
def test_layer_imports_only_what_it_may(layer):
    """Rules 1-3."""
    bad = [str(i) for i in ALL_IMPORTS if layer_of(i.source) == layer
           and any(_within(i.target, f) for f in FORBIDDEN[layer])]
    assert not bad, f"{layer} imports {', '.join(FORBIDDEN[layer])}:\n" + "\n".join(bad)


def test_nothing_outside_the_composition_layer_imports_it():
    """Rule 4."""
    imports = ALL_IMPORTS + [i for p in source_files(*ALSO_CHECKED_FOR_APP_IMPORTS) for i in imports_of(p)]
    bad = [str(i) for i in imports if layer_of(i.source) != "app" and any(_within(i.target, a) for a in APP)]
    assert not bad, f"imports of the app layer ({', '.join(APP)}) from outside it:\n" + "\n".join(bad)


def test_no_private_import_across_layers():
    """Rule 5."""
    bad = []
    for i in ALL_IMPORTS:
        src, dst = layer_of(i.source), layer_of(i.target)
        if dst is None or src == dst:
            continue
        if any(_private(part) for part in i.target.split(".")) or any(_private(n) for n in i.names):
            bad.append(f"{i}  ({src} -> {dst})")
    assert not bad, "private names imported across layers:\n" + "\n".join(bad)


LOADED_OUTSIDE_CORE = ("sorted(m for m in sys.modules if m.split('.')[0] in ('robots', 'proofs') "
                       "or m == 'tfs.app' or m.startswith('tfs.app.'))")


def _fresh_python_json(code: str):
    """Run ``code`` in a fresh interpreter on the project and decode the JSON its last output line holds."""
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(PROJECT_ROOT), os.environ.get("PYTHONPATH", "")]))
    run = subprocess.run([sys.executable, "-c", code], cwd=PROJECT_ROOT, env=env, capture_output=True, text=True,
                         timeout=300)
    assert run.returncode == 0, run.stderr
    return json.loads(run.stdout.strip().splitlines()[-1])


def test_import_tfs_loads_no_robot_proof_or_app_module():
    """Rule 6, in a fresh interpreter (the static rules cannot see what a package's __init__ pulls in)."""
    loaded = _fresh_python_json(f"import json, sys, tfs; print(json.dumps({LOADED_OUTSIDE_CORE}))")
    assert loaded == [], f"import tfs loads {loaded}"


def module_sizes() -> list[tuple[int, str]]:
    return sorted(((len(p.read_text().splitlines()), str(p.relative_to(PROJECT_ROOT)))
                   for p in source_files(*PACKAGES)), reverse=True)


def test_no_module_is_over_the_size_limit():
    """Rule 7; prints the largest modules (pytest -s, or -rA)."""
    sizes = module_sizes()
    print("largest modules:", ", ".join(f"{path} {n}" for n, path in sizes[:5]))
    over = [f"{path}: {n} lines" for n, path in sizes if n > MAX_MODULE_LINES]
    assert not over, f"modules over {MAX_MODULE_LINES} lines:\n" + "\n".join(over)


def test_the_package_face_resolves_to_core_objects():
    """Rule 8: every name of ``tfs.__all__`` is there, defined in the core, and loading them all loads no
    robot, proof or app module (fresh interpreter)."""
    where, loaded = _fresh_python_json(
        "import json, sys, tfs\n"
        "where = {n: getattr(getattr(tfs, n), '__module__', getattr(getattr(tfs, n), '__name__', 'tfs')) "
        "for n in tfs.__all__ if n != '__version__'}\n"
        f"print(json.dumps([where, {LOADED_OUTSIDE_CORE}]))")
    assert {n: layer_of(m) for n, m in where.items() if layer_of(m) != "core"} == {}
    assert loaded == []
