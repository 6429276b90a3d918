"""Every Python example in the README runs as written and prints what its comments say.

A ``print(...)`` line whose comment holds numbers (``# 56``, ``# [0, 0, 0, 20] deg``, ``# 1.5``,
``# reaches G = 1 ...``) must print those numbers first, to the precision written (``20`` within 0.5, ``1.5``
within 0.05); a comment naming verdicts (``# Verdict.PROVED Verdict.PROVED``) must match the verdicts printed;
an ``# e.g. "text ..."`` comment's quoted text must be in what the example prints.
"""

from __future__ import annotations

import io
import re
import sys

import pytest

from tests.support import PROJECT_ROOT

BLOCKS = re.findall(r"```python\n(.*?)```", (PROJECT_ROOT / "README.md").read_text(), flags=re.S)
NUMBER = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")
VERDICT = re.compile(r"Verdict\.[A-Z_]+")
EXAMPLE_TEXT = re.compile(r'^e\.g\.\s*"(.+?)\s*(?:\.\.\.)?"')


def _comments(block: str) -> dict[int, str]:
    """Line number (1-based) -> the comment of each line that has one (after two spaces and '# ')."""
    out = {}
    for k, line in enumerate(block.splitlines(), start=1):
        if "  # " in line:
            out[k] = line.rsplit("  # ", 1)[1].strip()
    return out


def _print_lines(block: str) -> set[int]:
    return {k for k, line in enumerate(block.splitlines(), start=1) if line.lstrip().startswith("print(")}


def _checked(block: str) -> list[tuple[int, str]]:
    """The comments that state an output: on print lines with numbers or verdicts, and e.g. "..." texts."""
    prints = _print_lines(block)
    return [(k, c) for k, c in _comments(block).items()
            if (k in prints and (NUMBER.search(c) or VERDICT.search(c))) or EXAMPLE_TEXT.match(c)]


def _tolerance(expected: str) -> float:
    """Half a unit of the last digit written: '20' -> 0.5, '1.5' -> 0.05."""
    decimals = len(expected.split(".")[1]) if "." in expected else 0
    return 0.5 * 10.0 ** -decimals


def _run(index: int) -> tuple[dict[int, str], str]:
    """Run example ``index``; return what each of its lines printed, and everything it printed."""
    name = f"README.md example {index + 1}"
    printed: dict[int, str] = {}
    everything = io.StringIO()

    def recording_print(*args, **kwargs):
        buf = io.StringIO()
        kwargs.pop("file", None)
        print(*args, file=buf, **kwargs)
        frame = sys._getframe(1)
        if frame.f_code.co_filename == name:
            printed[frame.f_lineno] = printed.get(frame.f_lineno, "") + buf.getvalue()
        everything.write(buf.getvalue())
        sys.stdout.write(buf.getvalue())

    exec(compile(BLOCKS[index], name, "exec"), {"__name__": "__readme__", "print": recording_print})
    return printed, everything.getvalue()


def test_readme_has_examples():
    assert BLOCKS


def test_readme_states_outputs():
    """The parser finds the outputs the README promises (so that the test below does check something)."""
    comments = [c for block in BLOCKS for _, c in _checked(block)]
    assert len(comments) >= 6, comments
    assert any(VERDICT.search(c) for c in comments)


@pytest.mark.parametrize("index", range(len(BLOCKS)))
def test_readme_example_runs(index, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    printed, everything = _run(index)
    for line, comment in _checked(BLOCKS[index]):
        quoted = EXAMPLE_TEXT.match(comment)
        if quoted:
            assert quoted.group(1) in everything, (comment, everything)
            continue
        out = printed.get(line)
        assert out is not None, f"README example {index + 1} line {line} printed nothing"
        verdicts = VERDICT.findall(comment)
        if verdicts:
            assert VERDICT.findall(out) == verdicts, (comment, out)
            continue
        expected = NUMBER.findall(comment)
        got = [float(x) for x in NUMBER.findall(out)]
        assert len(got) >= len(expected), (comment, out)
        for e, g in zip(expected, got):
            assert abs(g - float(e)) <= _tolerance(e), (comment, out)
