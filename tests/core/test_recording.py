"""Recording validation, unwrapping, resampling, selection, provenance, and the CSV format (tfs.recording, tfs.io_csv)."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from hypothesis import example, given
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from tfs.io_csv import read_csv, read_table, write_csv
from tfs.recording import (
    ARM_DOFS_LEFT,
    ARM_DOFS_RIGHT,
    Recording,
    RecordingError,
    RecordingWarning,
    format_ranges,
)

RATE_HZ = 100.0
ATOL_SPLINE_CUBIC = 1e-12  # a not-a-knot cubic spline reproduces a cubic polynomial up to round-off


def _rec(n: int = 50, d: int = 2, **kw) -> Recording:
    t = np.arange(n) / RATE_HZ
    q = np.column_stack([np.sin(t + j) for j in range(d)])
    return Recording(time_s=t, joint_names=tuple(f"j{j}" for j in range(d)), angles_rad=q, **kw)


# --- canonical names --------------------------------------------------------------------------------------------
def test_canonical_arm_dofs():
    assert ARM_DOFS_RIGHT == (
        "right_shoulder_flexion",
        "right_shoulder_abduction",
        "right_shoulder_rotation",
        "right_elbow_flexion",
    )
    assert ARM_DOFS_LEFT == tuple(n.replace("right_", "left_") for n in ARM_DOFS_RIGHT)


def test_format_ranges():
    assert format_ranges([1, 2, 3, 7, 9, 10]) == "1-3, 7, 9-10"
    assert format_ranges([0, 1], offset=2) == "2-3"
    assert format_ranges(range(0, 20, 2), limit=2) == "0, 2, ... (8 more)"


# --- validation errors ------------------------------------------------------------------------------------------
def test_nan_rows_named_by_column_and_range():
    q = np.zeros((60, 2))
    q[40:52, 1] = np.nan
    with pytest.raises(RecordingError, match=r"column 'elbow' has 12 NaN samples \(samples 40-51\)"):
        Recording.from_array(q, rate_hz=RATE_HZ, joint_names=("shoulder", "elbow"))


def test_inf_rows_rejected():
    q = np.zeros((20, 1))
    q[3, 0] = np.inf
    with pytest.raises(RecordingError, match=r"column 'a' has 1 NaN/inf samples \(samples 3\)"):
        Recording.from_array(q, rate_hz=RATE_HZ, joint_names=("a",))


def test_duplicate_time_stamps_named():
    t = np.arange(20) / RATE_HZ
    t[5] = t[4]
    with pytest.raises(RecordingError, match=r"duplicate time stamps at samples 5"):
        Recording(time_s=t, joint_names=("a",), angles_rad=np.zeros((20, 1)))


def test_backwards_time_named():
    t = np.arange(20) / RATE_HZ
    t[10] = t[8]
    with pytest.raises(RecordingError, match=r"time goes backwards at samples 10"):
        Recording(time_s=t, joint_names=("a",), angles_rad=np.zeros((20, 1)))


def test_gap_named_with_times():
    t = np.arange(30) / RATE_HZ
    t[15:] += 0.05  # five lost frames
    with pytest.raises(RecordingError, match=r"1 gap\(s\).*samples 14-15 \(t = 0\.14 s to 0\.2 s, 6\.0x\)"):
        Recording(time_s=t, joint_names=("a",), angles_rad=np.zeros((30, 1)))


def test_step_just_below_gap_factor_accepted():
    t = np.arange(30) / RATE_HZ
    t[15:] += 0.004  # one step of 1.4x the median
    rec = Recording(time_s=t, joint_names=("a",), angles_rad=np.zeros((30, 1)))
    assert rec.n_samples == 30


def test_duplicate_joint_names():
    with pytest.raises(RecordingError, match=r"duplicate joint names: 'a' \(columns 0 and 2\)"):
        Recording.from_array(np.zeros((20, 3)), rate_hz=RATE_HZ, joint_names=("a", "b", "a"))


def test_empty_joint_name():
    with pytest.raises(RecordingError, match=r"joint name #1 is ''"):
        Recording.from_array(np.zeros((20, 2)), rate_hz=RATE_HZ, joint_names=("a", ""))


def test_unit_mismatch_suggests_degrees():
    q = np.full((20, 2), 45.0)
    q[:, 1] = 95.3
    with pytest.raises(RecordingError, match=r"column 'a' starts at \|value\| = 45, .*unit='deg' \(--unit deg\)"):
        Recording.from_array(q, rate_hz=RATE_HZ, joint_names=("a", "b"), unit="rad")
    rec = Recording.from_array(q, rate_hz=RATE_HZ, joint_names=("a", "b"), unit="deg")
    np.testing.assert_allclose(rec.angles_rad[0], np.deg2rad([45.0, 95.3]))


def test_unit_mismatch_by_range():
    q = np.linspace(0.0, 40.0, 20)[:, None]  # 0..40 deg: starts small, spans too much for radians
    with pytest.raises(RecordingError, match=r"column 'a' spans 40, which cannot be an angle in radians"):
        Recording.from_array(q, rate_hz=RATE_HZ, joint_names=("a",))


def test_unknown_unit():
    with pytest.raises(RecordingError, match=r"unknown angle unit 'grad'"):
        Recording.from_array(np.zeros((20, 1)), rate_hz=RATE_HZ, joint_names=("a",), unit="grad")


@pytest.mark.parametrize("n, min_samples, ok", [(9, 10, False), (10, 10, True), (4, 5, False), (5, 5, True)])
def test_too_few_samples(n, min_samples, ok):
    make = lambda: Recording.from_array(  # noqa: E731
        np.zeros((n, 1)), rate_hz=RATE_HZ, joint_names=("a",), min_samples=min_samples
    )
    if ok:
        assert make().n_samples == n
    else:
        with pytest.raises(RecordingError, match=rf"only {n} samples; at least {min_samples} are needed"):
            make()


@pytest.mark.parametrize(
    "t_shape, q_shape, names, pattern",
    [
        ((20, 1), (20, 1), ("a",), r"time_s must have shape \(n_samples,\)"),
        ((20,), (20,), ("a",), r"angles_rad must have shape \(n_samples, n_dofs\)"),
        ((20,), (19, 1), ("a",), r"time_s has 20 samples but angles_rad has 19 rows"),
        ((20,), (20, 2), ("a",), r"angles_rad has 2 columns but 1 joint names"),
    ],
)
def test_wrong_shapes(t_shape, q_shape, names, pattern):
    t = np.arange(int(np.prod(t_shape))).reshape(t_shape) / RATE_HZ
    with pytest.raises(RecordingError, match=pattern):
        Recording(time_s=t, joint_names=names, angles_rad=np.zeros(q_shape))


def test_rate_and_time_exclusive():
    with pytest.raises(RecordingError, match="exactly one of rate_hz and time_s"):
        Recording.from_array(np.zeros((20, 1)), joint_names=("a",))
    with pytest.raises(RecordingError, match="exactly one of rate_hz and time_s"):
        Recording.from_array(np.zeros((20, 1)), joint_names=("a",), rate_hz=100.0, time_s=np.arange(20) / 100)


def test_recording_error_is_value_error():
    assert issubclass(RecordingError, ValueError)


# --- value semantics --------------------------------------------------------------------------------------------
def test_arrays_are_readonly_copies():
    q = np.zeros((20, 1))
    rec = Recording.from_array(q, rate_hz=RATE_HZ, joint_names=("a",))
    q[0, 0] = 1.0
    assert rec.angles_rad[0, 0] == 0.0
    with pytest.raises(ValueError):
        rec.angles_rad[0, 0] = 2.0
    with pytest.raises(AttributeError):
        rec.source = "x"  # frozen


def test_rate_and_duration():
    rec = _rec(n=101)
    assert rec.rate_hz == pytest.approx(100.0)
    assert rec.duration_s == pytest.approx(1.0)
    assert rec.n_dofs == 2


def test_sha256_depends_on_data_only():
    a, b = _rec(source="a"), _rec(source="b", notes=("x",))
    assert a == b and a.sha256() == b.sha256() and hash(a) == hash(b)
    q = a.angles_rad.copy()
    q[3, 1] += 1e-15
    c = Recording(time_s=a.time_s, joint_names=a.joint_names, angles_rad=q)
    assert c != a and c.sha256() != a.sha256()
    d = Recording(time_s=a.time_s, joint_names=("j0", "jX"), angles_rad=a.angles_rad)
    assert d.sha256() != a.sha256()


# --- unwrapping ------------------------------------------------------------------------------------------------
def test_unwrap_synthetic_euler_wrap_warns_and_notes():
    t = np.arange(200) / RATE_HZ
    true_deg = 150.0 + 60.0 * np.sin(2 * np.pi * 0.5 * t)  # crosses +180 deg twice
    wrapped_deg = (true_deg + 180.0) % 360.0 - 180.0
    assert np.abs(np.diff(wrapped_deg)).max() > 300  # the synthetic data really wrap
    with pytest.warns(RecordingWarning, match=r"column 'yaw': unwrapped 2 angle wrap\(s\)"):
        rec = Recording.from_array(np.column_stack([wrapped_deg, np.zeros_like(t)]), time_s=t, joint_names=("yaw", "z"), unit="deg")
    np.testing.assert_allclose(rec.angles_deg[:, 0], true_deg, atol=1e-9)
    assert len(rec.notes) == 1 and "'yaw'" in rec.notes[0]
    # an already unwrapped recording is not reported again when it is rebuilt
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        again = rec.select(["yaw"])
    assert again.notes == rec.notes


def test_spike_reported_not_repaired():
    q = np.zeros((30, 1))
    q[15:, 0] = np.deg2rad(25.0)  # a 25 deg step in one frame at 100 Hz = 2500 deg/s
    with pytest.warns(RecordingWarning, match=r"1 step\(s\) faster than 2000 deg/s \(largest \+25\.0 deg between samples 14 and 15"):
        rec = Recording.from_array(q, rate_hz=RATE_HZ, joint_names=("a",))
    assert rec.angles_rad[15, 0] == pytest.approx(np.deg2rad(25.0))


def test_no_warning_for_smooth_data():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        rec = _rec()
    assert rec.notes == ()


# --- select / resample ----------------------------------------------------------------------------------------
def test_select_orders_columns():
    rec = _rec(d=3)
    sub = rec.select(["j2", "j0"])
    assert sub.joint_names == ("j2", "j0")
    np.testing.assert_array_equal(sub.angles_rad, rec.angles_rad[:, [2, 0]])


def test_select_unknown_lists_available():
    with pytest.raises(RecordingError, match=r"unknown joint name\(s\) 'elbow'; available: j0, j1"):
        _rec().select(["elbow"])


def test_resample_cubic_exact_on_cubic():
    t = np.arange(40) / 30.0
    q = (0.3 * t**3 - t**2 + 0.5 * t + 0.1)[:, None]
    rec = Recording.from_array(q, time_s=t, joint_names=("a",))
    out = rec.resample(100.0)
    tt = out.time_s
    assert out.rate_hz == pytest.approx(100.0)
    assert tt[0] == t[0] and tt[-1] <= t[-1] + 1e-12
    assert len(tt) == int(np.floor((t[-1] - t[0]) * 100 + 1e-9)) + 1
    np.testing.assert_allclose(out.angles_rad[:, 0], 0.3 * tt**3 - tt**2 + 0.5 * tt + 0.1, atol=ATOL_SPLINE_CUBIC)
    assert "resampled from 30 Hz to 100 Hz (cubic)" in out.notes[-1]


def test_resample_linear_never_overshoots():
    q = np.repeat([0.0, 1.0, 0.0, 1.0], 5)[:, None]
    rec = Recording.from_array(q, rate_hz=10.0, joint_names=("a",))
    lin = rec.resample(97.0, method="linear")
    assert lin.angles_rad.min() >= 0.0 and lin.angles_rad.max() <= 1.0
    cub = rec.resample(97.0, method="cubic")
    assert cub.angles_rad.max() > 1.0  # the cubic spline overshoots a step: why 'linear' exists


def test_resample_bad_arguments():
    with pytest.raises(RecordingError, match="positive finite"):
        _rec().resample(0.0)
    with pytest.raises(RecordingError, match="unknown resampling method 'nearest'"):
        _rec().resample(50.0, method="nearest")


# --- CSV ------------------------------------------------------------------------------------------------------
# |steps| < pi: no sample-to-sample wrap, so random data do not unwrap into many turns (the wrap is the example)
finite_angles = st.floats(min_value=-1.55, max_value=1.55, allow_nan=False, allow_infinity=False)
_UNWRAPS_PAST_7_RAD = np.full((10, 1), -5.0)
_UNWRAPS_PAST_7_RAD[1, 0] = -1.0  # -5 -> -1 is a wrap: unwrapped to -1 - 2*pi = -7.28 rad, then back to -5


@given(q=hnp.arrays(np.float64, hnp.array_shapes(min_dims=2, max_dims=2, min_side=10, max_side=40), elements=finite_angles))
@example(q=np.full((10, 1), 0.1))
@example(q=np.full((10, 2), -0.0))
@example(q=_UNWRAPS_PAST_7_RAD)
def test_csv_round_trip_is_bit_exact(tmp_path_factory, q):
    q = q[:, :5]
    t = 0.1 + np.arange(q.shape[0]) / 3.0  # times not exactly representable in binary
    names = tuple(f"dof{j}" for j in range(q.shape[1]))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RecordingWarning)
        rec = Recording.from_array(q, time_s=t, joint_names=names)
        path = write_csv(tmp_path_factory.mktemp("csv") / "r.csv", rec)
        back = read_csv(path)
    assert back.joint_names == names
    np.testing.assert_array_equal(back.time_s, rec.time_s)
    np.testing.assert_array_equal(back.angles_rad, rec.angles_rad)
    assert back.sha256() == rec.sha256()


def test_csv_degrees_and_rate(tmp_path):
    rec = _rec()
    p = write_csv(tmp_path / "deg.csv", rec, unit="deg")
    back = read_csv(p, unit="deg")
    np.testing.assert_allclose(back.angles_rad, rec.angles_rad, rtol=0, atol=1e-15)
    with pytest.raises(RecordingError, match=r"deg\.csv: column 'j0' spans 26\.96, .*unit='deg'"):
        read_csv(p)  # degrees read as radians
    p2 = tmp_path / "norate.csv"
    p2.write_text("a,b\n" + "".join(f"{0.01 * k},{-0.02 * k}\n" for k in range(20)))
    with pytest.raises(RecordingError, match=r"norate\.csv: no 'time' column; pass rate_hz"):
        read_csv(p2)
    r = read_csv(p2, rate_hz=50.0)
    assert r.rate_hz == pytest.approx(50.0) and r.joint_names == ("a", "b")
    assert read_csv(p2, rate_hz=50.0, joints=["b"]).joint_names == ("b",)
    with pytest.raises(RecordingError, match=r"no column\(s\) 'c'; available: a, b"):
        read_csv(p2, rate_hz=50.0, joints=["c"])


def test_csv_rate_disagreeing_with_time(tmp_path):
    p = write_csv(tmp_path / "r.csv", _rec())
    with pytest.raises(RecordingError, match=r"rate_hz=30 disagrees with the file's time column \(100 Hz\)"):
        read_csv(p, rate_hz=30.0)


def test_csv_non_numeric_cell_named(tmp_path):
    lines = ["time,x,y"] + [f"{k / 100},{k * 0.01},0.0" for k in range(20)]
    lines[12] = "0.11,abc,0.0"  # lines[0] is the header (file line 1), so this is file line 13
    p = tmp_path / "bad.csv"
    p.write_text("\n".join(lines) + "\n")
    with pytest.raises(RecordingError, match=r"bad\.csv: non-numeric cell 'abc' at line 13 column 'x'"):
        read_csv(p)


def test_csv_empty_cell_and_ragged_row(tmp_path):
    body = [f"{k / 100},{k * 0.01}" for k in range(20)]
    p = tmp_path / "empty.csv"
    p.write_text("time,x\n" + "\n".join(body[:5] + ["0.05,"] + body[6:]) + "\n")
    with pytest.raises(RecordingError, match=r"an empty cell at line 7 column 'x'"):
        read_csv(p)
    p = tmp_path / "ragged.csv"
    p.write_text("time,x\n" + "\n".join(body[:3] + ["0.03,1,2"] + body[4:]) + "\n")
    with pytest.raises(RecordingError, match=r"line 5 has 3 cells but the header has 2 columns"):
        read_csv(p)


def test_csv_nan_cells_named_by_line(tmp_path):
    body = [f"{k / 100},{'nan' if 40 <= k <= 51 else k * 0.001}" for k in range(60)]
    p = tmp_path / "nan.csv"
    p.write_text("time,elbow\n" + "\n".join(body) + "\n")
    with pytest.raises(RecordingError, match=r"nan\.csv: column 'elbow' has 12 NaN/inf values \(lines 42-53\)"):
        read_csv(p)


def test_csv_header_problems(tmp_path):
    p = tmp_path / "dup.csv"
    p.write_text("time,a,a\n" + "".join(f"{k},0,0\n" for k in range(12)))
    with pytest.raises(RecordingError, match=r"column name 'a' appears twice"):
        read_csv(p)
    p = tmp_path / "bom.csv"
    p.write_bytes("\ufefftime,a\n".encode() + "".join(f"{k / 10},0\n" for k in range(12)).encode())
    assert read_table(p).header == ("time", "a")
    with pytest.raises(RecordingError, match="file not found"):
        read_csv(tmp_path / "missing.csv")


def test_csv_time_errors_carry_file_and_line_hint(tmp_path):
    p = tmp_path / "t.csv"
    p.write_text("time,a\n" + "".join(f"{min(k, 5) / 100},0\n" for k in range(12)))
    with pytest.raises(RecordingError, match=r"t\.csv: time_s must be strictly increasing.*file line k \+ 2"):
        read_csv(p)


def test_write_named_columns_for_run_logs(tmp_path):
    t = np.arange(42) / 420.0
    cols = {
        "right_elbow_flexion.desired": np.sin(t),
        "right_elbow_flexion.real": np.sin(t) + 1e-3,
        "right_elbow_flexion.torque": 12.5 * np.cos(t),  # N m, not an angle
    }
    p = write_csv(tmp_path / "RUN.csv", cols, time_s=t)
    table = read_table(p)
    assert table.header == ("time", *cols)
    np.testing.assert_array_equal(table.values[:, 0], t)
    for j, v in enumerate(cols.values(), start=1):
        np.testing.assert_array_equal(table.values[:, j], v)
    rec = read_csv(p, joints=["right_elbow_flexion.real"])
    np.testing.assert_array_equal(rec.angles_rad[:, 0], cols["right_elbow_flexion.real"])


@pytest.mark.parametrize(
    "cols, time_s, pattern",
    [
        ({"a": np.zeros(5)}, None, "needs time_s"),
        ({"a": np.zeros(4)}, np.arange(5.0), r"column 'a' has shape \(4,\)"),
        ({"a,b": np.zeros(5)}, np.arange(5.0), "must not contain commas"),
        ({"time": np.zeros(5)}, np.arange(5.0), "reserved for the time column"),
        ({"a": np.array([0, 1, np.nan, 3, 4.0])}, np.arange(5.0), r"column 'a' has 1 NaN/inf values \(rows 2"),
        ({}, np.arange(5.0), "no columns to write"),
    ],
)
def test_write_csv_errors(tmp_path, cols, time_s, pattern):
    with pytest.raises(RecordingError, match=pattern):
        write_csv(tmp_path / "x.csv", cols, time_s=time_s)
