"""Fuzzing the command line with mutations of real inputs (hypothesis).

The bases are real: the first 2 s of the bundled UE-ADL drinking trial (ADL007DR2angles.csv, as shipped and
rewritten in our CSV format), the first 160 frames of the bundled UI-PRMD trial (m08_s01_e01_angles.txt.gz), and
the model ``tfs fit`` makes of the first. Mutations are byte edits (flips, cuts, insertions of hostile tokens:
NaN, 1e308, NUL, stray separators, bytes that are not UTF-8), cell and line edits, JSON value replacements, and
command lines drawn from each command's options with values that cannot be right next to ones that are.

The property of every run: exit 0 with finite, in-range outputs, or exit 1 / 2 with exactly one error line
naming what was wrong (no traceback, no internal error); the inputs are byte-identical afterwards; no partial or
temporary file is left, and an existing output is replaced only by a complete one.
"""

from __future__ import annotations

import contextlib
import functools
import gzip
import io
import json
import os
import tempfile
import warnings
from pathlib import Path

import numpy as np
from hypothesis import HealthCheck, event, given, note, settings
from hypothesis import strategies as st

from tfs.datasets import bundled
from tfs.files import TEMP_PREFIX
from tfs.io_csv import read_table
from tfs.recording import MAX_PLAUSIBLE_RAD
from tfs.app.main import main

UE_ADL_NAME = "ADL007DR2angles.csv"  # the name tells the loader the format and the side
UE_ADL_ROWS = 200  # 2 s at 100 Hz: two segments, fitted in ~0.2 s
UI_PRMD_NAME = "m08_s01_e01_angles.txt"

OVERSHOOT_RAD = 1.0
"""Margin beyond the plausible range an output angle may reach (a plan or a robot overshooting its goal)."""


@functools.lru_cache(maxsize=None)
def bases() -> dict[str, bytes]:
    """The real inputs the mutations start from (built once)."""
    lines = bundled(UE_ADL_NAME).read_text(encoding="utf-8-sig").splitlines()[: UE_ADL_ROWS + 1]
    ue_adl = ("\n".join(lines) + "\n").encode()
    ui_prmd = b"\n".join(gzip.decompress(bundled("m08_s01_e01_angles.txt.gz").read_bytes()).splitlines()[:160]) + b"\n"
    with tempfile.TemporaryDirectory() as tmp:
        rec, model, ours = Path(tmp, UE_ADL_NAME), Path(tmp, "m.json"), Path(tmp, "ours.csv")
        rec.write_bytes(ue_adl)
        with contextlib.redirect_stdout(io.StringIO()), warnings.catch_warnings():
            warnings.simplefilter("ignore")
            assert main(["fit", str(rec), "-o", str(model)]) == 0
            assert main(["rollout", str(model), "-o", str(ours)]) == 0  # our CSV format, time + 4 DOFs
        return {"ue-adl": ue_adl, "ui-prmd": ui_prmd, "model": model.read_bytes(), "csv": ours.read_bytes()}


# -- mutations ----------------------------------------------------------------------------------------------------
TOKENS = st.one_of(
    st.sampled_from([b"nan", b"inf", b"-inf", b"1e308", b"-1e308", b"1e-320", b"", b",", b",,", b"\n", b"\r\n",
                     b"\x00", b"\xe9", b"\xff\xfe", b"\xef\xbb\xbf", b"abc", b"0", b"-0", b"9999", b'"', b"1,2",
                     b"1e400", b"  ", b"#"]),
    st.binary(min_size=1, max_size=6),
)


@st.composite
def byte_edit(draw, data: bytes) -> bytes:
    """One edit of ``data`` at a drawn place: flip, cut, delete, insert, replace a cell, double or drop a line."""
    kind = draw(st.sampled_from(["flip", "truncate", "delete", "insert", "cell", "dup-line", "drop-line"]))
    pos = draw(st.integers(0, max(0, len(data) - 1)))
    if kind == "flip":
        return data[:pos] + bytes([data[pos] ^ (1 << draw(st.integers(0, 7)))]) + data[pos + 1:] if data else data
    if kind == "truncate":
        return data[:pos]
    if kind == "delete":
        return data[:pos] + data[pos + draw(st.integers(1, 64)):]
    if kind == "insert":
        return data[:pos] + draw(TOKENS) + data[pos:]
    if kind == "cell":  # the cell around pos, between separators
        a = max(data.rfind(b",", 0, pos), data.rfind(b"\n", 0, pos)) + 1
        ends = [i for i in (data.find(b",", pos), data.find(b"\n", pos)) if i >= 0]
        b = min(ends) if ends else len(data)
        return data[:a] + draw(TOKENS) + data[b:]
    lines = data.split(b"\n")
    k = draw(st.integers(0, max(0, len(lines) - 1)))
    if kind == "dup-line":
        lines.insert(k, lines[k])
    else:
        del lines[k]
    return b"\n".join(lines)


@st.composite
def mutated(draw, name: str) -> bytes:
    data = bases()[name]
    for _ in range(draw(st.integers(1, 3))):
        data = draw(byte_edit(data))
    return data


DELETE = object()
JSON_VALUES = st.one_of(
    st.sampled_from([0, -1, 1e200, -1e200, 1e-300, float("nan"), float("inf"), 7.5, 90, 0.5, "", "x", None, True,
                     [], {}, [0.0, 0.0, 0.0], DELETE, "tfs-movement-model", 999]),
    st.floats(-1e3, 1e3, allow_nan=False),
    st.floats(-7.0, 7.0, allow_nan=False),  # plausible angles and durations: edits a model may well survive
    st.integers(-1000, 1000),
)
MEANINGFUL = ("goal", "start", "start_velocity", "duration_s", "t_start_s", "rate_hz", "params")
"""Keys whose values change what a model does without breaking its schema (weights are bound by sum w = 1)."""


def _paths(value, prefix=()):
    yield prefix
    if isinstance(value, dict):
        for k, v in value.items():
            yield from _paths(v, prefix + (k,))
    elif isinstance(value, list):
        for i, v in enumerate(value):
            yield from _paths(v, prefix + (i,))


@st.composite
def mutated_model(draw) -> bytes:
    """The fitted model with 1-3 of its JSON values replaced (or removed), sometimes a byte edit on top."""
    data = json.loads(bases()["model"])
    paths = [p for p in _paths(data) if p]
    meaningful = [p for p in paths if "weights" not in p and any(k in MEANINGFUL for k in p if isinstance(k, str))]
    for _ in range(draw(st.integers(1, 3))):
        path = draw(st.one_of(st.sampled_from(meaningful), st.sampled_from(paths)))
        parent = data
        try:
            for key in path[:-1]:
                parent = parent[key]
            value = draw(JSON_VALUES)
            if value is DELETE:
                del parent[path[-1]]
            else:
                parent[path[-1]] = value
        except (KeyError, IndexError, TypeError):  # an earlier edit removed or replaced this path
            pass
    text = json.dumps(data, indent=1).encode()
    return draw(byte_edit(text)) if draw(st.booleans()) else text


# -- the property ---------------------------------------------------------------------------------------------------
def _snapshot(folder: Path) -> dict[str, bytes]:
    return {p.name: (p.read_bytes() if p.is_file() else b"<folder>") for p in folder.iterdir()}


def _check_output(path: Path) -> None:
    """An output left by a successful command: complete, finite, in range."""
    if path.suffix == ".csv":
        table = read_table(path)
        assert table.values.shape[0] >= 2 and np.all(np.isfinite(table.values)), path
        time_s = table.values[:, table.header.index("time")]
        assert np.all(np.diff(time_s) > 0)
        for j, name in enumerate(table.header):
            if name != "time" and not name.endswith(".torque"):
                assert np.all(np.abs(table.values[:, j]) <= 2 * MAX_PLAUSIBLE_RAD + OVERSHOOT_RAD), name
    elif path.suffix == ".json":
        data = json.loads(path.read_text())
        if data.get("format") == "tfs-movement-model":
            from tfs.model import load_model
            from tfs.replay import replay

            plan = replay(load_model(path))
            assert np.all(np.isfinite(plan.theta))
        else:
            from tfs.trainer import load_reference

            assert np.all(np.isfinite(load_reference(path).trajectory))


def run_and_check(folder: Path, argv: list, outputs: list[str], *, names: tuple = ()) -> int:
    """Run ``tfs argv`` in ``folder`` and check the property; ``outputs`` are the file names it may write, and
    an error line must contain one of ``names`` (the input or the options that can be at fault)."""
    before = _snapshot(folder)
    err, out = io.StringIO(), io.StringIO()
    note(f"argv: {argv}")
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(out), warnings.catch_warnings():
        warnings.simplefilter("ignore")
        code = main([str(a) for a in argv])
    after = _snapshot(folder)
    text = err.getvalue()
    note(f"exit {code}; stderr: {text[-2000:]}")
    event(f"{argv[0]} exit {code}")
    assert "Traceback" not in text and "internal error" not in text
    assert not [n for n in after if n.startswith(TEMP_PREFIX)], "a temporary file was left"
    assert set(after) <= set(before) | set(outputs), f"unexpected files {set(after) - set(before)}"
    for name, content in before.items():
        if name not in outputs or code != 0:
            assert after.get(name) == content, f"{name} changed"  # an input, or an output of a failed command
    if code == 0:
        for name in outputs:
            if name in after and after[name] != before.get(name):
                _check_output(folder / name)
    else:
        assert code in (1, 2)
        errors = [ln for ln in text.replace("\r", "\n").splitlines()
                  if ln.strip() and ": warning: " not in ln and not ln.startswith("[simulate]")]
        assert len(errors) == 1 and errors[0].startswith("tfs ") and ": error: " in errors[0], text
        assert not names or any(str(n) in errors[0] for n in names), f"the error names none of {names}"
    return code


FUZZ = settings(max_examples=2 * settings.default.max_examples,  # cheap examples: twice the profile's count
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])


@FUZZ
@given(kind=st.sampled_from(["ue-adl", "csv", "ui-prmd"]), command=st.sampled_from(["fit", "make-reference"]),
       data=st.data())
def test_commands_on_a_mutated_recording(kind, command, data):
    content = data.draw(mutated(kind), label="recording")
    name = {"ue-adl": UE_ADL_NAME, "csv": "rec.csv", "ui-prmd": UI_PRMD_NAME}[kind]
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        (folder / name).write_bytes(content)
        (folder / "old.json").write_bytes(b'{"an": "existing output"}')
        argv = (["fit", folder / name, "-o", folder / "old.json"] if command == "fit"
                else ["compare", "--make-reference", folder / "old.json", folder / name])
        run_and_check(folder, argv, ["old.json"], names=(folder / name,))


@FUZZ
@given(content=mutated_model(), command=st.sampled_from(["info", "rollout", "rollout-triggered", "compare"]))
def test_commands_on_a_mutated_model(content, command):
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        (folder / "m.json").write_bytes(content)
        (folder / UI_PRMD_NAME).write_bytes(bases()["ui-prmd"])
        argv = {"info": ["info", folder / "m.json"],
                "rollout": ["rollout", folder / "m.json", "-o", folder / "out.csv"],
                "rollout-triggered": ["rollout", folder / "m.json", "-o", folder / "out.csv", "--policy", "triggered"],
                "compare": ["compare", folder / "m.json", folder / UI_PRMD_NAME]}[command]
        run_and_check(folder, argv, ["out.csv"], names=(folder / "m.json", folder / UI_PRMD_NAME))


# -- command lines ---------------------------------------------------------------------------------------------------
RATES = st.sampled_from(["0", "-5", "nan", "inf", "1e9", "abc", "7", "100", "420", "250.5"])
SCALES = st.sampled_from(["0", "-1", "nan", "1e-6", "1e6", "0.5", "1", "2"])
GOALS = st.lists(st.tuples(st.sampled_from(["right_elbow_flexion", "right_shoulder_flexion", "nose", ""]),
                           st.sampled_from(["1.2", "-0.3", "90", "-90", "nan", "inf", "x", "", "6.9"])),
                 min_size=1, max_size=3).map(lambda gs: ",".join(f"{n}={v}" for n, v in gs))
OUTPUTS = st.sampled_from(["new", "existing", "input", "hardlink", "symlink", "missing-folder", "folder"])


def _output(folder: Path, how: str, victim: str, suffix: str) -> tuple[Path, list[str]]:
    """An output path of kind ``how`` and the file names it may create."""
    if how == "input":
        return folder / victim, [victim]
    if how in ("hardlink", "symlink"):
        (os.link if how == "hardlink" else os.symlink)(folder / victim, folder / f"alias{suffix}")
        return folder / f"alias{suffix}", [f"alias{suffix}", victim]
    if how == "missing-folder":
        return folder / "missing" / f"out{suffix}", []
    if how == "folder":
        return folder, []
    if how == "existing":
        (folder / f"out{suffix}").write_text("time,a\n0,1\n")
    return folder / f"out{suffix}", [f"out{suffix}"]


@st.composite
def options(draw, table: dict) -> list[str]:
    chosen = draw(st.lists(st.sampled_from(sorted(table)), unique=True, max_size=3))
    argv = []
    for opt in chosen:
        argv += [opt, draw(table[opt])]
    return argv


ROLLOUT_OPTIONS = {"--rate": RATES, "--time-scale": SCALES, "--goal": GOALS,
                   "--policy": st.sampled_from(["timed", "triggered", "random"])}
SIMULATE_OPTIONS = {"--rate": RATES, "--time-scale": st.sampled_from(["0", "-1", "nan", "1e6", "0.5", "1"]),
                    "--settle": st.sampled_from(["-5", "0", "0.2", "1e7", "nan"]),
                    "--substeps": st.sampled_from(["0", "-1", "1", "2", "100000", "x"]),
                    "--kp": st.sampled_from(["0", "-1", "3600", "nan"]),
                    "--push": st.sampled_from(["right_hand:80:-y:0.5-1.0", "right_hand:10000:-y:0.5-1.0",
                                               "right_hand:80:-q:1-2", "nose:80:-y:1-2", "right_hand:80:-y:2-1",
                                               "right_hand:80:-y:0.5-1e9", "right_hand:nan:-y:1-2"])}
FIT_OPTIONS = {"--rate": RATES, "--unit": st.sampled_from(["rad", "deg", "furlong"]),
               "--joints": st.sampled_from(["right_elbow_flexion", "nose", "right_elbow_flexion,right_elbow_flexion",
                                            ""]),
               "--format": st.sampled_from(["auto", "csv", "ue-adl", "ui-prmd"])}


@FUZZ
@given(command=st.sampled_from(["rollout", "simulate", "fit"]), how=OUTPUTS, data=st.data())
def test_command_lines(command, how, data):
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        (folder / "m.json").write_bytes(bases()["model"])
        (folder / "rec.csv").write_bytes(bases()["csv"])
        if command == "fit":
            out, outputs = _output(folder, how, "rec.csv", ".json")
            argv = ["fit", folder / "rec.csv", "-o", out, *data.draw(options(FIT_OPTIONS), label="options")]
        else:
            out, outputs = _output(folder, how, "m.json", ".csv")
            table = ROLLOUT_OPTIONS if command == "rollout" else SIMULATE_OPTIONS
            argv = [command, folder / "m.json", "-o", out, *data.draw(options(table), label="options")]
        code = run_and_check(folder, argv, outputs, names=(folder, "--", "argument"))
        if how in ("input", "hardlink", "symlink", "missing-folder", "folder"):
            assert code != 0
