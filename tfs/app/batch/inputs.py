"""The inputs of a batch: folders, globs and files expanded into a sorted list, and the output named after each.

A folder contributes the files directly in it whose names end with one of the command's suffixes (hidden files
and names starting with ``_``, such as the summaries, are left out); a pattern with ``*``, ``?`` or ``[`` is
expanded as a glob (``**`` recursively); a file is taken as it is. The output of ``DIR/NAME.SUFFIX`` is
``OUT/NAME.json`` (``ADL009DR1angles.csv`` gives ``MODELS/ADL009DR1angles.json``; ``m07_s01_e01_angles.txt.gz``
gives ``m07_s01_e01_angles.json``); two inputs with one name are refused before any work.
"""

from __future__ import annotations

import glob
import os
from collections.abc import Sequence
from pathlib import Path

__all__ = ["RECORDING_SUFFIXES", "MODEL_SUFFIXES", "is_batch", "collect_inputs", "output_name"]

RECORDING_SUFFIXES = (".csv", ".txt", ".txt.gz", ".csv.gz")
"""File names a folder of recordings contributes (our CSV, UE-ADL .csv, UI-PRMD .txt[.gz])."""

MODEL_SUFFIXES = (".json",)
"""File names a folder of models contributes."""

_MAGIC = ("*", "?", "[")


def is_batch(paths: Sequence[str | os.PathLike[str]], output: str | os.PathLike[str] | None = None) -> bool:
    """Whether a command's inputs make a batch: several, a folder or a glob among them, or ``output`` ending in ``/``.

    Parameters
    ----------
    paths : sequence of path-like
        The inputs as given.
    output : path-like, optional
        The ``-o`` option: a name ending with ``/`` asks for a batch (a folder named without it, for one input, is
        refused as before: one recording writes one model file).

    Returns
    -------
    bool
    """
    if len(paths) > 1:
        return True
    if any(Path(p).is_dir() or any(m in str(p) for m in _MAGIC) for p in paths):
        return True
    return output is not None and str(output).endswith(os.sep)  # `-o MODELS/`; `-o FOLDER` stays a one-file error


def _wanted(p: Path, suffixes: Sequence[str]) -> bool:
    return (p.is_file() and not p.name.startswith((".", "_"))
            and any(p.name.lower().endswith(s) for s in suffixes))


def collect_inputs(paths: Sequence[str | os.PathLike[str]], suffixes: Sequence[str], *, what: str) -> list[Path]:
    """The input files of a batch, sorted, each once.

    Parameters
    ----------
    paths : sequence of path-like
        Files, folders and glob patterns.
    suffixes : sequence of str
        File-name endings a folder or a glob contributes.
    what : str
        What the inputs are, for the messages (e.g. ``'recording'``).

    Returns
    -------
    list of pathlib.Path

    Raises
    ------
    UsageError
        A path that does not exist, a folder or pattern with no such file, or no input at all.
    """
    from ..checks import UsageError

    found: list[Path] = []
    for raw in paths:
        p = Path(raw)
        if any(m in str(raw) for m in _MAGIC):
            hits = [Path(h) for h in sorted(glob.glob(str(raw), recursive=True)) if _wanted(Path(h), suffixes)]
            if not hits:
                raise UsageError(f"{raw}: matches no {what} file ({', '.join(suffixes)})")
            found += hits
        elif p.is_dir():
            hits = sorted(h for h in p.iterdir() if _wanted(h, suffixes))
            if not hits:
                raise UsageError(f"{p}: holds no {what} file ({', '.join(suffixes)}); name a folder of them")
            found += hits
        elif p.is_file():
            found.append(p)
        else:
            raise UsageError(f"{p}: no such file or folder")
    seen, unique = set(), []
    for f in found:
        key = os.path.realpath(f)
        if key not in seen:
            seen.add(key)
            unique.append(f)
    return unique


def output_name(path: str | os.PathLike[str], suffixes: Sequence[str] = RECORDING_SUFFIXES + MODEL_SUFFIXES,
                new_suffix: str = ".json") -> str:
    """The output file name of an input: its name without its known suffix, plus ``new_suffix``.

    Parameters
    ----------
    path : path-like
        The input.
    suffixes : sequence of str
        Endings stripped (the longest that matches).
    new_suffix : str
        The output's ending.

    Returns
    -------
    str
    """
    name = Path(path).name
    for s in sorted(suffixes, key=len, reverse=True):
        if name.lower().endswith(s):
            return name[: -len(s)] + new_suffix
    return name + new_suffix


def output_paths(inputs: Sequence[Path], folder: Path) -> list[Path]:
    """``folder / output_name(input)`` for every input; two inputs with one output name are refused.

    Parameters
    ----------
    inputs : sequence of pathlib.Path
        The inputs.
    folder : pathlib.Path
        The output folder.

    Returns
    -------
    list of pathlib.Path

    Raises
    ------
    UsageError
        Two inputs would write one output.
    """
    from ..checks import UsageError

    outs, by_name = [], {}
    for p in inputs:
        o = folder / output_name(p)
        if o.name in by_name:
            raise UsageError(f"{by_name[o.name]} and {p} would both write {o}; give them in separate batches")
        by_name[o.name] = p
        outs.append(o)
    return outs
