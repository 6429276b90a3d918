"""tfs rollout --hand-goal: a learned reach re-goaled to a point in the world by IK."""

import numpy as np
import pytest

from tfs.app.main import main
from tfs.datasets import bundled


@pytest.fixture(scope="module")
def reach(tmp_path_factory):
    d = tmp_path_factory.mktemp("hand")
    model = d / "reach.json"
    assert main(["fit", str(bundled("ADL007FR1angles.csv")), "-o", str(model)]) == 0
    return d, model


def test_hand_goal_reaches_the_point(reach, capsys):
    from robots.ik import hand_position
    from robots.joint_map import load_joint_map
    from robots.models import load_robot
    from tfs.io_csv import read_csv

    d, model = reach
    out = d / "o.csv"
    assert main(["rollout", str(model), "-o", str(out), "--hand-goal=-0.02,-0.2,0.25"]) == 0
    assert "IK reached" in capsys.readouterr().out
    rec = read_csv(out)
    robot = load_robot("human")
    jm = load_joint_map(robot).select(rec.joint_names)
    end = rec.angles_rad[-1]
    assert np.linalg.norm(hand_position(robot, jm, end) - [-0.02, -0.2, 0.25]) < 0.01


@pytest.mark.parametrize("value, status, message", [
    ("1,1,1", 1, "closest reachable point"),
    ("1,1", 2, "expects X,Y,Z"),
    ("a,b,c", 2, "expects X,Y,Z"),
])
def test_bad_hand_goals(reach, capsys, value, status, message):
    d, model = reach
    out = d / "bad.csv"
    assert main(["rollout", str(model), "-o", str(out), f"--hand-goal={value}"]) == status
    assert message in capsys.readouterr().err
    assert not out.exists()
