"""``tfs verify [MODEL.json] [--params FILE.json] [--json]``: the machine-checked stability claims.

Without a model: tier 0 (exact) and tier 1 (stored SOS certificates, re-checked exactly) for the parameter
set, plus the signed-weight counterexample. With a model: also the per-weight-vector checks of tier 2
(``proofs.tier2.verify_model_weights``). Exit status 0 when every obligation with an expected verdict got it.
"""

from __future__ import annotations

import json
from pathlib import Path


def register(subparsers) -> None:
    p = subparsers.add_parser("verify", help="check the stability claims (exact proofs, SOS certificates)",
                              description=__doc__.splitlines()[0])
    p.add_argument("model", nargs="?", type=Path, help="a fitted movement model (JSON) to check per weight vector")
    p.add_argument("--params", type=Path, help="TFS parameters as JSON (default: the paper's)")
    p.add_argument("--json", action="store_true", help="print the certificates as JSON instead of a table")
    p.add_argument("--no-tier1", action="store_true", help="skip the stored SOS certificates")
    p.set_defaults(func=run)


def run(args) -> int:
    from tfs.files import load_json
    from tfs.model import load_model
    from tfs.params import PAPER, TFSParams

    # the inputs are read and checked before the proofs run
    model = None if args.model is None else load_model(args.model)
    params = PAPER
    if args.params is not None:
        try:
            params = TFSParams.from_dict(load_json(args.params, what="parameter file"))
        except FileNotFoundError:
            raise ValueError(f"--params {args.params}: file not found") from None
        except (ValueError, TypeError) as exc:
            raise ValueError(f"--params {args.params}: {exc}") from None
    import proofs

    certs = proofs.verify(params, include_tier1=not args.no_tier1)
    if model is not None:
        from proofs.tier2 import verify_model

        certs += verify_model(model)
    if args.json:
        print(json.dumps([c.to_dict() for c in certs], indent=1))
    else:
        print(proofs.report_table(certs))
    return 0 if all(c.ok for c in certs) else 1
