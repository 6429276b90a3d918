"""Pictures of a scene page taken by a headless Chromium (or Chrome): the check that the page renders, and the
screenshot the report's folder keeps.

WebGL in a headless browser without a GPU runs on SwiftShader, Chromium's software renderer
(``--enable-unsafe-swiftshader``). The page is loaded from a file with name resolution switched off
(``--host-resolver-rules``), so a page that needed the network would not render.
"""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

__all__ = ["BROWSERS", "find_browser", "screenshot"]

BROWSERS = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable", "chrome")
"""Executable names looked for on PATH, in this order."""


def find_browser() -> str | None:
    """The first of :data:`BROWSERS` on PATH, or None.

    Returns
    -------
    str or None
        The executable's path.
    """
    for name in BROWSERS:
        path = shutil.which(name)
        if path:
            return path
    return None


def screenshot(page: str | Path, out_png: str | Path, *, fragment: str = "", size=(900, 600),
               budget_ms: int = 4000, browser: str | None = None, timeout_s: float = 120.0) -> Path:
    """Load ``page`` in a headless browser and write what it shows to ``out_png``.

    Parameters
    ----------
    page : str or Path
        The HTML file.
    out_png : str or Path
        The PNG to write.
    fragment : str
        Address fragment (after ``#``), e.g. ``t=6.0`` (that instant, paused) or ``play``.
    size : (int, int)
        Window width and height [px].
    budget_ms : int
        Virtual time the page runs before the picture [ms].
    browser : str, optional
        The executable (default :func:`find_browser`).
    timeout_s : float
        Wall-clock limit [s].

    Returns
    -------
    Path
        ``out_png``.

    Raises
    ------
    RuntimeError
        When no browser is found, or it fails or writes no picture.
    """
    exe = browser or find_browser()
    if exe is None:
        raise RuntimeError(f"no headless browser found (looked for {', '.join(BROWSERS)} on PATH); on Debian or "
                           "Ubuntu: apt-get install chromium")
    out = Path(out_png).resolve()
    out.unlink(missing_ok=True)
    url = Path(page).resolve().as_uri() + (f"#{fragment}" if fragment else "")
    cmd = [exe, "--headless", "--no-sandbox", "--enable-unsafe-swiftshader", "--hide-scrollbars",
           "--host-resolver-rules=MAP * ~NOTFOUND", f"--window-size={int(size[0])},{int(size[1])}",
           f"--virtual-time-budget={int(budget_ms)}", f"--screenshot={out}", url]
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout_s)
    except subprocess.TimeoutExpired:
        raise RuntimeError(f"{exe} took more than {timeout_s:g} s to render {page}") from None
    if not out.is_file():
        raise RuntimeError(f"{exe} wrote no screenshot of {page} (exit status {proc.returncode}): "
                           f"{proc.stderr.strip()[-400:]}")
    return out
