"""Joint-map check: forward kinematics of the mapped UI-PRMD Vicon angles against the Vicon joint positions.

``python bench/joint_maps.py --json`` prints one JSON object: per landmark (shoulders, elbows, wrists, hips, knees,
ankles) the median and worst joint-position error [mm] of human.urdf driven by ``robots/data/joint_maps/
human/ui_prmd_vicon.json``, over every frame of the s01 files m01-m10 of the episodes not used to choose the map
(e01 and e03), after segment-length scaling and per-frame rigid alignment (:mod:`robots.vicon_check`).

``python bench/joint_maps.py --fit OUT.json`` chooses the map: for each URDF joint, the Vicon column, sign and
offset that minimise the mean squared landmark error over the e02 files (every 25th frame), by a greedy search
over the candidate columns (coordinate descent) and a joint least-squares refinement of the offsets.
"""

from __future__ import annotations

import argparse
import json
import sys
import warnings
from pathlib import Path

import numpy as np
from scipy.optimize import least_squares

from robots.joint_map import JOINT_MAP_DIR, load_joint_map
from robots.models import load_robot
from robots.vicon_check import (VICON_POSITION_POINTS, aligned_errors_m, load_vicon_positions, recorded_landmarks,
                                robot_landmarks, scaled_robot)
from tfs.datasets import UI_PRMD_VICON_JOINTS, load_ui_prmd

ROOT = Path(__file__).resolve().parents[1]
VICON = ROOT.parent / "shared" / "data" / "ui-prmd" / "Segmented Movements" / "Vicon"
MAP_PATH = JOINT_MAP_DIR / "human" / "ui_prmd_vicon.json"
COLUMNS = tuple(f"{j}.{a}" for j in UI_PRMD_VICON_JOINTS for a in ("Y", "X", "Z"))

# URDF joint -> the Vicon joints whose columns are candidates (by anatomy and by which columns move in the one-joint
# exercises: the femur angles in the straight-leg raise m06, the tibia angles in the squat m01); the search picks
# column, sign and offset. Limbs first: the trunk and clavicle joints are chosen with the limbs in place.
_TRUNK = ("thorax", "pelvis", "right_pelvis", "right_thorax")
CANDIDATES: dict[str, tuple[str, ...]] = {}
for _s in ("right", "left"):
    CANDIDATES.update({
        **{f"{_s}_shoulder_{a}": (f"{_s}_shoulder",) for a in "ZXY"},
        f"{_s}_elbow_Z": (f"{_s}_elbow", f"{_s}_radius"),
        **{f"{_s}_hip_{a}": (f"{_s}_femur", f"{_s}_hip") for a in "ZXY"},
        f"{_s}_knee_Z": (f"{_s}_tibia", f"{_s}_knee"),
    })
CANDIDATES.update({"middle_lumbar_Z": _TRUNK, "middle_lumbar_X": _TRUNK,
                   "middle_thoracic_Z": _TRUNK, "middle_thoracic_X": _TRUNK, "middle_thoracic_Y": _TRUNK,
                   "right_clavicle_joint_X": ("right_clavicle",), "left_clavicle_joint_X": ("left_clavicle",)})


def files(episode: str):
    """(angles, positions) paths of s01 m01-m10 for one episode ('e01'), those that exist."""
    out = []
    for m in range(1, 11):
        a = VICON / "Angles" / f"m{m:02d}_s01_{episode}_angles.txt.gz"
        p = VICON / "Positions" / f"m{m:02d}_s01_{episode}_positions.txt.gz"
        if a.is_file() and p.is_file():
            out.append((a, p))
    return out


class _Data:
    """Every column of some files, their scaled robots and recorded landmarks (frames subsampled by ``every``)."""

    def __init__(self, robot, pairs, every: int):
        self.robot = robot
        self.names = tuple(VICON_POSITION_POINTS)
        self.items = []
        for a, p in pairs:
            ang = load_ui_prmd(a, all_columns=True).angles_rad[::every]
            pos = load_vicon_positions(p)[::every]
            n = min(len(ang), len(pos))
            self.items.append((scaled_robot(robot, pos), ang[:n], recorded_landmarks(pos[:n], self.names)))

    def residuals(self, mapping: dict) -> np.ndarray:
        """Landmark errors [m] of ``{joint: (column, sign, offset_rad)}``, all files concatenated."""
        out = []
        for model, ang, rec in self.items:
            q = np.zeros((len(ang), self.robot.nq))
            for joint, (col, sign, off) in mapping.items():
                q[:, self.robot.joint_index(joint)] = off + sign * ang[:, col]
            out.append(aligned_errors_m(robot_landmarks(model, q, self.names), rec).ravel())
        return np.concatenate(out)

    def cost(self, mapping: dict) -> float:
        return float(np.mean(self.residuals(mapping) ** 2))


def _best_offset(data, mapping, joint, col, sign):
    grid = np.deg2rad(np.arange(-180.0, 180.0, 60.0))
    costs = [data.cost({**mapping, joint: (col, sign, g)}) for g in grid]
    lo, hi = grid[int(np.argmin(costs))] - np.deg2rad(60), grid[int(np.argmin(costs))] + np.deg2rad(60)
    g = 0.618

    def f(x):
        return data.cost({**mapping, joint: (col, sign, x)})

    a, b = hi - g * (hi - lo), lo + g * (hi - lo)
    fa, fb = f(a), f(b)
    for _ in range(9):  # golden-section refinement, one new evaluation per step
        if fa < fb:
            hi, b, fb = b, a, fa
            a = hi - g * (hi - lo)
            fa = f(a)
        else:
            lo, a, fa = a, b, fb
            b = lo + g * (hi - lo)
            fb = f(b)
    return (fa, a) if fa < fb else (fb, b)


def fit(data: _Data, passes: int = 1, start: dict | None = None) -> dict:
    """The greedy search and the joint refinement (module docstring); returns ``{joint: (column, sign, offset)}``.

    ``start``: a map to improve (same form), e.g. the shipped one; default the empty map.
    """
    mapping: dict = dict(start or {})
    for pss in range(passes):
        for joint, vicon_joints in CANDIDATES.items():
            best = (data.cost(mapping), mapping.get(joint))
            rest = {k: v for k, v in mapping.items() if k != joint}
            if joint not in mapping:
                best = (data.cost(rest), None)
            for vj in vicon_joints:
                for ax in ("Y", "X", "Z"):
                    col = COLUMNS.index(f"{vj}.{ax}")
                    if any(v[0] == col for k, v in rest.items()):
                        continue
                    for sign in (1, -1):
                        c, off = _best_offset(data, rest, joint, col, sign)
                        if c < best[0] - 1e-9:
                            best = (c, (col, sign, off))
            if best[1] is None:
                mapping = rest
            else:
                mapping = {**rest, joint: best[1]}
            sys.stderr.write(f"[fit] pass {pss + 1} {joint:22s} -> {COLUMNS[best[1][0]] if best[1] else '(none)':20s} "
                             f"rms {1000 * np.sqrt(best[0]):.1f} mm\n")
    joints = list(mapping)
    x0 = np.array([mapping[j][2] for j in joints])

    def res(x):
        return data.residuals({j: (mapping[j][0], mapping[j][1], xi) for j, xi in zip(joints, x)})

    x = least_squares(res, x0, diff_step=1e-3, max_nfev=40).x
    return {j: (mapping[j][0], mapping[j][1], float(xi)) for j, xi in zip(joints, x)}


def write_map(mapping: dict, path: Path, rms_mm: float) -> None:
    from tfs.files import atomic_write

    dofs = {COLUMNS[col]: {"joint": j, "sign": sign, "offset_rad": round(off, 4)}
            for j, (col, sign, off) in mapping.items()}
    doc = {"robot": "human",
           "recording": "UI-PRMD Vicon angles (tfs.datasets.load_ui_prmd, columns named <joint>.<axis>)",
           "provenance": "chosen by forward kinematics against the Vicon joint positions: python bench/joint_maps.py "
                         f"--fit (s01 e02 files, training rms {rms_mm:.1f} mm); checked on e01 and e03 by "
                         "python bench/joint_maps.py --json (docs/measurements/robots.md)",
           "dofs": dofs}
    atomic_write(path, json.dumps(doc, indent=1) + "\n")


def check(robot, jm, episodes=("e01", "e03")) -> dict:
    """Median and worst landmark error [mm] per landmark and per file, every frame (module docstring); the same for
    the robot held at its zero posture (what the angles explain); per DOF, the median error with the DOF's sign
    flipped about its mean in each file (a sign is confirmed when flipping it makes the error larger)."""
    per_file, all_err, rest_err, flips = {}, [], [], {d: [] for d in jm.dofs}
    cols = [COLUMNS.index(d) for d in jm.dofs]
    for ep in episodes:
        for a, p in files(ep):
            data = _Data(robot, [(a, p)], every=1)
            model, ang, rec = data.items[0]
            theta = ang[:, cols]
            err = aligned_errors_m(robot_landmarks(model, jm.to_q(theta), data.names), rec)
            all_err.append(err)
            rest_err.append(aligned_errors_m(robot_landmarks(model, np.zeros_like(jm.to_q(theta)), data.names), rec))
            for k, d in enumerate(jm.dofs):
                flipped = theta.copy()
                flipped[:, k] = 2 * theta[:, k].mean() - theta[:, k]
                flips[d].append(aligned_errors_m(robot_landmarks(model, jm.to_q(flipped), data.names), rec))
            per_file[a.name.replace("_angles.txt.gz", "")] = {
                "median_mm": float(1000 * np.median(err)), "worst_mm": float(1000 * err.max())}
    err, rest = np.concatenate(all_err), np.concatenate(rest_err)
    names = tuple(VICON_POSITION_POINTS)
    base = float(1000 * np.median(err))
    return {"landmarks": {n: {"median_mm": float(1000 * np.median(err[:, i])), "worst_mm": float(1000 * err[:, i].max())}
                          for i, n in enumerate(names)},
            "all": {"median_mm": base, "worst_mm": float(1000 * err.max()), "frames": int(err.shape[0])},
            "zero_posture": {"median_mm": float(1000 * np.median(rest)), "worst_mm": float(1000 * rest.max())},
            "sign_flipped_median_mm": {d: float(1000 * np.median(np.concatenate(v))) for d, v in flips.items()},
            "signs_confirmed": sorted(d for d, v in flips.items() if 1000 * np.median(np.concatenate(v)) > base),
            "signs_not_confirmed": sorted(d for d, v in flips.items() if 1000 * np.median(np.concatenate(v)) <= base),
            "files": per_file, "mapped_dofs": len(jm)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true", help="print the check as one JSON object")
    ap.add_argument("--fit", type=Path, help="choose the map on the e02 files and write it here")
    ap.add_argument("--passes", type=int, default=1, help="with --fit: passes of the greedy search")
    ap.add_argument("--start", type=Path, help="with --fit: improve this map (default: start from none)")
    args = ap.parse_args(argv)
    warnings.simplefilter("ignore")
    robot = load_robot("human")
    if not VICON.is_dir():
        print(json.dumps({"skipped": f"{VICON} not found"}))
        return 0
    if args.fit:
        data = _Data(robot, files("e02"), every=25)
        start = None
        if args.start:
            jm0 = load_joint_map(robot, path=args.start)
            start = {j: (COLUMNS.index(d), int(sg), float(o)) for d, j, sg, o in zip(jm0.dofs, jm0.joints, jm0.sign, jm0.offset_rad)}
        mapping = fit(data, passes=args.passes, start=start)
        write_map(mapping, args.fit, 1000 * np.sqrt(data.cost(mapping)))
        return 0
    out = check(robot, load_joint_map(robot, path=MAP_PATH))
    print(json.dumps(out, indent=None if args.json else 1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
