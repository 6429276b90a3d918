"""Virtual Trainer on held-out people: calibrated probability, "none of these", normalisations (tfs.trainer)."""

import json
import warnings
from dataclasses import replace

import numpy as np
import pytest

from tfs import trainer as T
from tfs.app.main import main
from tfs.datasets import bundled, load_recording
from tfs.recording import Recording


def test_roc_auc_ece_and_reliability_curve_on_known_values():
    assert T.roc_auc([1.0, 2.0, 3.0, 4.0], [False, False, True, True]) == 1.0
    assert T.roc_auc([1.0, 1.0], [False, True]) == 0.5
    assert np.isnan(T.roc_auc([1.0, 2.0], [True, True]))
    p = np.array([0.05, 0.05, 0.95, 0.95])
    y = np.array([False, False, True, True])
    # bins [0, 0.1) and [0.9, 1]: |0.05 - 0| and |0.95 - 1|, each half the executions
    assert T.expected_calibration_error(p, y) == pytest.approx(0.05)
    curve = T.reliability_curve(p, y)
    assert [c["n"] for c in curve] == [2, 2] and curve[1]["fraction_incorrect"] == 1.0
    assert T.expected_calibration_error(np.full(4, 0.5), y) == pytest.approx(0.0)


def test_platt_scaling_recovers_a_known_logistic_law():
    rng = np.random.default_rng(3)
    x = rng.normal(0.0, 2.0, 4000)
    y = rng.random(x.size) < 1 / (1 + np.exp(-(1.5 * x - 0.5)))
    a, b = T.fit_probability(x, y)
    assert a == pytest.approx(1.5, rel=0.1) and b == pytest.approx(-0.5, abs=0.15)
    ref = replace(T.make_reference([load_recording(bundled("m07_s01_e01_angles.txt.gz"))]), probability=(a, b))
    assert T.probability_incorrect(ref, 0.0) == pytest.approx(1 / (1 + np.exp(-b)))
    assert T.fit_probability([0.0, 1.0], [False, True]) is None  # too few of each label


def test_folds_leave_one_person_out_or_split_by_index():
    masks = T.calibration.folds(["a", "b", "a", "c"])
    assert [m.tolist() for m in masks] == [[True, False, True, False], [False, True, False, False],
                                           [False, False, False, True]]
    masks = T.calibration.folds(["a"] * 5)
    assert len(masks) == 3 and np.all(np.sum(masks, axis=0) == 1)


def _bundled_pair():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return (load_recording(bundled("m07_s01_e01_angles.txt.gz")),
                load_recording(bundled("m07_s01_e01_angles_inc.txt.gz")))


def test_normalisations_remove_speed_posture_and_range():
    c, _ = _bundled_pair()
    f = T.features(c, 2)
    slow = Recording(time_s=c.time_s * 1.4, joint_names=c.joint_names, angles_rad=c.angles_rad)
    offset = Recording(time_s=c.time_s, joint_names=c.joint_names, angles_rad=c.angles_rad + 0.2)
    small = Recording(time_s=c.time_s, joint_names=c.joint_names, angles_rad=0.6 * c.angles_rad)
    fs, fo, fr = T.features(slow, 2), T.features(offset, 2), T.features(small, 2)
    plain = T.DEFAULT_TRAINER
    speed = replace(plain, speed_free=True)
    posture = replace(plain, posture_free=True)
    rng = replace(plain, range_free=True)
    assert not np.allclose(fs.vector(plain)["timing"], f.vector(plain)["timing"])
    np.testing.assert_allclose(fs.vector(speed)["timing"], f.vector(speed)["timing"], atol=1e-9)
    assert not np.allclose(fo.vector(plain)["start"], f.vector(plain)["start"])
    np.testing.assert_allclose(fo.vector(posture)["start"], 0.0)
    np.testing.assert_allclose(fr.vector(rng)["amplitude"], f.vector(rng)["amplitude"], atol=1e-9)
    np.testing.assert_allclose(fr.vector(rng)["shape"], f.vector(rng)["shape"], atol=1e-9)
    with pytest.raises(T.TrainerError, match="speed_free must be true or false"):
        T.TrainerSettings(speed_free=1)


@pytest.fixture(scope="module")
def calibrated(shared_data, tmp_path_factory):
    """m07 and m08 references over the arm from s02-s05 (episodes 1-5, correct and incorrect), calibrated."""
    from tfs.datasets import load_ui_prmd

    base = shared_data / "ui-prmd"
    out = tmp_path_factory.mktemp("refs")
    refs = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for m in ("m07", "m08"):
            recs = [load_ui_prmd(f) for folder in ("Segmented Movements", "Incorrect Segmented Movements")
                    for f in sorted((base / folder / "Vicon" / "Angles").glob(f"{m}_s0[2-5]_e0[1-5]_*"))]
            refs[m] = T.make_reference([r for r in recs if r.info.correct],
                                       incorrect=[r for r in recs if not r.info.correct], name=m)
            T.save_reference(refs[m], out / f"{m}.json")
        squat = load_ui_prmd(base / "Segmented Movements" / "Vicon" / "Angles" / "m01_s01_e01_angles.txt.gz")
        later = load_ui_prmd(base / "Segmented Movements" / "Vicon" / "Angles" / "m07_s02_e06_angles.txt.gz")
    return refs, out, squat, later


def test_reference_is_calibrated_on_held_out_people(calibrated):
    refs, folder, _, _ = calibrated
    ref = refs["m07"]
    assert ref.probability is not None and ref.probability[0] > 0  # a larger deviation: more likely incorrect
    assert set(ref.accept) == set(T.MATCH_GROUPS) and all(v > 0 for v in ref.accept.values())
    loaded = T.load_reference(folder / "m07.json")
    assert loaded.probability == pytest.approx(ref.probability) and loaded.accept == pytest.approx(ref.accept)
    c, i = _bundled_pair()  # s01: a person the reference never saw
    pc, pi = T.compare(ref, c).probability_incorrect, T.compare(ref, i).probability_incorrect
    assert 0 < pc < pi < 1
    assert T.make_reference([c]).probability is None  # one demonstration: nothing held out


def test_none_of_these_names_the_nearest_guess(calibrated, capsys):
    refs, folder, squat, later = calibrated
    found = T.classify(later, list(refs.values()))  # a later repetition, not among the demonstrations
    assert found.reference.name == "m07" and found.matches
    other = T.classify(squat, list(refs.values()))
    assert not other.matches
    assert main(["classify", str(squat.source), "--references", str(folder), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["exercise"] is None and out["nearest"] == other.reference.name and out["matches"] is False
    assert main(["classify", str(squat.source), "--references", str(folder)]) == 0
    assert "none of these references; the nearest is" in capsys.readouterr().out
    with pytest.raises(T.TrainerError, match="'m07'.*closest to reference.*none of these"):
        T.compare(refs["m07"], squat, references=list(refs.values()))
    assert main(["compare", str(folder / "m07.json"), str(squat.source), "--references", str(folder)]) == 1
    assert "none of these" in capsys.readouterr().err


def test_compare_prints_the_probability(calibrated, capsys):
    _, folder, _, _ = calibrated
    _, i = _bundled_pair()
    assert main(["compare", str(folder / "m07.json"), str(i.source), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert 0 < out["probability_incorrect"] < 1 and "matches" in out
    assert main(["compare", str(folder / "m07.json"), str(i.source)]) == 0
    assert "probability incorrect" in capsys.readouterr().out


def test_too_short_a_recording_is_refused_with_the_guess(calibrated):
    refs, _, _, later = calibrated
    short = Recording(time_s=later.time_s[:40], joint_names=later.joint_names, angles_rad=later.angles_rad[:40],
                      source="short.csv")
    with pytest.raises(T.TrainerError, match="short.csv: .*too short.*none of the references can be compared"):
        T.compare(refs["m07"], short, references=list(refs.values()))


OFFSET = 0.6
"""Start-posture offset of the demonstration started at the other end, in units of its way out."""


def test_one_person_in_three_started_at_the_other_end_keeps_the_cycle():
    c, _ = _bundled_pair()
    f = T.features(c, 2)
    k = int(round(f.cuts_s[1] * c.rate_hz))
    out = c.angles_rad[:k + 1]
    cycles = [Recording.from_array(np.vstack([out, out[::-1][1:]]) * s + o, joint_names=c.joint_names,
                                   rate_hz=c.rate_hz, source=f"cycle {s}") for s, o in ((1.0, 0.0), (0.9, 0.05))]
    # started at the other end, and from a posture shifted towards the others' start (UI-PRMD m09, s01)
    apex = Recording.from_array(np.vstack([out[::-1], out[1:]]) + OFFSET * (out[0] - out[-1]),
                                joint_names=c.joint_names, rate_hz=c.rate_hz, source="apex first")
    F = [T.features(r, 2) for r in cycles + [apex]]
    ref = T.reference_from_features(F, name="cycle")
    assert ref.cyclic
    # the mean goals are the demonstrations' (about 0.95 of the first's, in either cyclic order), not a
    # mixture of the two directions
    G0 = F[0].G.ravel()
    assert abs(float(ref.mean["amplitude"] @ G0 / (G0 @ G0))) == pytest.approx(0.97, abs=0.05)


def test_acceptance_of_joined_groups_and_its_file_form(calibrated, tmp_path):
    refs, _, squat, later = calibrated
    ref = refs["m07"]
    f = ref.align(T.features(later, ref.n_segments, joint_names=ref.joint_names))
    mz = T.match_z(ref, f)
    joined = replace(ref, accept={"start+heading": 1.01 * float(np.sqrt((mz["start"] ** 2 + mz["heading"] ** 2) / 2))})
    assert set(T.match_z(joined, f)) == {"start+heading"} and T.matches(joined, f)
    assert not T.matches(replace(joined, accept={"start+heading": 0.99 * joined.accept["start+heading"]}), f)
    T.save_reference(joined, tmp_path / "j.json")
    assert T.load_reference(tmp_path / "j.json").accept == pytest.approx(joined.accept)
    data = json.loads((tmp_path / "j.json").read_text())
    data["accept"] = {"start+elbow": 2.0}
    (tmp_path / "bad.json").write_text(json.dumps(data))
    with pytest.raises(T.TrainerError, match="accept must map groups"):
        T.load_reference(tmp_path / "bad.json")
