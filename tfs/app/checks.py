"""What every command checks before it starts work: option values by what they mean, outputs apart from inputs,
output sizes bounded. A failed check is a usage error (exit status 2) naming the option."""

from __future__ import annotations

import argparse
import contextlib
import math
from pathlib import Path

from tfs.files import OutputPathError, output_folder, refuse_overwriting

__all__ = ["MAX_OUTPUT_SAMPLES", "CommandError", "UsageError", "blame", "check_output_folder", "check_outputs",
           "check_plan", "check_samples", "count", "nonnegative_s", "parse_pushes", "positive", "positive_hz",
           "positive_s"]

MAX_OUTPUT_SAMPLES = 10_000_000
"""Most samples (rows) one command produces: rate x duration beyond it is refused up front (10 million rows of
a 4-DOF CSV are ~0.8 GB)."""


class UsageError(ValueError):
    """An option or argument that cannot be right; the command exits with status 2 before any work."""


class CommandError(ValueError):
    """The work on a named input failed (exit status 1); the message names the input."""


@contextlib.contextmanager
def blame(what: str, path):
    """Errors of the work inside the block name the input (``what`` and ``path``, e.g. ``MODEL m.json``) unless
    their message already does: a failure deep in a replay still says which file it came from."""
    try:
        yield
    except (UsageError, CommandError):  # named already
        raise
    except (ValueError, RuntimeError, ArithmeticError) as exc:  # StepperError is a RuntimeError
        if str(path) in str(exc):
            raise
        raise CommandError(f"{what} {path}: {exc}") from exc


def _number(text: str, what: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number ({what})") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"{text!r} is not a finite number ({what})")
    return value


def _positive_number(what: str):
    def parse(text: str) -> float:
        value = _number(text, what)
        if value <= 0:
            raise argparse.ArgumentTypeError(f"must be > 0 ({what}), got {text}")
        return value

    parse.__name__ = what  # argparse names the type in its messages
    return parse


positive_hz = _positive_number("a rate in Hz")
positive = _positive_number("a positive factor")
positive_s = _positive_number("a duration in seconds")


def nonnegative_s(text: str) -> float:
    """A duration >= 0 [s] (argparse type)."""
    value = _number(text, "a duration in seconds")
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0 (a duration in seconds), got {text}")
    return value


def body_size(text: str) -> tuple[float, float]:
    """A body size ``height=METRES,mass=KG`` (argparse type), plausible for a human
    (:func:`robots.body.parse_body`): ``(height_m, mass_kg)``."""
    from robots.body import parse_body

    try:
        return parse_body(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def count(text: str) -> int:
    """A whole number >= 1 (argparse type)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {text}")
    return value


def check_output_folder(option: str, folder) -> None:
    """Refuse (:class:`UsageError`) an output folder that is a file or whose parent does not exist (the command
    creates the folder itself, never its parents)."""
    folder = Path(folder)
    if folder.is_dir():
        return
    parent = folder.parent if str(folder.parent) else Path(".")
    if folder.exists() or not parent.is_dir():
        what = "is a file, not a folder" if folder.exists() else f"its parent folder {parent} does not exist"
        raise UsageError(f"{option} {folder}: {what}; name a folder to write into (its parent must exist)")


def check_outputs(outputs, inputs) -> None:
    """Refuse (:class:`UsageError`) an output file that is one of the inputs, or whose folder does not exist;
    ``(option, path)`` pairs as in :func:`tfs.files.refuse_overwriting` (None paths skipped)."""
    outputs = [(option, path) for option, path in outputs if path is not None]
    try:
        refuse_overwriting(outputs, inputs)
    except OutputPathError as exc:
        raise UsageError(str(exc)) from None
    for option, path in outputs:
        try:
            output_folder(path)
        except OutputPathError as exc:
            raise UsageError(f"{option} {exc}") from None


def check_samples(duration_s: float, rate_hz: float, *, what: str, options: str, longest_s: float | None = None,
                  minimum: int = 2, limit: int = MAX_OUTPUT_SAMPLES) -> int:
    """The number of samples of ``duration_s`` at ``rate_hz``; refused when below ``minimum``, or when
    ``longest_s`` (the longest the command may run, default ``duration_s``) gives more than
    ``limit`` (``what`` says whose duration, ``options`` which options change it)."""
    longest = duration_s if longest_s is None else longest_s
    n_max = longest * rate_hz + 1
    if not math.isfinite(n_max) or n_max > limit:
        raise UsageError(f"{what} lasts up to {longest:.6g} s: at {rate_hz:g} Hz that is {n_max:.3g} samples, more "
                         f"than the limit of {limit:,}; lower {options}")
    n = int(duration_s * rate_hz + 1e-9) + 1
    if n < minimum:
        raise UsageError(f"{what} lasts {duration_s:.3g} s: at {rate_hz:g} Hz that is fewer than {minimum} samples; "
                         f"raise {options}")
    return n


def parse_pushes(texts, robot=None) -> tuple:
    """The ``--push`` values as :class:`robots.experiment.Push` values, each frame checked on ``robot`` when given;
    a bad one is a :class:`UsageError` naming it."""
    from robots.experiment import parse_push

    pushes = []
    for text in texts:
        try:
            push = parse_push(text)
            if robot is not None:
                robot.frame_id(push.frame)  # an unknown frame: the message lists similar names
        except ValueError as exc:
            raise UsageError(f"--push {text!r}: {str(exc).removeprefix(f'push {text!r}: ')}") from None
        pushes.append(push)
    return tuple(pushes)


def check_plan(theta, model, what: str) -> None:
    """Refuse (:class:`CommandError`) a plan ``theta`` (n_samples, n_dofs) [rad] that is not finite or moves a DOF
    further from the model's start than any joint can (:func:`tfs.recording.implausible_angle`): a result that
    cannot be right is never written."""
    import numpy as np

    from tfs.recording import implausible_angle

    for d, name in enumerate(model.joint_names):
        moved = theta[:, d] - model.start[d]
        worst = int(np.argmax(np.where(np.isfinite(moved), np.abs(moved), np.inf)))
        problem = implausible_angle(moved[worst], span=True)
        if problem:
            raise CommandError(f"{what}: the plan of {name} at sample {worst} {problem} from its start; the model "
                               "does not hold a usable movement (was the file edited?)")
