"""Reference files: the JSON object of a :class:`~tfs.trainer.reference.Reference`, and reading references back.

A reference file is ``{"format": "tfs-trainer-reference", "version": 2, ...}`` with the means, spreads, learned
direction and settings; :func:`load_reference` also accepts a ``tfs fit`` model file, which becomes a
one-demonstration reference of its replayed plan.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

from ..files import atomic_write, load_json
from ..model import model_from_dict
from ..params import PAPER
from ..recording import Recording
from ..replay import replay
from .recognition import RECOGNITION_GROUPS
from .reference import Reference, make_reference
from .settings import DEFAULT_TRAINER, TrainerError, TrainerSettings

__all__ = ["REFERENCE_FORMAT", "REFERENCE_VERSION", "reference_to_dict", "reference_from_dict", "save_reference",
           "reference_from_model", "load_reference", "load_references"]

REFERENCE_FORMAT = "tfs-trainer-reference"
"""The ``format`` field of a reference file."""

REFERENCE_VERSION = 2
"""The ``version`` of reference file this tfs writes and reads."""


def reference_to_dict(ref: Reference) -> dict:
    """The JSON object of a reference.

    Parameters
    ----------
    ref : Reference

    Returns
    -------
    dict
        Plain lists and numbers (``json.dumps`` with ``allow_nan=False`` accepts it).
    """
    return {"format": REFERENCE_FORMAT, "version": REFERENCE_VERSION, "name": ref.name,
            "joint_names": list(ref.joint_names), "n_segments": ref.n_segments,
            "mean": {g: v.tolist() for g, v in ref.mean.items()},
            "spread": {g: v.tolist() for g, v in ref.spread.items()},
            "cyclic": ref.cyclic,
            "trajectory": ref.trajectory.tolist(),
            "direction": None if ref.direction is None else ref.direction.tolist(), "s_half": ref.s_half,
            "n_demos": ref.n_demos, "n_incorrect": ref.n_incorrect, "settings": ref.settings.to_dict(),
            "probability": None if ref.probability is None else [float(v) for v in ref.probability],
            "accept": None if ref.accept is None else {g: float(v) for g, v in ref.accept.items()},
            "provenance": ref.provenance}


def reference_from_dict(data: dict, *, where: str = "reference") -> Reference:
    """Validate and build a reference from its JSON object.

    Parameters
    ----------
    data : dict
        The object :func:`reference_to_dict` wrote.
    where : str
        Names the file in error messages.

    Returns
    -------
    Reference

    Raises
    ------
    TrainerError
        Not a reference, another version, or sizes and values that do not fit together.
    """
    if not isinstance(data, dict) or data.get("format") != REFERENCE_FORMAT:
        raise TrainerError(f"{where}: not a trainer reference (format {data.get('format') if isinstance(data, dict) else None!r}, "
                           f"expected {REFERENCE_FORMAT!r})")
    if data.get("version") != REFERENCE_VERSION:
        old = " (an older tfs wrote it; rebuild it with tfs compare --make-reference)" \
            if isinstance(data.get("version"), int) and data["version"] < REFERENCE_VERSION else ""
        raise TrainerError(f"{where}: unknown reference version {data.get('version')!r}{old}; this tfs reads "
                           f"{REFERENCE_VERSION}")
    try:
        settings = TrainerSettings.from_dict(data["settings"])
        names = tuple(data["joint_names"])
        K = int(data["n_segments"])
        D = len(names)
        N = PAPER.n_primitives
        sizes = {"shape": K * D * N, "amplitude": K * D, "start": D, "timing": K}
        n_design = sum(sizes.values()) + 2 * K * D  # _design: the z-scores, |z| of the goals, RMS z of the shape
        sizes["heading"] = K * D  # recognition only
        mean, spread = {}, {}
        for g in sizes:
            mean[g] = np.asarray(data["mean"][g], dtype=float)
            spread[g] = np.asarray(data["spread"][g], dtype=float)
            if mean[g].shape != (sizes[g],) or spread[g].shape != (sizes[g],):
                raise TrainerError(f"{where}: {g} must have {sizes[g]} values")
            if not (np.all(np.isfinite(mean[g])) and np.all(spread[g] > 0)):
                raise TrainerError(f"{where}: {g} holds non-finite means or non-positive spreads")
        direction = data.get("direction")
        if direction is not None:
            direction = np.asarray(direction, dtype=float)
            if direction.shape != (n_design,):
                raise TrainerError(f"{where}: direction must have {n_design} values")
            if not (isinstance(data.get("s_half"), (int, float)) and data["s_half"] > 0):
                raise TrainerError(f"{where}: a direction needs s_half > 0")
        probability = data.get("probability")
        if probability is not None:
            probability = tuple(float(v) for v in probability)
            if len(probability) != 2 or not all(np.isfinite(probability)):
                raise TrainerError(f"{where}: probability must be two finite numbers (slope, intercept)")
        accept = data.get("accept")
        if accept is not None:
            if not isinstance(accept, dict) or not accept or not all(
                    isinstance(k, str) and set(k.split("+")) <= set(RECOGNITION_GROUPS) for k in accept) or not all(
                    isinstance(v, (int, float)) and np.isfinite(v) and v > 0 for v in accept.values()):
                raise TrainerError(f"{where}: accept must map groups of {', '.join(RECOGNITION_GROUPS)} (or several "
                                   "joined by '+') to positive numbers, or be null")
            accept = {str(g): float(v) for g, v in accept.items()}
        return Reference(name=str(data["name"]), joint_names=names, n_segments=K, mean=mean, spread=spread,
                         trajectory=np.asarray(data["trajectory"], dtype=float), direction=direction,
                         s_half=data.get("s_half"), n_demos=int(data["n_demos"]),
                         n_incorrect=int(data.get("n_incorrect", 0)), settings=settings,
                         cyclic=bool(data.get("cyclic", False)), probability=probability,
                         accept=accept,
                         provenance=dict(data.get("provenance", {})))
    except (KeyError, TypeError) as exc:
        raise TrainerError(f"{where}: malformed reference ({exc!r})") from None


def save_reference(ref: Reference, path: str | os.PathLike) -> Path:
    """Write ``ref`` as JSON (atomically).

    Parameters
    ----------
    ref : Reference
    path : str or os.PathLike
        The file to write.

    Returns
    -------
    pathlib.Path
        The written file.
    """
    return atomic_write(path, json.dumps(reference_to_dict(ref), allow_nan=False) + "\n")


def reference_from_model(model, *, name: str | None = None, settings: TrainerSettings = DEFAULT_TRAINER) -> Reference:
    """A one-demonstration reference from a fitted :class:`tfs.model.MovementModel` (its replayed plan).

    Parameters
    ----------
    model : tfs.model.MovementModel
    name : str, optional
        The exercise's name (default the model's source file name).
    settings : TrainerSettings
        The representation.

    Returns
    -------
    Reference
        With the model's segment count.
    """
    plan = replay(model)
    rec = Recording(time_s=plan.time_s, joint_names=tuple(model.joint_names), angles_rad=plan.theta,
                    source=str(model.provenance.get("source", "<model>")))
    K = len(model.segments)
    return make_reference([rec], name=name or Path(str(model.provenance.get("source", "model"))).name,
                          n_segments=K, settings=settings)


def load_reference(path: str | os.PathLike) -> Reference:
    """Read a reference file, or a ``tfs fit`` model file (turned into a one-demonstration reference).

    Parameters
    ----------
    path : str or os.PathLike

    Returns
    -------
    Reference

    Raises
    ------
    TrainerError
        Missing, unreadable or malformed file, or a model whose replay fails.
    """
    p = str(path)
    try:
        data = load_json(p, what="reference file")
    except FileNotFoundError:
        raise TrainerError(f"{p}: reference file not found") from None
    except ValueError as exc:
        raise TrainerError(str(exc)) from None
    if isinstance(data, dict) and data.get("format") == "tfs-movement-model":
        model = model_from_dict(data, where=p)
        try:
            return reference_from_model(model, name=Path(p).stem)
        except (ValueError, RuntimeError) as exc:  # its replay failed: the message names the model file
            raise TrainerError(f"{p}: {exc}") from None
    return reference_from_dict(data, where=p)


def load_references(directory: str | os.PathLike) -> list[Reference]:
    """Every ``*.json`` reference (or model) in ``directory``, sorted by file name.

    Parameters
    ----------
    directory : str or os.PathLike

    Returns
    -------
    list of Reference

    Raises
    ------
    TrainerError
        Not a directory, no ``*.json`` in it, or a file :func:`load_reference` refuses.
    """
    d = Path(directory)
    if not d.is_dir():
        raise TrainerError(f"{d}: not a directory of references")
    refs = [load_reference(p) for p in sorted(d.glob("*.json"))]
    if not refs:
        raise TrainerError(f"{d}: no *.json references; build them with `tfs compare --make-reference`")
    return refs
