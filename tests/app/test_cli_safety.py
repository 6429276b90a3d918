"""The command line never destroys an input, never exits 0 with a wrong output, and fails in one line.

Each case is one the issue measured by hand on the commands (outputs onto inputs, values that cannot be right,
sizes beyond memory, broken files, Ctrl-C); the exit status is 2 for a usage error found before any work, 1 for
a failed command, 130 for Ctrl-C.
"""

import os
import shutil
import signal
import subprocess
import sys

import numpy as np
import pytest

from tfs.datasets import bundled, load_recording
from tfs.files import TEMP_PREFIX
from tfs.app.main import main

RECORDING = "ADL007DR2angles.csv"
UI_PRMD = "m08_s01_e01_angles.txt.gz"


@pytest.fixture(scope="module")
def model_bytes(tmp_path_factory):
    out = tmp_path_factory.mktemp("fit") / "m.json"
    assert main(["fit", str(bundled(RECORDING)), "-o", str(out)]) == 0
    return out.read_bytes()


@pytest.fixture
def work(tmp_path, model_bytes):
    """A folder with a model, a recording and a UI-PRMD file (copies: the tests may try to destroy them)."""
    (tmp_path / "m.json").write_bytes(model_bytes)
    shutil.copy(bundled(RECORDING), tmp_path / RECORDING)
    shutil.copy(bundled(UI_PRMD), tmp_path / UI_PRMD)
    return tmp_path


def run_cli(argv, capsys):
    code = main([str(a) for a in argv])
    err = capsys.readouterr().err
    return code, err


def one_line_error(err: str) -> str:
    lines = [line for line in err.splitlines() if line.strip() and ": warning: " not in line]
    assert len(lines) == 1, err
    assert "Traceback" not in err
    return lines[0]


def no_temporaries(folder):
    assert [p.name for p in folder.iterdir() if p.name.startswith(TEMP_PREFIX)] == []


# -- no command writes onto one of its inputs -------------------------------------------------------------------
def _links(work, name, how):
    if how == "same":
        return work / name
    alias = work / f"alias_{how}{''.join((work / name).suffixes)}"
    (os.link if how == "hard" else os.symlink)(work / name, alias)
    return alias


@pytest.mark.parametrize("how", ["same", "hard", "symbolic"])
@pytest.mark.parametrize("command, victim", [
    (lambda w, o: ["rollout", w / "m.json", "-o", o], "m.json"),
    (lambda w, o: ["fit", w / RECORDING, "-o", o], RECORDING),
    (lambda w, o: ["simulate", w / "m.json", "-o", o], "m.json"),
    (lambda w, o: ["compare", "--make-reference", o, w / UI_PRMD], UI_PRMD),
    (lambda w, o: ["compare", w / "m.json", w / UI_PRMD, "--plot", o], UI_PRMD),
], ids=["rollout", "fit", "simulate", "make-reference", "compare-plot"])
def test_an_output_onto_an_input_is_refused_before_any_work(work, capsys, how, command, victim):
    before = (work / victim).read_bytes()
    code, err = run_cli(command(work, _links(work, victim, how)), capsys)
    assert code == 2
    line = one_line_error(err)
    assert "is the input" in line and "name another output file" in line
    assert (work / victim).read_bytes() == before
    no_temporaries(work)


# -- values are checked by what they mean --------------------------------------------------------------------------
@pytest.mark.parametrize("extra, message", [
    (["--goal", "right_elbow_flexion=90"], "--goal right_elbow_flexion=90: the goal is 90 rad, which no joint can "
                                           "(limit 7.0 rad); if it is in degrees, that is 1.571 rad"),
    (["--goal", "right_elbow_flexion=1,right_elbow_flexion=1.2"], "names right_elbow_flexion twice"),
    (["--goal", "right_elbow_flexion=nan"], "not a finite angle"),
    (["--goal", "nose=1"], "--goal nose: MODEL"),
    (["--rate", "-5"], "argument --rate: must be > 0"),
    (["--rate", "inf"], "not a finite number"),
    (["--time-scale", "0"], "argument --time-scale: must be > 0"),
    (["--time-scale", "1e-6"], "fewer than 2 samples; raise --rate or --time-scale"),
    (["--time-scale", "1e6"], "more than the limit of 10,000,000; lower --rate or --time-scale"),
    (["--rate", "1e9"], "more than the limit of 10,000,000"),
    (["--policy", "triggered", "--rate", "600000"], "more than the limit"),
])
def test_rollout_values_that_cannot_be_right_exit_2_writing_nothing(work, capsys, extra, message):
    out = work / "existing.csv"
    out.write_text("time,a\n0,1\n")
    code, err = run_cli(["rollout", work / "m.json", "-o", out, *extra], capsys)
    assert code == 2
    assert message in one_line_error(err)
    assert out.read_text() == "time,a\n0,1\n"


def test_a_model_lasting_1e9_s_is_refused_with_the_limit(work, capsys):
    import json

    data = json.loads((work / "m.json").read_text())
    seg = data["segments"][-1]
    seg["duration_s"] = 1e9
    for dof in seg["pieces"]:
        dof[-1]["duration_s"] = seg["t_start_s"] + 1e9 - dof[-1]["t_start_s"]
    (work / "long.json").write_text(json.dumps(data))
    code, err = run_cli(["rollout", work / "long.json", "-o", work / "o.csv"], capsys)
    assert code == 2
    line = one_line_error(err)
    assert f"MODEL {work / 'long.json'} lasts up to 1e+09 s" in line and "limit of 10,000,000" in line
    assert not (work / "o.csv").exists()


def test_the_library_refuses_an_implausible_goal_instead_of_returning_nan():
    from tfs.primitive import MovementPrimitive

    with pytest.raises(ValueError, match=r"goal\[0\] moves by 1e\+200 rad"):
        MovementPrimitive(start=[0.0], goal=[1e200], weights=np.full((1, 20), 1 / 20))


def test_plot_into_a_missing_folder_fails_and_creates_nothing(work, capsys, tmp_path_factory):
    missing = tmp_path_factory.mktemp("root") / "nonexistent"
    code, err = run_cli(["compare", work / "m.json", work / UI_PRMD, "--plot", missing / "x.png"], capsys)
    assert code == 2
    assert "--plot" in one_line_error(err) and "does not exist" in err
    assert not missing.exists()


# -- broken or hostile input files ------------------------------------------------------------------------------------
def _our_csv(path, rec, *, time_scale=1.0, with_time=True):
    hdr = (["time"] if with_time else []) + list(rec.joint_names)
    rows = [",".join(hdr)]
    for k in range(rec.n_samples):
        cells = [repr(float(rec.time_s[k] - rec.time_s[0]) * time_scale)] if with_time else []
        rows.append(",".join(cells + [repr(float(v)) for v in rec.angles_rad[k]]))
    path.write_text("\n".join(rows) + "\n")


@pytest.mark.parametrize("make, extra, message", [
    (lambda p, rec: _our_csv(p, rec, time_scale=1000.0), [], "is the time column in milliseconds"),
    (lambda p, rec: _our_csv(p, rec, with_time=False), ["--rate", "100000"], "the sampling rate is wrong"),
    (lambda p, rec: p.write_bytes(b"time,a\xe9\n0,1\n"), [], "byte 0xe9 at line 1"),
    (lambda p, rec: p.write_bytes(b"\x00" * 5000), [], "binary data"),
], ids=["time-in-ms", "rate-1e5", "latin-1", "binary"])
def test_recordings_that_cannot_be_right_name_the_file(work, capsys, monkeypatch, make, extra, message):
    import tfs.model.fit

    rec = load_recording(work / RECORDING)
    p = work / "rec.csv"
    make(p, rec)

    def no_fit(*args, **kwargs):
        raise AssertionError("the fit ran on a recording that should be refused before it")

    monkeypatch.setattr(tfs.model.fit, "fit_dof", no_fit)  # refused up front, before any DOF is fitted
    code, err = run_cli(["fit", p, "-o", work / "o.json", *extra], capsys)
    assert code == 1
    line = one_line_error(err)
    assert str(p) in line and message in line
    assert not (work / "o.json").exists()


def test_fit_of_an_endless_stream_stops_at_once(work, capsys):
    code, err = run_cli(["fit", "/dev/zero", "--format", "csv", "--rate", "100", "-o", work / "o.json"], capsys)
    assert code == 1 and "/dev/zero: binary data" in one_line_error(err)


@pytest.mark.parametrize("content, message", [
    ("[" * 100_000 + "]" * 100_000, "nested too deeply"),
    (b'{"format": "\xe9"}', "is not UTF-8"),
    ("{", "not valid JSON"),
], ids=["deep", "latin-1", "truncated"])
@pytest.mark.parametrize("command", ["info", "rollout", "verify", "simulate"])
def test_broken_model_files_are_one_line_naming_the_file(work, capsys, content, message, command, monkeypatch):
    import proofs

    monkeypatch.setattr(proofs, "verify", lambda *a, **k: pytest.fail("proofs ran before the model was read"))
    p = work / "bad.json"
    p.write_bytes(content if isinstance(content, bytes) else content.encode())
    argv = [command, p] + (["-o", work / "o.csv"] if command in ("rollout", "simulate") else [])
    code, err = run_cli(argv, capsys)
    assert code == 1
    line = one_line_error(err)
    assert str(p) in line and message in line


def test_a_push_that_throws_the_arm_says_so(work, capsys):
    code, err = run_cli(["simulate", work / "m.json", "-o", work / "o.csv", "--push", "right_hand:10000:-y:1.0-1.5"],
                        capsys)
    assert code == 1
    line = [ln for ln in err.replace("\r", "\n").splitlines() if ln.startswith("tfs simulate: error")]
    assert len(line) == 1 and "the robot diverged" in line[0] and "push" in line[0]
    assert "theta_R" not in err and not (work / "o.csv").exists()


def test_ctrl_c_during_simulate_exits_130_without_traceback(work):
    env = dict(os.environ, PYTHONPATH=os.getcwd())
    proc = subprocess.Popen([sys.executable, "-m", "tfs.app.main", "simulate", str(work / "m.json"), "-o",
                             str(work / "o.csv"), "--settle", "300"], stderr=subprocess.PIPE, env=env,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))  # as in a terminal
    seen = b""
    while b"[simulate] [" not in seen:  # interrupt once the simulation's progress shows it is running
        chunk = os.read(proc.stderr.fileno(), 256)
        assert chunk, f"tfs simulate ended before its progress showed: {seen.decode(errors='replace')}"
        seen += chunk
    proc.send_signal(signal.SIGINT)
    _, rest = proc.communicate(timeout=60)
    err = seen.decode(errors="replace") + rest.decode(errors="replace")
    assert proc.returncode == 130, err
    assert "Traceback" not in err and "tfs simulate: interrupted" in err
    assert not (work / "o.csv").exists()
    no_temporaries(work)


def test_verify_reads_the_model_before_the_proofs(work, capsys, monkeypatch):
    import proofs

    monkeypatch.setattr(proofs, "verify", lambda *a, **k: pytest.fail("proofs ran before the model was read"))
    code, err = run_cli(["verify", work / "missing.json"], capsys)
    assert code == 1 and "missing.json: model file not found" in one_line_error(err)


def test_a_failure_deep_in_the_replay_names_the_model(work, capsys):
    import json

    data = json.loads((work / "m.json").read_text())
    data["start_velocity"][0] = 1e200  # schema-valid; the stepper meets a non-finite state
    (work / "fast.json").write_text(json.dumps(data))
    code, err = run_cli(["rollout", work / "fast.json", "-o", work / "o.csv"], capsys)
    assert code == 1 and one_line_error(err).startswith(f"tfs rollout: error: MODEL {work / 'fast.json'}: ")


@pytest.mark.parametrize("command", ["report", "demo"])
def test_report_folders_are_created_only_where_their_parent_exists(work, capsys, command):
    code, err = run_cli([command, "-o", work / "no" / "report"], capsys)
    assert code == 2 and "its parent folder" in one_line_error(err)
    assert not (work / "no").exists()
    code, err = run_cli([command, "-o", work / "m.json"], capsys)
    assert code == 2 and "is a file, not a folder" in one_line_error(err)


def test_an_unwritable_cache_costs_one_warning_line_not_the_command(work, tmp_path_factory):
    blocker = tmp_path_factory.mktemp("cache") / "afile"
    blocker.write_text("not a folder")
    env = dict(os.environ, PYTHONPATH=os.getcwd(), TFS_CACHE_DIR=str(blocker))
    out = subprocess.run([sys.executable, "-m", "tfs.app.main", "rollout", str(work / "m.json"), "-o",
                          str(work / "o.csv")], capture_output=True, text=True, env=env, timeout=300)
    assert out.returncode == 0, out.stderr
    assert out.stderr.splitlines() == [f"tfs rollout: warning: the compile cache {blocker} is a file, not a folder; "
                                       "compiled code goes to a temporary folder for this run (set TFS_CACHE_DIR "
                                       "to a writable folder to keep it)"]
    assert (work / "o.csv").exists()
