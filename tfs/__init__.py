"""Trajectory Formation System (TFS) of Ijspeert, Nakanishi & Schaal (2001).

Movements as mixtures of autonomous nonlinear dynamical-system primitives with a point attractor at the goal,
learned from demonstration, replayed as sequences of subgoals, robust to perturbations through the
mu*(theta_R - theta) feedback.

The names below are the package's face: what the README's examples use, importable as ``from tfs import
fit_model``. All but the parameters load on first use, so ``import tfs`` stays light (no CasADi graph, no
robot, no proof).

========================  ==========================================================================
``PAPER``, ``TFSParams``  the paper's parameter set and its type (:mod:`tfs.params`)
``load_recording``        a joint-angle recording from a file (:mod:`tfs.datasets`)
``bundled``               the path of a recording shipped in ``tfs/data``
``fit_model``             learn a movement model from a recording (:mod:`tfs.model`)
``save_model``            write it as versioned JSON; ``load_model`` reads it back
``replay``                integrate a model into a plan (:mod:`tfs.replay`); ``relative_rmse`` scores it
``Planner``               the same plan, period by period, for a control loop
``MovementPrimitive``     one segment of primitives, eqs. (1)-(4) (:mod:`tfs.primitive`)
``trainer``               the Virtual Trainer: references, scores, recognition (:mod:`tfs.trainer`)
========================  ==========================================================================
"""

from __future__ import annotations

import importlib

from .params import CONTROL_RATE_HZ, PAPER, SERVO_GAINS, ParameterError, TFSParams

__version__ = "0.1.0"

#: name -> module that defines it, imported on first access (PEP 562)
_LAZY = {
    "load_recording": "tfs.datasets",
    "bundled": "tfs.datasets",
    "fit_model": "tfs.model",
    "save_model": "tfs.model",
    "load_model": "tfs.model",
    "replay": "tfs.replay",
    "relative_rmse": "tfs.replay",
    "Planner": "tfs.replay",
    "MovementPrimitive": "tfs.primitive",
    "trainer": "tfs.trainer",
}

__all__ = ["CONTROL_RATE_HZ", "PAPER", "SERVO_GAINS", "ParameterError", "TFSParams", "__version__", *_LAZY]


def __getattr__(name: str):
    """Import a name of the package face on first access."""
    if name not in _LAZY:
        raise AttributeError(f"module 'tfs' has no attribute {name!r}")
    module = importlib.import_module(_LAZY[name])
    value = module if module.__name__ == f"tfs.{name}" else getattr(module, name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    """The package face and the module's own names."""
    return sorted(set(globals()) | set(_LAZY))
