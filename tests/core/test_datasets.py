"""Dataset loaders (tfs.datasets) on the bundled files, on synthetic files, and on the full datasets."""

from __future__ import annotations

import gzip
import hashlib
import shutil
import warnings
from pathlib import Path

import numpy as np
import pytest
from tests.support import PROJECT_ROOT

from tfs.datasets import (
    BUNDLED,
    BUNDLED_DEFAULT,
    UE_ADL_COLUMNS,
    UI_PRMD_TRAINER_JOINTS,
    UeAdlInfo,
    UiPrmdInfo,
    arm_recording_files,
    bundled,
    iter_arm_recordings,
    load_recording,
    load_recording_for,
    load_ue_adl,
    load_ui_prmd,
)
from tfs.io_csv import write_csv
from tfs.recording import ARM_DOFS_LEFT, ARM_DOFS_RIGHT, MissingJointsError, RecordingError, RecordingWarning

UE_ADL_HEADER = (
    "Finger Velocity,Scap_X,Scap_Y,Scap_Z,Shoulder horiz abd-adduction,Shoulder flexion-extension,"
    "Shoulder internal-external rotation,elbow flexion-extension,forearm pronation-supination,"
    "wrist flexion-extension,wrist radial-ulnar deviation"
)
DATA_README = PROJECT_ROOT / "tfs" / "data" / "README.md"


# --- bundled files (always available) ---------------------------------------------------------------------------
def test_bundled_files_exist_and_match_readme_digests():
    readme = DATA_README.read_text()
    for name in BUNDLED:
        path = bundled(name)
        digest = hashlib.sha256(path.read_bytes()).hexdigest()
        assert f"{digest}  {name}" in readme, f"{name}: digest not in tfs/data/README.md (file modified?)"
    assert (DATA_README.parent / "LICENSE.ue-adl").read_text().startswith("MIT License")
    assert sum(bundled(n).stat().st_size for n in BUNDLED) < 400_000


def test_bundled_unknown_name_lists_available():
    with pytest.raises(RecordingError, match=r"no bundled recording 'x\.csv'; bundled: ADL007DR2angles\.csv"):
        bundled("x.csv")


def test_bundled_default_is_multiphase_drinking():
    rec = load_recording(bundled())
    assert bundled() == bundled(BUNDLED_DEFAULT)
    assert rec.joint_names == ARM_DOFS_RIGHT
    assert rec.info == UeAdlInfo(participant="ADL007", task="D", task_name="drinking", side="R", trial=2)
    assert rec.angles_rad.shape == (560, 4) and rec.rate_hz == pytest.approx(100.0)
    # three interior near-zero-velocity points between the four phases
    speed = np.linalg.norm(np.gradient(rec.angles_deg, rec.time_s, axis=0), axis=1)
    for frame in (109, 306, 491):
        assert speed[frame] < 0.03 * speed.max()
    assert speed[200] > 0.3 * speed.max() and speed[400] > 0.3 * speed.max()


def test_bundled_ue_adl_values_are_degrees_converted():
    path = bundled("ADL007FR1angles.csv")
    first = path.read_text(encoding="utf-8-sig").splitlines()[1].split(",")
    rec = load_ue_adl(path)
    header = UE_ADL_HEADER.split(",")
    for j, key in enumerate(("shoulder_flexion", "shoulder_abduction", "shoulder_rotation", "elbow_flexion")):
        expected = np.deg2rad(float(first[header.index(UE_ADL_COLUMNS[key])]))
        assert rec.angles_rad[0, j] == pytest.approx(expected, rel=1e-15)
    # reach forward: the elbow extends by about 65 deg
    assert 55 < rec.angles_deg[0, 3] - rec.angles_deg[:, 3].min() < 75


def test_bundled_ui_prmd_pair():
    ok = load_recording(bundled("m07_s01_e01_angles.txt.gz"))
    bad = load_recording(bundled("m07_s01_e01_angles_inc.txt.gz"))
    assert ok.info == UiPrmdInfo(
        movement="m07", movement_name="standing shoulder abduction", subject="s01", episode=1, correct=True,
        sensor="vicon", side="R",
    )  # fmt: skip
    assert bad.info.correct is False
    assert ok.angles_rad.shape == (229, 4) and ok.joint_names == ARM_DOFS_RIGHT
    raw = np.loadtxt(bundled("m07_s01_e01_angles.txt.gz"), delimiter=",")
    np.testing.assert_allclose(ok.angles_deg, raw[:, [84, 85, 86, 90]], rtol=1e-14)
    full = load_ui_prmd(bundled("m07_s01_e01_angles.txt.gz"), all_columns=True)
    assert full.n_dofs == 117 and full.joint_names[84:87] == ("right_shoulder.Y", "right_shoulder.X", "right_shoulder.Z")
    assert full.joint_names[90] == "right_elbow.Y"
    left = load_ui_prmd(bundled("m07_s01_e01_angles.txt.gz"), side="L")
    assert left.joint_names == ARM_DOFS_LEFT
    np.testing.assert_allclose(left.angles_deg, raw[:, [81, 82, 83, 87]], rtol=1e-14)


def test_load_recording_joints_and_unit_checks():
    rec = load_recording(bundled(), joints=["right_elbow_flexion"])
    assert rec.joint_names == ("right_elbow_flexion",)
    with pytest.raises(RecordingError, match=r"ue-adl files are in degrees; unit='rad' cannot apply"):
        load_recording(bundled(), unit="rad")
    with pytest.raises(RecordingError, match=r"sampled at 100 Hz; rate_hz=30 cannot apply"):
        load_recording(bundled(), rate_hz=30.0)
    with pytest.raises(RecordingError, match="unknown format 'bvh'"):
        load_recording(bundled(), format="bvh")


# --- synthetic files --------------------------------------------------------------------------------------------
def _ue_adl_file(path: Path, n: int = 30, bom: bool = False) -> Path:
    rows = [",".join(f"{(j + 1) * np.sin(k / 20):.6f}" for j in range(11)) for k in range(n)]
    text = UE_ADL_HEADER + "\n" + "\n".join(rows) + "\n"
    path.write_bytes(("\ufeff" if bom else "").encode() + text.encode())
    return path


def test_ue_adl_bom_side_and_metadata(tmp_path):
    p = _ue_adl_file(tmp_path / "ADL003CL4angles.csv", bom=True)
    rec = load_recording(p)
    assert rec.joint_names == ARM_DOFS_LEFT
    assert rec.info == UeAdlInfo(participant="ADL003", task="C", task_name="comb hair", side="L", trial=4)
    # elbow flexion-extension is column 7: (7 + 1) * sin(k / 20) degrees
    np.testing.assert_allclose(rec.angles_deg[:, 3], 8 * np.sin(np.arange(30) / 20), atol=1e-6)


def test_ue_adl_side_from_argument_or_error(tmp_path):
    p = _ue_adl_file(tmp_path / "trial.csv")
    with pytest.raises(RecordingError, match=r"cannot tell the side from the file name.*side='R'"):
        load_ue_adl(p)
    assert load_ue_adl(p, side="right").joint_names == ARM_DOFS_RIGHT
    q = _ue_adl_file(tmp_path / "ADL001FR1angles.csv")
    with pytest.raises(RecordingError, match=r"side='L' contradicts the file name, which says 'R'"):
        load_ue_adl(q, side="L")


def test_ue_adl_auto_detected_by_header_needs_side(tmp_path):
    p = _ue_adl_file(tmp_path / "trial.csv")
    with pytest.raises(RecordingError, match="cannot tell the side"):
        load_recording(p)


def test_ue_adl_missing_column(tmp_path):
    p = tmp_path / "ADL001FR1angles.csv"
    p.write_text("Finger Velocity,Shoulder flexion-extension\n" + "".join(f"{k},{k}\n" for k in range(20)))
    with pytest.raises(RecordingError, match=r"not a UE-ADL angle file: missing column\(s\) 'Shoulder horiz"):
        load_ue_adl(p)


def _ui_prmd_file(path: Path, data: np.ndarray) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    with gzip.open(path, "wt") as fh:
        np.savetxt(fh, data, delimiter=",", fmt="%.6f")
    return path


def test_ui_prmd_kinect_detected_and_incorrect_folder(tmp_path):
    data = np.tile(np.linspace(1, 30, 40)[:, None], (1, 66))
    p = _ui_prmd_file(tmp_path / "Incorrect Segmented Movements" / "m09_s02_e03_angles.txt.gz", data)
    rec = load_ui_prmd(p)
    assert rec.info.sensor == "kinect" and rec.rate_hz == pytest.approx(30.0)
    assert rec.info.correct is False and rec.info.movement == "m09" and rec.info.episode == 3
    full = load_ui_prmd(p, all_columns=True)
    assert full.joint_names[33] == "right_upper_arm.c0" and full.joint_names[36] == "right_forearm.c0"


def test_ui_prmd_wrong_column_count(tmp_path):
    p = _ui_prmd_file(tmp_path / "m07_s01_e01_angles.txt.gz", np.zeros((20, 50)))
    with pytest.raises(RecordingError, match=r"50 columns; a UI-PRMD angle file has 117 \(Vicon.*or 66 \(Kinect"):
        load_ui_prmd(p)


def test_ui_prmd_wrap_unwrapped(tmp_path):
    t = np.arange(100) / 100
    data = np.zeros((100, 117))
    true = 170 + 30 * np.sin(np.pi * t)
    data[:, 85] = (true + 180) % 360 - 180  # right shoulder X wraps at +180
    p = _ui_prmd_file(tmp_path / "m07_s01_e01_angles.txt.gz", data)
    with pytest.warns(RecordingWarning, match=r"'right_shoulder_abduction': unwrapped 2 angle wrap"):
        rec = load_ui_prmd(p)
    np.testing.assert_allclose(rec.angles_deg[:, 1], true, atol=1e-5)


def test_ui_prmd_dropouts_trimmed_or_refused(tmp_path):
    data = np.tile(np.linspace(10, 40, 60)[:, None], (1, 117))
    data[:7, [84, 85, 86, 90]] = 0.0
    p = _ui_prmd_file(tmp_path / "a" / "m10_s01_e01_angles.txt.gz", data)
    with pytest.warns(RecordingWarning, match=r"cut 7 leading and 0 trailing dropout frame"):
        rec = load_ui_prmd(p)
    assert rec.n_samples == 53 and rec.time_s[0] * rec.rate_hz == pytest.approx(7)  # first kept frame
    data[30:33, [84, 85, 86, 90]] = 0.0
    p = _ui_prmd_file(tmp_path / "b" / "m10_s01_e01_angles.txt.gz", data)
    with pytest.raises(RecordingError, match=r"exactly 0 \(a tracking dropout\) in interior frames 30-32"):
        load_ui_prmd(p)


def test_ui_prmd_named_columns(tmp_path):
    t = np.linspace(0.0, 1.0, 50)[:, None]
    data = np.arange(117)[None, :] + 10 * t  # column j holds j + 10 t deg: which column was read is visible
    p = _ui_prmd_file(tmp_path / "m09_s01_e01_angles.txt.gz", data)
    rec = load_ui_prmd(p, joints=["thorax.Z", "right_elbow_flexion", "thorax.Y"])
    assert rec.joint_names == ("thorax.Z", "right_elbow_flexion", "thorax.Y")
    np.testing.assert_allclose(rec.angles_deg[0], [23, 90, 21], atol=1e-6)
    rec = load_recording(p, joints=UI_PRMD_TRAINER_JOINTS["R"])  # load_recording passes the names on
    assert rec.joint_names == UI_PRMD_TRAINER_JOINTS["R"]
    np.testing.assert_allclose(rec.angles_deg[0], [84, 85, 86, 90, 21, 22, 23], atol=1e-6)
    with pytest.raises(MissingJointsError, match=r"no column\(s\) 'thorax\.Q' in a UI-PRMD vicon file.*<joint>\.<axis>"):
        load_ui_prmd(p, joints=["right_elbow_flexion", "thorax.Q"])
    with pytest.raises(RecordingError, match="lists a column twice"):
        load_ui_prmd(p, joints=["thorax.Y", "thorax.Y"])
    with pytest.raises(RecordingError, match="not both"):
        load_ui_prmd(p, joints=["thorax.Y"], all_columns=True)
    # a file without the asked-for columns is loaded as it is for a comparison, which then names what is missing
    assert load_recording_for(p, ["thorax.Y", "pelvis.W"]).joint_names == ARM_DOFS_RIGHT
    assert load_recording_for(p, ["thorax.X"]).joint_names == ("thorax.X",)


def test_ui_prmd_dropout_of_one_joint_is_trimmed(tmp_path):
    # the Vicon export zeroes a lost segment: the thorax alone is 0 in the first frames of some files
    data = np.tile(np.linspace(10, 40, 60)[:, None], (1, 117))
    data[:5, 21:24] = 0.0
    p = _ui_prmd_file(tmp_path / "a" / "m07_s01_e01_angles.txt.gz", data)
    assert load_ui_prmd(p).n_samples == 60  # the arm alone has no dropout
    with pytest.warns(RecordingWarning, match=r"cut 5 leading and 0 trailing dropout frame"):
        rec = load_ui_prmd(p, joints=UI_PRMD_TRAINER_JOINTS["R"])
    assert rec.n_samples == 55 and rec.angles_deg[:, 4:].min() > 0
    data[20:22, 22] = 0.0  # one axis of the thorax at 0 is a value, not a dropout
    data[40:42, 21:24] = 0.0
    p = _ui_prmd_file(tmp_path / "b" / "m07_s01_e01_angles.txt.gz", data)
    with pytest.raises(RecordingError, match=r"exactly 0 \(a tracking dropout\) in interior frames 40-41"):
        load_ui_prmd(p, joints=UI_PRMD_TRAINER_JOINTS["R"])


def test_npy_and_npz(tmp_path):
    q = np.deg2rad(np.linspace(0, 20, 30))[:, None] * [1.0, -1.0]
    np.save(tmp_path / "a.npy", q)
    with pytest.raises(RecordingError, match=r"carries no joint names; pass joints"):
        load_recording(tmp_path / "a.npy", rate_hz=50.0)
    with pytest.raises(RecordingError, match=r"carries no time; pass rate_hz"):
        load_recording(tmp_path / "a.npy", joints=["x", "y"])
    rec = load_recording(tmp_path / "a.npy", joints=["x", "y"], rate_hz=50.0)
    np.testing.assert_array_equal(rec.angles_rad, q)
    np.savez(tmp_path / "b.npz", angles=q, time_s=np.arange(30) / 20.0, joint_names=np.array(["x", "y"]))
    rec = load_recording(tmp_path / "b.npz")
    assert rec.joint_names == ("x", "y") and rec.rate_hz == pytest.approx(20.0)


def test_csv_dispatch(tmp_path):
    rec = load_recording(bundled("ADL007FR1angles.csv"))
    p = write_csv(tmp_path / "mine.csv", rec)
    back = load_recording(p)
    assert back == rec


# --- the full datasets ------------------------------------------------------------------------------------------
def test_every_benchmark_recording_loads(shared_data):
    files = arm_recording_files(shared_data)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        loaded = list(iter_arm_recordings(shared_data))
    skipped = [str(w.message) for w in caught if str(w.message).startswith("skipped ")]
    # the one known invalid file: a single frame
    assert len(skipped) == 1 and "m10_s05_e09_angles_inc.txt.gz" in skipped[0] and "only 1 samples" in skipped[0]
    assert len(loaded) == len(files) - 1 == 719
    by_set = {"ue-adl": 0, "ui-prmd": 0}
    for rel, rec in loaded:
        by_set[rec.info.dataset] += 1
        assert rec.angles_rad.shape == (rec.n_samples, 4) and rec.n_samples >= 10, rel
        assert np.isfinite(rec.angles_rad).all()
        assert rec.rate_hz == pytest.approx(100.0)
        expected = ARM_DOFS_LEFT if rec.info.side == "L" else ARM_DOFS_RIGHT
        assert rec.joint_names == expected, rel
    assert by_set == {"ue-adl": 320, "ui-prmd": 399}


def test_no_movement_recording_loads(shared_data):
    for folder, suffix in (("Segmented Movements", ""), ("Incorrect Segmented Movements", "_inc")):
        p = shared_data / "ui-prmd" / folder / "Vicon" / "Angles" / f"m10_s05_e01_angles{suffix}.txt.gz"
        rec = load_ui_prmd(p)
        assert np.ptp(rec.angles_rad, axis=0).max() == 0.0
        assert any("no movement" in n for n in rec.notes)


def test_real_arm_columns_have_no_euler_wrap_but_dropouts_are_cut(shared_data):
    # Measured: no right-arm column (84, 85, 86, 90) of any UI-PRMD Vicon m07-m10 file jumps by > 180 deg between
    # frames; the jumps above 180 deg elsewhere (e.g. column 116 of m08_s01_e10_inc, 134.4 -> -50.7) are Euler
    # branch flips or dropouts, not +-180 wraps. The arm's large steps are dropout frames coded as 0.
    for f in arm_recording_files(shared_data):
        if f.suffix == ".gz":
            raw = np.loadtxt(f, delimiter=",", ndmin=2)[:, [84, 85, 86, 90]]
            assert raw.shape[0] < 2 or np.abs(np.diff(raw, axis=0)).max() < 180.0, f.name
    p = shared_data / "ui-prmd" / "Segmented Movements" / "Vicon" / "Angles" / "m10_s02_e01_angles.txt.gz"
    raw = np.loadtxt(p, delimiter=",")[:, [84, 85, 86, 90]]
    assert (raw[:48] == 0).all() and np.abs(np.diff(raw, axis=0)).max() * 100 > 3000  # deg/s, the dropout step
    with pytest.warns(RecordingWarning, match="cut 48 leading and 0 trailing dropout frame"):
        arm = load_ui_prmd(p)
    speed = np.abs(np.diff(arm.angles_deg, axis=0)) * arm.rate_hz
    assert arm.time_s[0] * arm.rate_hz == pytest.approx(48) and speed.max() < 1000.0  # frame 48 first


def test_real_thorax_dropouts_are_cut(shared_data):
    # Measured: the thorax alone (not the arm) is 0 in the first 9-63 frames of 7 Vicon m07-m10 files and the last
    # 3 of m08_s05_e10 (e.g. the first 9 of m07_s03_e01, then a 19.8 deg step to its posture); they are cut, and
    # no thorax step above 5 deg between frames remains.
    steps = []
    for f in arm_recording_files(shared_data):
        if f.suffix == ".gz":
            try:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    rec = load_ui_prmd(f, joints=UI_PRMD_TRAINER_JOINTS["R"])
            except RecordingError:
                continue  # m10_s05_e09_inc: one frame
            if rec.n_samples > 1:
                steps.append(np.abs(np.diff(rec.angles_deg[:, 4:], axis=0)).max())
    assert len(steps) > 390 and max(steps) < 5.0
    p = shared_data / "ui-prmd" / "Segmented Movements" / "Vicon" / "Angles" / "m07_s03_e01_angles.txt.gz"
    assert (np.loadtxt(p, delimiter=",")[:9, 21:24] == 0).all()
    with pytest.warns(RecordingWarning, match="cut 9 leading"):
        rec = load_ui_prmd(p, joints=UI_PRMD_TRAINER_JOINTS["R"])
    assert rec.time_s[0] * rec.rate_hz == pytest.approx(9)  # frame 9 is the first kept


def test_real_branch_flip_is_reported_after_unwrap(shared_data):
    p = shared_data / "ui-prmd" / "Incorrect Segmented Movements" / "Vicon" / "Angles" / "m08_s01_e10_angles_inc.txt.gz"
    with pytest.warns(RecordingWarning, match=r"'right_hand\.Z': unwrapped 1 angle wrap.*1 jump\(s\) > 90 deg remain"):
        load_ui_prmd(p, all_columns=True)


def test_real_spike_is_reported(shared_data):
    p = shared_data / "ui-prmd" / "Incorrect Segmented Movements" / "Vicon" / "Angles" / "m08_s01_e08_angles_inc.txt.gz"
    with pytest.warns(RecordingWarning, match=r"'right_shoulder_rotation': 1 step\(s\) faster than 2000 deg/s"):
        rec = load_ui_prmd(p)
    assert len(rec.notes) == 1


def test_iter_requires_a_dataset(tmp_path):
    with pytest.raises(RecordingError, match="no UE-ADL or UI-PRMD Vicon arm recordings found"):
        next(iter_arm_recordings(tmp_path))


def test_iter_skip_invalid_false_raises(tmp_path):
    src = bundled("m07_s01_e01_angles.txt.gz")
    folder = tmp_path / "ui-prmd" / "Segmented Movements" / "Vicon" / "Angles"
    folder.mkdir(parents=True)
    shutil.copy(src, folder / src.name)
    _ui_prmd_file(folder / "m08_s01_e01_angles.txt.gz", np.zeros((1, 117)))
    with pytest.warns(RecordingWarning, match="skipped ui-prmd/Segmented Movements/Vicon/Angles/m08_s01_e01"):
        got = list(iter_arm_recordings(tmp_path))
    assert [rel for rel, _ in got] == ["ui-prmd/Segmented Movements/Vicon/Angles/m07_s01_e01_angles.txt.gz"]
    with pytest.raises(RecordingError, match="only 1 samples"):
        list(iter_arm_recordings(tmp_path, skip_invalid=False))
