"""The errors and warnings of recordings, and how messages name the samples they concern."""

from __future__ import annotations

from collections.abc import Iterable

__all__ = ["RecordingError", "MissingJointsError", "RecordingWarning", "format_ranges"]


class RecordingError(ValueError):
    """A recording (array, file or dataset entry) that cannot be used; the message says where and what to do."""


class MissingJointsError(RecordingError):
    """Columns asked for by name that the recording or file does not have (the message lists what it has)."""


class RecordingWarning(UserWarning):
    """Something in a recording was repaired (e.g. an angle wrap unwrapped); the repair is kept in ``notes``."""


def format_ranges(indices: Iterable[int], *, offset: int = 0, limit: int = 6) -> str:
    """Format sorted integer indices as compact ranges, e.g. ``"40-51, 60"``.

    Parameters
    ----------
    indices : iterable of int
        Indices (0-based), in increasing order.
    offset : int
        Added to every index (e.g. to turn sample indices into file line numbers).
    limit : int
        At most this many ranges are listed; the rest are summarised as "... (k more)".

    Returns
    -------
    str
        E.g. ``"40-51, 60"``; empty for no indices.
    """
    idx = [int(i) + offset for i in indices]
    if not idx:
        return ""
    ranges: list[tuple[int, int]] = []
    start = prev = idx[0]
    for i in idx[1:]:
        if i == prev + 1:
            prev = i
            continue
        ranges.append((start, prev))
        start = prev = i
    ranges.append((start, prev))
    parts = [f"{a}" if a == b else f"{a}-{b}" for a, b in ranges[:limit]]
    if len(ranges) > limit:
        parts.append(f"... ({len(ranges) - limit} more)")
    return ", ".join(parts)
