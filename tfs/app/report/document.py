"""Verification reports: one self-contained HTML page (images embedded) and its Markdown twin.

A report is a list of sections; each section holds paragraphs, tables and figures, or the failure of the stage
that should have produced it (a failed stage is shown, never silently omitted).
"""

from __future__ import annotations

import base64
import html
import time
import traceback
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

from tfs.files import atomic_write, ensure_folder

__all__ = ["Report", "Section", "StageFailure", "run_stage"]


@dataclass
class StageFailure:
    """What went wrong in a stage: its name, the exception and the last lines of the traceback."""

    stage: str
    error: str
    trace: str


@dataclass
class Section:
    """One section of a report: a title, its items in order, and the failure of the stage that made it.

    Attributes
    ----------
    title : str
        The heading.
    items : list
        ``("p", text)``, ``("table", headers, rows)``, ``("img", path, caption)`` or ``("html", fragment,
        caption, assets)`` (HTML only, see :meth:`embed`), in the order written.
    failure : StageFailure or None
        Set when the stage that fills the section failed.
    """

    title: str
    items: list = field(default_factory=list)  # ("p", text) | ("table", headers, rows) | ("img", path, caption)
    failure: StageFailure | None = None

    def text(self, paragraph: str) -> "Section":
        """Append a paragraph (Markdown inline syntax) and return the section."""
        self.items.append(("p", paragraph))
        return self

    def table(self, headers, rows) -> "Section":
        """Append a table of ``rows`` (sequences of cells) under ``headers`` and return the section."""
        self.items.append(("table", list(headers), [list(r) for r in rows]))
        return self

    def image(self, path, caption: str) -> "Section":
        """Append a figure file with its caption and return the section."""
        self.items.append(("img", Path(path), caption))
        return self

    def embed(self, fragment: str, caption: str, assets=None) -> "Section":
        """Append an HTML fragment (e.g. an animated 3D view) with its caption and return the section.

        Parameters
        ----------
        fragment : str
            The HTML, written as it is into the HTML report; the Markdown twin names it by its caption.
        caption : str
            What it shows.
        assets : dict of str to str, optional
            Element id -> HTML block the fragment needs (scripts, data); each id is written once per report,
            before the first fragment that needs it.

        Returns
        -------
        Section
            This section.
        """
        self.items.append(("html", fragment, caption, dict(assets or {})))
        return self


def run_stage(name: str, fn: Callable, *, log: Callable[[str], None] = print):
    """Run one stage with progress output; returns ``(result, None)`` or ``(None, StageFailure)``."""
    log(f"[{name}] ...")
    t0 = time.perf_counter()
    try:
        result = fn()
    except Exception as exc:  # a failed stage is reported, the others still run
        tb = traceback.format_exc().strip().splitlines()
        failure = StageFailure(stage=name, error=f"{type(exc).__name__}: {exc}", trace="\n".join(tb[-8:]))
        log(f"[{name}] FAILED after {time.perf_counter() - t0:.1f} s: {failure.error}")
        return None, failure
    log(f"[{name}] done in {time.perf_counter() - t0:.1f} s")
    return result, None


@dataclass
class Report:
    """A report document: sections written as self-contained HTML and as a Markdown twin (:meth:`write`).

    Attributes
    ----------
    title : str
        The document title.
    sections : list of Section
        In reading order.
    """

    title: str
    sections: list[Section] = field(default_factory=list)

    def section(self, title: str) -> Section:
        """Append a new, empty section titled ``title`` and return it."""
        s = Section(title)
        self.sections.append(s)
        return s

    @property
    def failures(self) -> list[StageFailure]:
        """The failures of the stages, in section order (empty when every stage succeeded)."""
        return [s.failure for s in self.sections if s.failure is not None]

    # -- writers ------------------------------------------------------------------------------------------------
    def write(self, out_dir: str | Path) -> tuple[Path, Path]:
        """Write ``report.html`` (self-contained) and ``report.md`` (images referenced beside it)."""
        out = ensure_folder(out_dir)
        html_path, md_path = out / "report.html", out / "report.md"
        atomic_write(html_path, self._html())
        atomic_write(md_path, self._markdown(out))
        return html_path, md_path

    def _markdown(self, out: Path) -> str:
        lines = [f"# {self.title}", ""]
        for s in self.sections:
            lines += [f"## {s.title}", ""]
            if s.failure is not None:
                lines += [f"**Stage `{s.failure.stage}` FAILED**: {s.failure.error}", "", "```",
                          s.failure.trace, "```", ""]
            for item in s.items:
                if item[0] == "p":
                    lines += [item[1], ""]
                elif item[0] == "table":
                    headers, rows = item[1], item[2]
                    lines.append("| " + " | ".join(str(h) for h in headers) + " |")
                    lines.append("|" + "---|" * len(headers))
                    for r in rows:
                        lines.append("| " + " | ".join(str(c).replace("|", "\\|") for c in r) + " |")
                    lines.append("")
                elif item[0] == "html":
                    lines += [f"*{item[2]}: an animated view in the HTML report (report.html)*", ""]
                else:
                    path = item[1]
                    try:
                        rel = path.resolve().relative_to(out.resolve())
                    except ValueError:
                        rel = path
                    lines += [f"![{item[2]}]({rel.as_posix()})", "", f"*{item[2]}*", ""]
        return "\n".join(lines)

    def _html(self) -> str:
        e = html.escape
        parts = [
            "<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>",
            f"<title>{e(self.title)}</title>",
            "<style>body{font-family:sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;line-height:1.45}"
            "table{border-collapse:collapse;margin:1em 0;font-size:90%}td,th{border:1px solid #bbb;padding:3px 7px;"
            "text-align:left;vertical-align:top}th{background:#eee}img{max-width:100%;border:1px solid #ddd}"
            ".fail{background:#fdd;border:1px solid #c00;padding:.5em 1em}pre{white-space:pre-wrap;font-size:85%}"
            "figure{margin:1em 0}figcaption{font-style:italic;color:#444}</style></head><body>",
            f"<h1>{e(self.title)}</h1>",
            "<nav><ul>" + "".join(f"<li><a href='#s{i}'>{e(s.title)}</a>{' (FAILED)' if s.failure else ''}</li>"
                                  for i, s in enumerate(self.sections)) + "</ul></nav>",
        ]
        written: set[str] = set()  # ids of the blocks the fragments share, each written once
        for i, s in enumerate(self.sections):
            parts.append(f"<h2 id='s{i}'>{e(s.title)}</h2>")
            if s.failure is not None:
                parts.append(f"<div class='fail'><b>Stage <code>{e(s.failure.stage)}</code> FAILED</b>: "
                             f"{e(s.failure.error)}<pre>{e(s.failure.trace)}</pre></div>")
            for item in s.items:
                if item[0] == "p":
                    parts.append(f"<p>{e(item[1])}</p>")
                elif item[0] == "table":
                    head = "".join(f"<th>{e(str(h))}</th>" for h in item[1])
                    body = "".join("<tr>" + "".join(f"<td>{e(str(c))}</td>" for c in r) + "</tr>" for r in item[2])
                    parts.append(f"<table><tr>{head}</tr>{body}</table>")
                elif item[0] == "html":
                    parts += [block for key, block in item[3].items() if key not in written]
                    written.update(item[3])
                    parts.append(f"<figure>{item[1]}<figcaption>{e(item[2])}</figcaption></figure>")
                else:
                    data = base64.b64encode(Path(item[1]).read_bytes()).decode("ascii")
                    parts.append(f"<figure><img alt='{e(item[2])}' src='data:image/png;base64,{data}'>"
                                 f"<figcaption>{e(item[2])}</figcaption></figure>")
        parts.append("</body></html>")
        return "\n".join(parts)
