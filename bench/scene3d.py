"""What the 3D views cost the demo. ``python bench/scene3d.py --json [--quick] [--repeats N] [--screenshot PNG]``.

Runs ``tfs demo`` (:func:`tfs.app.report.run_demo`) alternately without the 3D views (their two stages replaced by
no-ops: the report as it was before them) and with them, ``--repeats`` times each in one process (the first pair
after a warm-up run that compiles and caches the stepper), and prints one JSON object: wall times, report sizes,
the parts of the 3D data. ``--screenshot`` writes a picture of the pushed run's view, rendered by a headless
Chromium, at the middle of the push. Not a test: numbers are measured here, never asserted.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import platform
import sys
import tempfile
import time
from pathlib import Path


def _demo(out: Path, quick: bool, with_3d: bool, scenes: list) -> dict:
    import robots.scene3d as s3
    from tfs.app.report import DemoSettings, run_demo
    from tfs.app.report import scenes3d

    saved = scenes3d.add_push_scenes, scenes3d.add_trainer_scene, s3.scene_embed
    stage_s = []

    def timed(fn):
        def wrapper(*args):
            t0 = time.perf_counter()
            fn(*args)
            stage_s.append(time.perf_counter() - t0)
        return wrapper

    def recorded(scene, scene_id, **kw):
        scenes.append((scene_id, scene))
        return saved[2](scene, scene_id, **kw)

    if with_3d:
        scenes3d.add_push_scenes, scenes3d.add_trainer_scene = timed(saved[0]), timed(saved[1])
        s3.scene_embed = recorded
    else:
        scenes3d.add_push_scenes = scenes3d.add_trainer_scene = lambda *args: None
    try:
        t0 = time.perf_counter()
        with contextlib.redirect_stdout(sys.stderr):  # the stages' progress lines
            run = run_demo(out, settings=DemoSettings(quick=quick, command_line="bench/scene3d.py"), force=True,
                           log=lambda msg: None)
        wall = time.perf_counter() - t0
    finally:
        scenes3d.add_push_scenes, scenes3d.add_trainer_scene, s3.scene_embed = saved
    return {"wall_s": wall, "report_mb": run.html_path.stat().st_size / 1e6, "stages_3d_s": sum(stage_s),
            "failures": [f.stage for f in run.failures]}


def main(argv=None) -> int:
    """Run the benchmark; print one JSON object."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true", help="print the JSON object (the only output)")
    ap.add_argument("--quick", action="store_true", help="the demo's quick mode (no time-indexed run, no ghost)")
    ap.add_argument("--repeats", type=int, default=2, help="runs of each variant (default 2)")
    ap.add_argument("--screenshot", type=Path, help="PNG of the pushed run's 3D view, mid-push")
    args = ap.parse_args(argv)
    import base64

    from robots.scene3d import scene_commands, scene_page
    from robots.scene3d.page import viewer_js
    from tfs import __version__

    runs = {"without_3d": [], "with_3d": []}
    scenes: list = []
    with tempfile.TemporaryDirectory() as tmp:
        _demo(Path(tmp) / "warm", args.quick, False, [])
        for k in range(args.repeats):
            for variant in runs:
                print(f"[bench] {variant} #{k + 1}", file=sys.stderr, flush=True)
                runs[variant].append(_demo(Path(tmp) / f"{variant}{k}", args.quick, variant == "with_3d",
                                           scenes if not scenes else []))
        parts = {"viewer_js_mb": len(viewer_js()) / 1e6}
        meshes = {}
        for scene_id, scene in scenes:
            parts[f"{scene_id}_commands_mb"] = len(json.dumps(scene_commands(scene), separators=(",", ":"))) / 1e6
            parts[f"{scene_id}_frames"] = scene.n_frames
            for a in scene.actors:
                meshes.update(a.visuals.meshes)
        parts["meshes_base64_mb"] = sum(len(base64.b64encode(b)) for b in meshes.values()) / 1e6
        parts["meshes_distinct"] = len(meshes)
        shot = None
        if args.screenshot is not None:
            from robots.scene3d.browser import screenshot

            (_, pushed), = [(i, s) for i, s in scenes if i == "tfs3d-scene-pushed"]
            arrow = pushed.arrows[0]
            t_mid = float(arrow.active.nonzero()[0].mean()) / pushed.fps
            page = Path(tmp) / "pushed.html"
            page.write_text(scene_page(pushed))
            screenshot(page, args.screenshot, fragment=f"t={t_mid:.2f}", size=(1000, 640))
            shot = {"path": str(args.screenshot), "t_s": round(t_mid, 2)}
    best = {v: min(r["wall_s"] for r in rs) for v, rs in runs.items()}
    out = {
        "demo_wall_s": {v: [round(r["wall_s"], 2) for r in rs] for v, rs in runs.items()},
        "demo_wall_s_best": {v: round(b, 2) for v, b in best.items()},
        "demo_added_s_best": round(best["with_3d"] - best["without_3d"], 2),
        "stages_3d_s": [round(r["stages_3d_s"], 2) for r in runs["with_3d"]],
        "report_mb": {v: round(rs[0]["report_mb"], 2) for v, rs in runs.items()},
        "parts": {k: round(v, 3) if isinstance(v, float) else v for k, v in parts.items()},
        "failures": sorted({f for rs in runs.values() for r in rs for f in r["failures"]}),
        "mode": "quick" if args.quick else "full",
        "screenshot": shot,
        "tfs_version": __version__, "python": sys.version.split()[0], "machine": platform.machine(),
    }
    print(json.dumps(out, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
