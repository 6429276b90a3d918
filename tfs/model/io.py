"""Model files: JSON, ``{"format": "tfs-movement-model", "version": 2}``, never pickled.

A file holds the parameters, the fit settings, the segments and the provenance (source path, its sha256,
software version). Floats are written as their shortest round-trip repr, so loading gives identical numbers;
every field is validated on load, and an invalid file raises :class:`ModelError` naming the file and the field.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

from .. import __version__
from ..files import atomic_write, load_json
from ..params import ParameterError, TFSParams
from .errors import ModelError
from .settings import FitSettings
from .values import MovementModel, Piece, Segment

__all__ = ["model_to_dict", "model_from_dict", "save_model", "load_model", "MODEL_FORMAT", "MODEL_VERSION"]

MODEL_FORMAT = "tfs-movement-model"
MODEL_VERSION = 2


def model_to_dict(model: MovementModel) -> dict:
    """The JSON object of a model.

    Parameters
    ----------
    model : MovementModel
        The model.

    Returns
    -------
    dict
        Format, version, joint names, rate, start state, parameters, fit settings, provenance and segments, in
        JSON types (:func:`model_from_dict` reads it back).
    """

    def piece(p: Piece) -> dict:
        return {"t_start_s": p.t_start_s, "duration_s": p.duration_s, "goal": p.goal,
                "weights": p.weights.tolist(), "params": p.params.to_dict()}

    return {
        "format": MODEL_FORMAT,
        "version": MODEL_VERSION,
        "joint_names": list(model.joint_names),
        "rate_hz": model.rate_hz,
        "start": model.start.tolist(),
        "start_velocity": model.start_velocity.tolist(),
        "params": model.params.to_dict(),
        "fit": model.fit.to_dict(),
        "provenance": dict(model.provenance),
        "segments": [
            {"t_start_s": s.t_start_s, "duration_s": s.duration_s, "start": s.start.tolist(), "goal": s.goal.tolist(),
             "pieces": [[piece(p) for p in dof] for dof in s.pieces]}
            for s in model.segments
        ],
    }


def _get(obj: dict, key: str, where: str, kind=None):
    if not isinstance(obj, dict):
        raise ModelError(f"{where} must be a JSON object, got {type(obj).__name__}")
    if key not in obj:
        raise ModelError(f"{where}: missing field {key!r}")
    value = obj[key]
    if kind is not None and not isinstance(value, kind):
        raise ModelError(f"{where}.{key} must be {getattr(kind, '__name__', kind)}, got {type(value).__name__}")
    return value


def _known(obj: dict, keys: set, where: str) -> None:
    unknown = sorted(set(obj) - keys)
    if unknown:
        raise ModelError(f"{where}: unknown field(s) {unknown}")


def model_from_dict(data: dict, *, where: str = "model") -> MovementModel:
    """Validate and build a model from its JSON object.

    Parameters
    ----------
    data : dict
        The object :func:`model_to_dict` writes.
    where : str
        What it is (a file name), for the messages.

    Returns
    -------
    MovementModel

    Raises
    ------
    ModelError
        Naming ``where`` and the bad field.
    """
    fmt = _get(data, "format", where)
    if fmt != MODEL_FORMAT:
        raise ModelError(f"{where}: format is {fmt!r}, expected {MODEL_FORMAT!r} (not a TFS movement model)")
    version = _get(data, "version", where)
    if version != MODEL_VERSION or isinstance(version, bool):
        raise ModelError(f"{where}: unknown model version {version!r}; this is tfs {__version__}, which reads "
                         f"version {MODEL_VERSION}; upgrade tfs or refit the model")
    _known(data, {"format", "version", "joint_names", "rate_hz", "start", "start_velocity", "params", "fit",
                  "provenance", "segments"}, where)
    try:
        params = TFSParams.from_dict(_get(data, "params", where, dict))
        fit = FitSettings.from_dict(_get(data, "fit", where, dict))
        segs = []
        for k, s in enumerate(_get(data, "segments", where, list)):
            sw = f"{where}.segments[{k}]"
            _known(s, {"t_start_s", "duration_s", "start", "goal", "pieces"}, sw)
            dofs = []
            for d, dof in enumerate(_get(s, "pieces", sw, list)):
                if not isinstance(dof, list):
                    raise ModelError(f"{sw}.pieces[{d}] must be a list of pieces")
                plist = []
                for j, p in enumerate(dof):
                    pw = f"{sw}.pieces[{d}][{j}]"
                    _known(p, {"t_start_s", "duration_s", "goal", "weights", "params"}, pw)
                    try:
                        plist.append(Piece(t_start_s=_get(p, "t_start_s", pw), duration_s=_get(p, "duration_s", pw),
                                           goal=_get(p, "goal", pw), weights=_get(p, "weights", pw, list),
                                           params=TFSParams.from_dict(_get(p, "params", pw, dict))))
                    except (ModelError, ParameterError, TypeError) as exc:
                        raise ModelError(f"{pw}: {exc}") from None
                dofs.append(tuple(plist))
            try:
                segs.append(Segment(t_start_s=_get(s, "t_start_s", sw), duration_s=_get(s, "duration_s", sw),
                                    start=_get(s, "start", sw, list), goal=_get(s, "goal", sw, list),
                                    pieces=tuple(dofs)))
            except (ModelError, TypeError, ValueError) as exc:
                raise ModelError(f"{sw}: {exc}") from None
        return MovementModel(joint_names=tuple(_get(data, "joint_names", where, list)),
                             rate_hz=_get(data, "rate_hz", where), start=_get(data, "start", where, list),
                             start_velocity=_get(data, "start_velocity", where, list), segments=tuple(segs),
                             params=params, fit=fit, provenance=_get(data, "provenance", where, dict))
    except (ParameterError, ModelError, TypeError, ValueError) as exc:  # every message names the file
        raise (exc if str(exc).startswith(where) else ModelError(f"{where}: {exc}")) from None


def save_model(model: MovementModel, path: str | os.PathLike) -> Path:
    """Write ``model`` as JSON, atomically (floats as shortest round-trip repr: load gives identical numbers).

    Parameters
    ----------
    model : MovementModel
        The model.
    path : str or os.PathLike
        The file to write.

    Returns
    -------
    pathlib.Path
        The file written.
    """
    if not isinstance(model, MovementModel):
        raise ModelError(f"save_model needs a MovementModel, got {type(model).__name__}")
    return atomic_write(path, json.dumps(model_to_dict(model), indent=1, allow_nan=False) + "\n")


def load_model(path: str | os.PathLike) -> MovementModel:
    """Read and validate a model file written by :func:`save_model`.

    Parameters
    ----------
    path : str or os.PathLike
        The model file.

    Returns
    -------
    MovementModel

    Raises
    ------
    ModelError
        With the file and the reason (missing, not JSON, not a model, an invalid field).
    """
    p = str(path)
    try:
        data = load_json(p, what="model file")
    except FileNotFoundError:
        raise ModelError(f"{p}: model file not found") from None
    except ValueError as exc:
        raise ModelError(str(exc)) from None
    return model_from_dict(data, where=p)
