"""What the 3D views cost the demo. ``python bench/scene3d.py --json [--quick] [--repeats N] [--screenshot PNG]``.

Runs ``tfs demo`` alternately with ``--no-3d`` (the report as before the views) and without it, ``--repeats``
times each (after a warm-up run that compiles and caches the stepper), each in a fresh process as a user runs
it, and prints one JSON object: wall times, the 3D stages' times (from the demo's progress lines), report sizes,
the parts of the 3D data. ``--screenshot`` writes a picture of the pushed run's view, rendered by a headless
Chromium at the middle of the push. Not a test: numbers are measured here, never asserted.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _demo(out: Path, quick: bool, with_3d: bool) -> dict:
    cmd = [sys.executable, "-m", "tfs.app.main", "demo", "-o", str(out), "--force"]
    cmd += (["--quick"] if quick else []) + ([] if with_3d else ["--no-3d"])
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]))
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=ROOT)
    wall = time.perf_counter() - t0
    stages = [float(x) for x in re.findall(r"\[3d view: [^\]]*\] done in ([0-9.]+) s", proc.stdout)]
    return {"wall_s": wall, "report_mb": (out / "report.html").stat().st_size / 1e6, "stages_3d_s": sum(stages),
            "exit_status": proc.returncode}


def _blocks(page: str) -> dict:
    """Element id -> ``<script>`` block of a report's 3D data."""
    return {m.group(1): m.group(0) for m in re.finditer(r'<script type="[^"]+" id="(tfs3d-[^"]+)">.*?</script>',
                                                         page, flags=re.S)}


def main(argv=None) -> int:
    """Run the benchmark; print one JSON object."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true", help="print the JSON object (the only output)")
    ap.add_argument("--quick", action="store_true", help="the demo's quick mode (no time-indexed run, no ghost)")
    ap.add_argument("--repeats", type=int, default=2, help="runs of each variant (default 2)")
    ap.add_argument("--screenshot", type=Path, help="PNG of the pushed run's 3D view, mid-push")
    args = ap.parse_args(argv)
    runs = {"without_3d": [], "with_3d": []}
    parts, shot = {}, None
    with tempfile.TemporaryDirectory() as tmp:
        _demo(Path(tmp) / "warm", args.quick, False)
        for k in range(args.repeats):
            for variant in runs:
                print(f"[bench] {variant} #{k + 1}", file=sys.stderr, flush=True)
                runs[variant].append(_demo(Path(tmp) / f"{variant}{k}", args.quick, variant == "with_3d"))
        page = (Path(tmp) / "with_3d0" / "report.html").read_text()
        blocks = _blocks(page)
        for key, block in blocks.items():
            name = "viewer_js_mb" if key == "tfs3d-js" else ("meshes_base64_mb" if "mesh" in key else f"{key}_mb")
            parts[name] = parts.get(name, 0.0) + len(block) / 1e6
        parts["meshes_distinct"] = sum("mesh" in key for key in blocks)
        if args.screenshot is not None:
            from robots.scene3d.browser import screenshot

            frame = re.search(r"<iframe[^>]*srcdoc=\"([^\"]*tfs3d-scene-pushed[^\"]*)\"", page).group(1)
            import html

            cmds = json.loads(re.search(r'id="tfs3d-scene-pushed">(.*?)</script>', page, re.S).group(1))
            (anim,) = [c for c in cmds if c["type"] == "set_animation"]
            vis = [t for a in anim["animations"] if "/push" in a["path"] for t in a["clip"]["tracks"]
                   if t["type"] == "bool"][0]
            on, off = vis["times"][vis["values"].index(True)], vis["times"][vis["values"].index(True) + 1]
            t_mid = 0.5 * (on + off) / anim["animations"][0]["clip"]["fps"]
            standalone = Path(tmp) / "pushed.html"
            doc = html.unescape(frame)
            standalone.write_text(doc.replace("<body>", "<body>" + "".join(blocks.values()), 1))
            screenshot(standalone, args.screenshot, fragment=f"t={t_mid:.2f}", size=(1000, 640))
            shot = {"path": str(args.screenshot), "t_s": round(t_mid, 2)}
    best = {v: min(r["wall_s"] for r in rs) for v, rs in runs.items()}
    out = {
        "demo_wall_s": {v: [round(r["wall_s"], 2) for r in rs] for v, rs in runs.items()},
        "demo_wall_s_best": {v: round(b, 2) for v, b in best.items()},
        "demo_added_s_best": round(best["with_3d"] - best["without_3d"], 2),
        "stages_3d_s": [round(r["stages_3d_s"], 2) for r in runs["with_3d"]],
        "report_mb": {v: round(rs[0]["report_mb"], 2) for v, rs in runs.items()},
        "parts": {k: round(v, 3) if isinstance(v, float) else v for k, v in parts.items()},
        "exit_status": sorted({r["exit_status"] for rs in runs.values() for r in rs}),
        "mode": "quick" if args.quick else "full",
        "screenshot": shot,
        "python": sys.version.split()[0], "machine": platform.machine(),
    }
    print(json.dumps(out, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
