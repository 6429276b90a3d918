"""The one place figures are made headless (matplotlib, Agg backend) and written as PNG."""

from __future__ import annotations

from pathlib import Path

from .files import atomic_path


def pyplot():
    """matplotlib.pyplot on the Agg backend (no screen needed)."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def save_figure(fig, path, *, dpi: int = 100) -> Path:
    """Write ``fig`` to ``path`` as a PNG, atomically, and close it.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure.
    path : str or Path
        The PNG to write (its folder must exist).
    dpi : int
        Resolution.

    Returns
    -------
    Path
        The PNG written.
    """
    import matplotlib.pyplot as plt

    path = Path(path)
    try:
        with atomic_path(path) as tmp:
            fig.savefig(tmp, dpi=dpi, format=path.suffix.lstrip(".") or "png")
    finally:
        plt.close(fig)
    return path
