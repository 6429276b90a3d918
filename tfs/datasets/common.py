"""What both dataset loaders share: the arm side of a file and its canonical DOF names."""

from __future__ import annotations

from ..recording import ARM_DOFS_LEFT, ARM_DOFS_RIGHT, RecordingError

__all__ = ["check_side", "canonical_arm"]


def check_side(side: str | None, where: str) -> str | None:
    """The side as ``'R'`` or ``'L'`` (None stays None).

    Parameters
    ----------
    side : str or None
        ``'R'``, ``'L'``, ``'right'`` or ``'left'`` in any case.
    where : str
        Names the file in the error message.

    Returns
    -------
    str or None

    Raises
    ------
    RecordingError
        Any other value.
    """
    if side is None:
        return None
    s = str(side).strip().upper()
    if s in ("R", "RIGHT"):
        return "R"
    if s in ("L", "LEFT"):
        return "L"
    raise RecordingError(f"{where}: side must be 'R' or 'L', got {side!r}")


def canonical_arm(side: str) -> tuple[str, ...]:
    """The four canonical arm DOFs of ``side``.

    Parameters
    ----------
    side : str
        ``'R'`` or ``'L'``.

    Returns
    -------
    tuple of str
        :data:`~tfs.recording.ARM_DOFS_RIGHT` or :data:`~tfs.recording.ARM_DOFS_LEFT`.
    """
    return ARM_DOFS_RIGHT if side == "R" else ARM_DOFS_LEFT
