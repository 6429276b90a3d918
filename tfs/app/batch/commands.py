"""The batch forms of ``tfs fit``, ``tfs verify`` and ``tfs compare``: many inputs, one output each, a summary.

``tfs fit DIR|GLOB|FILES... -o MODELS/``, ``tfs verify MODELS/ [-o OUT/]`` and ``tfs compare REF.json DIR [-o OUT/]``
run one task per input on a Dask cluster (:mod:`tfs.app.batch.cluster`), write ``OUT/NAME.json`` per input as it
arrives and ``OUT/_batch-COMMAND.csv`` / ``.json`` (what succeeded, what failed and why) at the end, and skip the
outputs that are up to date (:mod:`tfs.app.batch.engine`). Exit status 1 when any input failed (for ``verify``:
or any model has a piece not proved), else 0.
"""

from __future__ import annotations

import sys
from pathlib import Path

from tfs.files import ensure_folder

from .cluster import StepperPlugin, open_runner
from .engine import Task, file_sha256, fingerprint, run_batch
from .inputs import MODEL_SUFFIXES, RECORDING_SUFFIXES, collect_inputs, output_paths

__all__ = ["batch_fit", "batch_verify", "batch_compare", "execute"]


def execute(command: str, tasks: list, job, folder: Path, args, *, plugin=None):
    """Run ``tasks`` as the command's options ask (``--workers``, ``--scheduler``, ``--serial``), print the count.

    Parameters
    ----------
    command : str
        The command's name.
    tasks : list of Task
        The tasks.
    job : callable
        The job function.
    folder : pathlib.Path
        The output folder.
    args : argparse.Namespace
        The parsed options.
    plugin : StepperPlugin, optional
        Run on every worker when it starts.

    Returns
    -------
    BatchResult
    """
    with open_runner(workers=args.workers, scheduler=args.scheduler, serial=args.serial,
                     plugin=plugin if plugin is not None else StepperPlugin()) as runner:
        result = run_batch(tasks, job, runner=runner, folder=folder, command=command)
    print(f"{command}: {len(tasks)} inputs: {result.counts()} in {result.wall_s:.1f} s; summary "
          f"{result.summary_csv}")
    for r in result.rows:
        if r["status"] in ("failed", "not run"):
            said = r["error"] if r["input"] in r["error"] else f"{r['input']}: {r['error']}"
            print(f"  FAILED {said}", file=sys.stderr)
    return result


def _folder(option: str, value, default: Path) -> Path:
    from ..checks import check_output_folder

    folder = Path(value) if value is not None else default
    check_output_folder(option, folder)
    return ensure_folder(folder)


def batch_fit(args) -> int:
    """``tfs fit DIR|GLOB|FILES... -o MODELS/``.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed options of ``tfs fit``.

    Returns
    -------
    int
        The exit status.
    """
    from tfs.params import PAPER

    from .jobs import fit_job, fit_settings

    inputs = collect_inputs(args.recording, RECORDING_SUFFIXES, what="recording")
    folder = _folder("-o", args.output, Path("."))
    settings = fit_settings(args)
    tasks = [Task(str(p), o, fingerprint(file_sha256(p), settings), (str(p), settings), cost=p.stat().st_size)
             for p, o in zip(inputs, output_paths(inputs, folder))]
    result = execute("fit", tasks, fit_job, folder, args, plugin=StepperPlugin((PAPER.n_primitives,)))
    return 1 if result.n_failed or any(r["status"] == "not run" for r in result.rows) else 0


def batch_verify(args) -> int:
    """``tfs verify MODELS/ [-o OUT/]`` (default ``OUT``: ``MODELS/verify/``).

    Parameters
    ----------
    args : argparse.Namespace
        The parsed options of ``tfs verify``.

    Returns
    -------
    int
        The exit status: 1 when a model failed to load or verify, or has a piece not proved in every case.
    """
    from tfs.files import load_json

    from .jobs import verify_job

    inputs = collect_inputs(args.model, MODEL_SUFFIXES, what="model")
    first = Path(args.model[0])
    folder = _folder("-o", args.output, (first if first.is_dir() else first.parent) / "verify")
    params = None if args.params is None else load_json(args.params, what="parameter file")
    settings = {"params": params, "tier1": True}
    tasks = [Task(str(p), o, fingerprint(file_sha256(p), settings), (str(p), params), cost=p.stat().st_size)
             for p, o in zip(inputs, output_paths(inputs, folder))]
    result = execute("verify", tasks, verify_job, folder, args)
    not_proved = [r["input"] for r in result.rows if r["status"] in ("ok", "skipped") and not r.get("all_proved")]
    if not_proved:
        print(f"verify: {len(not_proved)} model(s) with a piece not proved in every case: "
              + ", ".join(not_proved[:5]) + (" ..." if len(not_proved) > 5 else ""))
    return 1 if result.n_failed or not_proved or any(r["status"] == "not run" for r in result.rows) else 0


def batch_compare(args) -> int:
    """``tfs compare REF.json DIR|GLOB|FILES... [-o OUT/]`` (default ``OUT``: ``DIR/compare/``).

    Parameters
    ----------
    args : argparse.Namespace
        The parsed options of ``tfs compare``.

    Returns
    -------
    int
        The exit status.
    """
    import hashlib

    from ..checks import UsageError
    from .jobs import compare_job

    if args.plot is not None or args.joints is not None:
        raise UsageError("--plot and --joints apply to one recording; a batch writes one JSON per recording")
    reference, rest = args.paths[0], args.paths[1:]
    if not reference.is_file():
        raise UsageError(f"REFERENCE {reference}: no such file")
    inputs = collect_inputs(rest, RECORDING_SUFFIXES, what="recording")
    first = Path(rest[0])
    folder = _folder("-o", args.output, (first if first.is_dir() else first.parent) / "compare")
    refs_dir = None if args.references is None else str(args.references)
    ref_hash = hashlib.sha256(file_sha256(reference).encode())
    if refs_dir is not None:
        for p in sorted(Path(refs_dir).glob("*.json")):
            ref_hash.update(f"{p.name}:{file_sha256(p)}".encode())
    settings = {"reference_sha256": ref_hash.hexdigest()}
    tasks = [Task(str(p), o, fingerprint(file_sha256(p), settings), (str(reference), str(p), refs_dir),
                  cost=p.stat().st_size)
             for p, o in zip(inputs, output_paths(inputs, folder))]
    result = execute("compare", tasks, compare_job, folder, args)
    return 1 if result.n_failed or any(r["status"] == "not run" for r in result.rows) else 0
