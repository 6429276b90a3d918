"""``tfs info MODEL.json``: summary of a movement model file."""

from __future__ import annotations

import argparse


def register(subparsers) -> argparse.ArgumentParser:
    """Add ``tfs info`` to the sub-command set (the protocol: :mod:`tfs.app.commands`)."""
    p = subparsers.add_parser("info", help="summarise a movement model file",
                              description="Print a model's provenance, parameters and segments.")
    p.add_argument("model", help="model file (JSON)")
    p.set_defaults(func=run)
    return p


def run(args) -> int:
    """Run ``tfs info`` with its parsed options; returns the exit status (:mod:`tfs.app.commands`)."""
    import numpy as np

    from tfs.model import MODEL_FORMAT, MODEL_VERSION, load_model

    m = load_model(args.model)
    prov = m.provenance
    print(f"{args.model}: {MODEL_FORMAT} v{MODEL_VERSION}")
    print(f"  source   : {prov.get('source', '?')}")
    print(f"  sha256   : {prov.get('sha256', '?')}")
    print(f"  software : {prov.get('software', '?')}")
    print(f"  joints   : {', '.join(m.joint_names)}")
    print(f"  duration : {m.duration_s:.3f} s at {m.rate_hz:g} Hz, {len(m.segments)} segments, "
          f"N = {m.params.n_primitives} primitives")
    for k, s in enumerate(m.segments):
        counts = "/".join(str(len(d)) for d in s.pieces)
        goal = ", ".join(f"{np.rad2deg(g):.1f}" for g in s.goal)
        print(f"  segment {k}: t = {s.t_start_s:.2f} .. {s.t_end_s:.2f} s, pieces per DOF {counts}, "
              f"goal [{goal}] deg")
    return 0
