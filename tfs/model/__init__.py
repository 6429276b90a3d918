"""Multi-joint movement models: a recording as a sequence of segments of TFS mixtures (paper §2.2, §3.4, §4).

* :mod:`tfs.model.values`: :class:`MovementModel`, :class:`Segment`, :class:`Piece`, immutable and validated;
* :mod:`tfs.model.fit`: :func:`fit_model` and its check :func:`fit_problems`, built on
  :mod:`tfs.model.fit_dof` (one DOF), :mod:`tfs.model.fit_piece` (one piece) and
  :mod:`tfs.model.conditioning` (:func:`chain_gain`);
* :mod:`tfs.model.settings`: :class:`FitSettings` and :func:`piece_params`;
* :mod:`tfs.model.io`: model files (:func:`save_model`, :func:`load_model`).

Replay is :mod:`tfs.replay`; how the fit's settings were chosen: docs/measurements/model.md.
"""

from __future__ import annotations

from .conditioning import chain_gain
from .errors import FitError, FitWarning, ModelError
from .fit import find_jumps, fit_model, fit_problems, stretch_velocity
from .io import MODEL_FORMAT, MODEL_VERSION, load_model, model_from_dict, model_to_dict, save_model
from .settings import DEFAULT_FIT, FitSettings, piece_params
from .values import SUM_W_TOL, MovementModel, Piece, Segment, parameter_count

__all__ = [
    "ModelError",
    "FitError",
    "FitWarning",
    "fit_problems",
    "chain_gain",
    "parameter_count",
    "FitSettings",
    "DEFAULT_FIT",
    "Piece",
    "Segment",
    "MovementModel",
    "fit_model",
    "save_model",
    "load_model",
    "model_to_dict",
    "model_from_dict",
    "piece_params",
    "find_jumps",
    "stretch_velocity",
    "MODEL_FORMAT",
    "MODEL_VERSION",
    "SUM_W_TOL",
]
