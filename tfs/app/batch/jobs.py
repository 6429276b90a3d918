"""The job functions of the batch commands, run on the workers: each reads its input by path and returns the
output file's text and its summary row (:mod:`tfs.app.batch.engine`); nothing is written here.

Every job is a pure function of its arguments: the same arguments give the same bytes on any worker.
"""

from __future__ import annotations

import json
import time

__all__ = ["fit_settings", "all_mapped_joints", "blocked_report", "fit_recording", "fit_job", "verify_job",
           "compare_job"]


def fit_settings(args) -> dict:
    """The options of ``tfs fit`` that shape a model, as a dict (recorded in each output's stamp).

    Parameters
    ----------
    args : argparse.Namespace
        The parsed options.

    Returns
    -------
    dict
    """
    joints = None if args.joints is None else [j.strip() for j in args.joints.split(",") if j.strip()]
    out = {"format": args.format, "joints": joints, "unit": args.unit, "rate_hz": args.rate, "force": args.force,
           "proved_pieces": args.proved_pieces}
    if joints == ["all"]:
        out["robot"] = args.robot
    return out


def all_mapped_joints(path: str, settings: dict) -> list[str]:
    """``--joints all``: the recorded joints of ``path`` that a shipped joint map of ``settings["robot"]`` drives.

    Among every column of a UI-PRMD file (Vicon or Kinect) or a UE-ADL file (``all_columns``), the file's joints
    otherwise; how many are left out is said on stderr.

    Parameters
    ----------
    path : str
        The recording.
    settings : dict
        :func:`fit_settings` (``format``, ``rate_hz``, ``unit``, ``robot``).

    Returns
    -------
    list of str
        The joints to fit, in the recording's order.

    Raises
    ------
    CommandError
        When no recorded joint has a map on the robot.
    """
    import sys

    from robots.joint_map import mapped_dofs
    from robots.models import load_robot
    from tfs.datasets import detect_format, load_recording, load_ue_adl, load_ui_prmd

    from ..checks import CommandError

    robot = load_robot(settings["robot"])
    fmt = detect_format(str(path)) if settings["format"] == "auto" else settings["format"]
    if fmt == "ui-prmd":  # every column, named <joint>.<axis> (Vicon or Kinect)
        names = list(load_ui_prmd(path, all_columns=True).joint_names)
    elif fmt == "ue-adl":  # the arm DOFs and the scapula, forearm and wrist columns
        names = list(load_ue_adl(path, all_columns=True).joint_names)
    else:
        names = list(load_recording(path, format=settings["format"], rate_hz=settings["rate_hz"],
                                    unit=settings["unit"]).joint_names)
    keep = list(mapped_dofs(robot, names))
    if not keep:
        raise CommandError(f"--joints all: no joint of RECORDING {path} has a map on robot {robot.name!r} "
                           f"(its joints: {', '.join(names[:8])}{', ...' if len(names) > 8 else ''})")
    print(f"--joints all: {len(keep)} of the {len(names)} recorded joints have a map on robot {robot.name!r}; "
          f"not fitted: {len(names) - len(keep)}", file=sys.stderr)
    return keep


def blocked_report(model) -> dict:
    """The blocked-robot screening of every piece: :func:`proofs.pieces.decide_blocked` with ``prove=False``, the
    refutation ``tfs verify`` runs first (exact, at the scanned holds) without the proofs that follow it: counts,
    each REFUTED piece with its breaking hold, and the pieces left for ``tfs verify`` to decide (OPEN).

    Parameters
    ----------
    model : tfs.model.MovementModel
        The fitted model.

    Returns
    -------
    dict
        ``counts`` (PROVED / REFUTED / OPEN), ``refuted`` (segment, dof, piece, ``hold_rad``), ``open``.
    """
    from proofs.pieces import decide_blocked, model_piece_systems

    counts = {"PROVED": 0, "REFUTED": 0, "OPEN": 0}
    refuted, undecided = [], []
    for k, name, j, sys_ in model_piece_systems(model):
        try:
            verdict, _, witness = decide_blocked(sys_, prove=False)
            verdict = verdict.value
        except Exception:  # noqa: BLE001 - a tool failure is OPEN
            verdict, witness = "OPEN", None
        counts[verdict] = counts.get(verdict, 0) + 1
        row = {"verdict": verdict, "segment": k, "dof": name, "piece": j}
        if verdict == "REFUTED":
            refuted.append({**row, "hold_rad": float(witness["hold_rad"])})
        elif verdict == "OPEN":
            undecided.append(row)
    return {"counts": counts, "refuted": refuted, "open": undecided}


def fit_recording(path: str, settings: dict):
    """Load a recording and fit its model as ``tfs fit`` does.

    Parameters
    ----------
    path : str
        The recording.
    settings : dict
        :func:`fit_settings`.

    Returns
    -------
    tuple
        ``(model, relative_rmse)``: the :class:`tfs.model.MovementModel` and its replay's RMSE / range of motion
        per DOF.
    """
    from dataclasses import replace

    from tfs.datasets import load_recording
    from tfs.model import DEFAULT_FIT, fit_model
    from tfs.replay import relative_rmse, replay

    from ..checks import blame

    joints = settings["joints"]
    if joints == ["all"]:
        joints = all_mapped_joints(path, settings)
    rec = load_recording(path, format=settings["format"], rate_hz=settings["rate_hz"], unit=settings["unit"],
                         joints=joints)
    with blame("RECORDING", path):
        kw = {"settings": replace(DEFAULT_FIT, proved_pieces=True)} if settings["proved_pieces"] else {}
        model = fit_model(rec, source=str(path), force=settings["force"], **kw)
        err = relative_rmse(rec.angles_rad, replay(model).theta)
    model = replace(model, provenance={**model.provenance, "blocked_robot": blocked_report(model)})
    return model, err


def _finite(x) -> float | None:
    x = float(x)
    return x if x == x and abs(x) != float("inf") else None


def fit_job(path: str, settings: dict):
    """Fit one recording: the model file's text and its row.

    Parameters
    ----------
    path : str
        The recording.
    settings : dict
        :func:`fit_settings`.

    Returns
    -------
    tuple of (str, dict)
        The model as ``tfs fit`` writes it; segments, pieces, DOFs, duration, the worst replay error, the wall and
        CPU time of the task [s].
    """
    from tfs.model import model_to_dict

    t0, c0 = time.perf_counter(), time.process_time()
    model, err = fit_recording(path, settings)
    text = json.dumps(model_to_dict(model), indent=1, allow_nan=False) + "\n"
    moving = [float(e) for e in err if e == e]
    return text, {"segments": len(model.segments), "pieces": sum(len(d) for s in model.segments for d in s.pieces),
                  "dofs": model.n_dofs, "duration_s": round(model.duration_s, 6),
                  "worst_replay_rmse_pct": _finite(100 * max(moving)) if moving else None,
                  "task_s": round(time.perf_counter() - t0, 4), "task_cpu_s": round(time.process_time() - c0, 4)}


def verify_job(path: str, params_dict: dict | None):
    """Verify one model piece by piece (``tfs verify MODEL.json --json``): the certificates' text and its row.

    Parameters
    ----------
    path : str
        The model file.
    params_dict : dict or None
        TFS parameters (None: the paper's).

    Returns
    -------
    tuple of (str, dict)
        The JSON of the certificates and the coverage; pieces, how many were proved in every case, the time.
    """
    from proofs.coverage import certificate_coverage
    from proofs.tier1 import tier1_obligations
    from proofs.tier2 import verify_model
    from tfs.model import load_model

    t0 = time.perf_counter()
    model = load_model(path)
    tier1 = {c.obligation_id: c for c in (ob.check() for ob in tier1_obligations(model.params))}
    certs = verify_model(model, tier1=tier1)
    coverage = certificate_coverage([p.params for s in model.segments for dof in s.pieces for p in dof], tier1)
    text = json.dumps({"pieces": [c.to_dict() for c in certs], "paper_certificate_coverage": coverage}, indent=1) + "\n"
    by_piece: dict = {}
    for c in certs:
        if c.obligation_id.startswith("piece["):
            where = c.obligation_id.rsplit(".", 1)[0]
            by_piece[where] = by_piece.get(where, True) and c.verdict.value == "PROVED"
    return text, {"pieces": len(by_piece), "proved_pieces": sum(by_piece.values()),
                  "all_proved": all(c.verdict.value == "PROVED" for c in certs),
                  "task_s": round(time.perf_counter() - t0, 4)}


def compare_job(reference_path: str, path: str, references_dir: str | None):
    """Score one recording against a reference (``tfs compare REF.json REC --json``): the result's text, its row.

    Parameters
    ----------
    reference_path : str
        The reference (or model) file.
    path : str
        The recording.
    references_dir : str or None
        The folder of references that names the exercise when it is another (``--references``).

    Returns
    -------
    tuple of (str, dict)
        The comparison as JSON; the score, the method, the deviation count, the time.
    """
    from tfs import trainer as T
    from tfs.datasets import load_recording_for

    from ..checks import blame

    t0 = time.perf_counter()
    ref = T.load_reference(reference_path)
    rec = load_recording_for(path, ref.joint_names)
    refs = T.load_references(references_dir) if references_dir is not None else ()
    with blame("RECORDING", path):
        result = T.compare(ref, rec, references=refs)
    text = json.dumps(result.to_dict(), indent=1, allow_nan=False) + "\n"
    return text, {"score": _finite(result.score), "method": result.method, "deviation": _finite(result.deviation),
                  "deviations": len(result.deviations), "task_s": round(time.perf_counter() - t0, 4)}
