"""The batch engine: one task per input, results written as they arrive, up-to-date outputs skipped.

A :class:`Task` names its input, its output and its *fingerprint*: the SHA-256 of the input's bytes, the
settings that shape the output and the software version. When a task's output is written (atomically, by the
client: :func:`tfs.files.atomic_write`), a *stamp* is written beside it (``.NAME.stamp``, also atomically, after
the output) holding the fingerprint, the SHA-256 of the output and the task's summary row. A re-run skips a task
whose stamp matches its fingerprint and whose output still has the recorded hash, and redoes every other one:
a batch interrupted at any point resumes where it stopped (an output written without its stamp is redone).

A job function runs on a worker (or in the loop of :class:`tfs.app.batch.cluster.SerialRunner`) and returns
``(text, row)``: the output file's content and the summary fields; any exception is the task's failure, caught
on the worker (:func:`guarded`) and reported in the summary in one line. A bad input never stops the batch.
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import os
import sys
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from tfs.files import atomic_write, refuse_overwriting

__all__ = ["Task", "BatchResult", "fingerprint", "file_sha256", "guarded", "run_batch", "stamp_path", "csv_text",
           "write_summary", "up_to_date", "SUMMARY_PREFIX"]

SUMMARY_PREFIX = "_batch-"
"""Summary tables are ``OUT/_batch-COMMAND.csv`` and ``.json``: the leading ``_`` keeps them out of the inputs
that a later batch collects from the folder."""


def file_sha256(path: str | os.PathLike[str]) -> str:
    """The SHA-256 of a file's bytes, as hex.

    Parameters
    ----------
    path : str or os.PathLike
        The file.

    Returns
    -------
    str
        64 hex digits.
    """
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        while chunk := fh.read(1 << 20):
            h.update(chunk)
    return h.hexdigest()


def fingerprint(input_sha256: str, settings: dict) -> dict:
    """What an output depends on: the input's bytes, the settings and the software version.

    Parameters
    ----------
    input_sha256 : str
        SHA-256 of the input (or of everything the task reads).
    settings : dict
        The options that shape the output (JSON-serialisable).

    Returns
    -------
    dict
        ``{"input_sha256", "settings", "software"}``.
    """
    from tfs import __version__

    return {"input_sha256": input_sha256, "settings": json.loads(json.dumps(settings, sort_keys=True)),
            "software": f"tfs-imitation {__version__}"}


@dataclass(frozen=True)
class Task:
    """One input of a batch.

    Parameters
    ----------
    name : str
        The input as the summary shows it (its path).
    output : pathlib.Path
        The file the task writes.
    fingerprint : dict
        What the output depends on (:func:`fingerprint`).
    args : tuple
        Arguments of the job function (picklable: they travel to the worker).
    cost : float
        A guess of the task's run time in any unit (e.g. the input's size): the costliest tasks are submitted
        first, so that a long one does not start last and leave the other workers idle at the end.
    """

    name: str
    output: Path
    fingerprint: dict
    args: tuple = field(default=())
    cost: float = 0.0


def stamp_path(output: str | os.PathLike[str]) -> Path:
    """The stamp beside an output: ``DIR/.NAME.stamp``.

    Parameters
    ----------
    output : str or os.PathLike
        The output file.

    Returns
    -------
    pathlib.Path
    """
    out = Path(output)
    return out.with_name(f".{out.name}.stamp")


def up_to_date(task: Task) -> dict | None:
    """The recorded summary row when ``task``'s output is up to date, else None.

    Parameters
    ----------
    task : Task
        The task.

    Returns
    -------
    dict or None
        The row the stamp recorded, when the stamp's fingerprint is the task's and the output's bytes are the ones
        written.
    """
    try:
        stamp = json.loads(stamp_path(task.output).read_text(encoding="utf-8"))
        if stamp.get("fingerprint") != task.fingerprint or file_sha256(task.output) != stamp.get("output_sha256"):
            return None
        return dict(stamp["row"])
    except (OSError, ValueError, KeyError, TypeError):
        return None


def guarded(job: Callable, *args):
    """Run ``job(*args)`` on a worker: ``("ok", text, row)``, or ``("failed", message, {})`` for any exception.

    Parameters
    ----------
    job : callable
        Returns ``(text, row)``.
    *args
        Its arguments.

    Returns
    -------
    tuple
        ``(status, text or message, row)``.
    """
    try:
        text, row = job(*args)
        return "ok", text, row
    except Exception as exc:  # the task's failure, reported in its row; the batch goes on
        message = " ".join(str(exc).split()) or type(exc).__name__
        if not isinstance(exc, (ValueError, TypeError, OSError, RuntimeError, ArithmeticError)):
            message = f"internal error {type(exc).__name__}: {message}"
        return "failed", message, {}


@dataclass
class BatchResult:
    """What a batch did.

    Parameters
    ----------
    rows : list of dict
        One row per task, in the tasks' order: ``input``, ``output``, ``status`` (``ok``, ``skipped`` — up to
        date —, ``failed``), ``error`` and the job's fields.
    wall_s : float
        Wall-clock time of the batch [s].
    summary_csv, summary_json : pathlib.Path
        The summary tables written.
    """

    rows: list
    wall_s: float
    summary_csv: Path
    summary_json: Path

    @property
    def n_failed(self) -> int:
        """How many tasks failed."""
        return sum(r["status"] == "failed" for r in self.rows)

    def counts(self) -> str:
        """``'N ok, M skipped (up to date), K failed'``."""
        c = {s: sum(r["status"] == s for r in self.rows) for s in ("ok", "skipped", "failed", "not run")}
        return (f"{c['ok']} done, {c['skipped']} up to date (skipped), {c['failed']} failed"
                + (f", {c['not run']} not run" if c["not run"] else ""))


def csv_text(rows: Sequence[dict]) -> str:
    """Rows as CSV text: the union of their keys as columns, in first-seen order (None as an empty cell).

    Parameters
    ----------
    rows : sequence of dict
        The rows.

    Returns
    -------
    str
    """
    columns: list[str] = []
    for r in rows:
        columns += [k for k in r if k not in columns]
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=columns, lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: ("" if r.get(k) is None else r.get(k)) for k in columns})
    return buf.getvalue()


def write_summary(rows: Sequence[dict], folder: Path, command: str, meta: dict | None = None) -> tuple[Path, Path]:
    """Write ``folder/_batch-COMMAND.csv`` (the rows) and ``.json`` (``meta`` and the rows), atomically.

    Parameters
    ----------
    rows : sequence of dict
        The rows.
    folder : pathlib.Path
        The output folder.
    command : str
        The command's name.
    meta : dict, optional
        What the JSON records beside the rows (the wall time, the workers).

    Returns
    -------
    tuple of pathlib.Path
        The CSV and the JSON file.
    """
    base = folder / f"{SUMMARY_PREFIX}{command}"
    c = atomic_write(base.with_suffix(".csv"), csv_text(rows))
    doc = {"command": command, **(meta or {}), "rows": list(rows)}
    j = atomic_write(base.with_suffix(".json"), json.dumps(doc, indent=1, allow_nan=False, default=str) + "\n")
    return c, j


class _Progress:
    """``[COMMAND] k / n done (f failed)`` on stderr, rewritten as tasks complete."""

    def __init__(self, command: str, n: int, stream=None) -> None:
        self.command, self.n, self.done, self.failed = command, n, 0, 0
        self.stream = sys.stderr if stream is None else stream

    def update(self, status: str, name: str) -> None:
        self.done += 1
        self.failed += status == "failed"
        end = "\n" if self.done == self.n else ""
        self.stream.write(f"\r[{self.command}] {self.done} / {self.n} done, {self.failed} failed: "
                          f"{Path(name).name[:40]:40s}{end}")
        self.stream.flush()


def run_batch(tasks: Sequence[Task], job: Callable, *, runner, folder: Path, command: str,
              progress: bool = True) -> BatchResult:
    """Run the tasks not up to date on ``runner``, write each output and its stamp as it arrives, then the summary.

    Parameters
    ----------
    tasks : sequence of Task
        The inputs; outputs must be distinct and none an input.
    job : callable
        ``job(*task.args) -> (text, row)``, run on the workers through :func:`guarded`.
    runner : SerialRunner or DaskRunner
        Where the jobs run (:mod:`tfs.app.batch.cluster`).
    folder : pathlib.Path
        The output folder (the summary goes there).
    command : str
        The command's name (progress, summary file name).
    progress : bool
        Show progress on stderr.

    Returns
    -------
    BatchResult
        The rows, the wall time and the summary files.
    """
    t0 = time.perf_counter()
    refuse_overwriting([("-o", t.output) for t in tasks], [("INPUT", t.name) for t in tasks])
    rows: list[dict | None] = [None] * len(tasks)
    todo = []
    for i, t in enumerate(tasks):
        recorded = up_to_date(t)
        if recorded is None:
            todo.append(i)
        else:
            rows[i] = {**recorded, "status": "skipped", "error": ""}
    todo.sort(key=lambda i: -tasks[i].cost)  # longest first: the last wave is short (rows keep the tasks' order)
    bar = _Progress(command, len(todo)) if progress and todo else None
    try:
        for k, (status, text, fields) in runner.map_unordered(guarded, [(job, *tasks[i].args) for i in todo]):
            t = tasks[todo[k]]
            row = {"input": t.name, "output": str(t.output), "status": status,
                   "error": text if status == "failed" else "", **fields}
            stamp = stamp_path(t.output)
            if status == "ok":
                atomic_write(t.output, text)
                atomic_write(stamp, json.dumps({"fingerprint": t.fingerprint, "output_sha256": file_sha256(t.output),
                                                "row": row}, indent=1, allow_nan=False, default=str) + "\n")
            elif stamp.exists():
                stamp.unlink()  # the output there, if any, is not this input's any more
            rows[todo[k]] = row
            if bar is not None:
                bar.update(status, t.name)
    finally:
        rows = [r if r is not None else {"input": t.name, "output": str(t.output), "status": "not run",
                                         "error": "interrupted"} for r, t in zip(rows, tasks)]
        wall = time.perf_counter() - t0
        meta = {"wall_s": wall, "workers": runner.workers, "tasks": len(tasks), "run": len(todo)}
        csv_path, json_path = write_summary(rows, folder, command, meta)
    return BatchResult(rows=rows, wall_s=wall, summary_csv=csv_path, summary_json=json_path)


def one_line_rows(rows: Iterable[dict]) -> list[str]:
    """The failed rows as ``INPUT: error`` lines.

    Parameters
    ----------
    rows : iterable of dict
        Summary rows.

    Returns
    -------
    list of str
    """
    return [f"{r['input']}: {r['error']}" for r in rows if r["status"] == "failed"]
