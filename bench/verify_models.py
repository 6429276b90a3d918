"""Benchmark: exact per-piece verdicts of models fitted from the benchmark set, and their agreement with simulation.

For every ``--every``-th arm recording of the set (:func:`tfs.datasets.arm_recording_files`; 1: all), fit
:func:`tfs.model.fit_model`, save it, and time ``tfs verify MODEL.json``'s checks (:func:`proofs.tier2.verify_model`,
the tier-1 certificates it reads included). Count the verdicts per case over every piece. Then simulation
agreement (CasADi cvodes, rtol 1e-10, :func:`tfs.stepper.reference_rollout`, an integrator independent of the
stepper): every PROVED piece held at 5 angles of its hold interval (evenly spaced, ends included) for 60 s from a
kick of 1e-3 x its scale off the held equilibrium must settle. Settles: the error to the held equilibrium over the
last 6 s is below half its largest value over the run, and below 1e-2 x the piece's scale sqrt(eps / eps_rel).

Every REFUTED piece held at its witness angle must leave the equilibrium: started 1e-6 x its scale off it, the error
must grow to 10 x the kick and stay above the kick over the run's last tenth; the run lasts 60 s, or as long as
exp(Re lambda t) takes to reach 1e3 (the kick's share of the unstable mode may be small), up to 600 s. (The refutation is local, an unstable
linearisation; the nonlinear system may then stay near the equilibrium on a bounded oscillation (the gain
gamma + x^2/(G^2 + eps) grows away from x = 0), which a "does not settle" test from a kick already of that
oscillation's size mistakes for settling.) A witness whose growth rate Re lambda gives less than a factor 1e3 in
600 s is counted apart ("refuted_growth_too_slow"), not as agreement or disagreement; the smallest rate is
reported. A cvodes failure (or non-finite output) on any of these runs is counted apart ("proved_solver_failed",
"refuted_solver_failed"), as no evidence either way. ``--jobs N`` runs N models at once (processes).
``--model`` adds model files fitted elsewhere (e.g. by an
older fit: reports/demo/model.json has refuted pieces).

Usage::

    python bench/verify_models.py [--data ../shared/data] [--every N] [--model FILE ...] [--agreement-every N]
                                  [--jobs N]
"""

from __future__ import annotations

import argparse
import collections
import json
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

DEFAULT_DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data"
HOLD_ANGLES = 5
HOLD_S = 60.0
KICK_REL = 1e-3
EPS_REL = 0.005
KICK_REFUTED_REL = 1e-6
GROWTH_FACTOR = 10.0
PREDICTED_GROWTH = 1e3
HOLD_MAX_S = 600.0


SOLVER_FAILED = "solver_failed"
"""What :func:`_settles` and :func:`_leaves_equilibrium` return when cvodes fails or returns non-finite values: no
evidence either way, counted apart (never as agreement)."""


def _settles(params, G, w, hold_piece_rad):
    """True / False, or :data:`SOLVER_FAILED`."""
    from tfs.stepper import reference_rollout

    scale = float(np.sqrt(params.eps / EPS_REL))
    c = (params.beta * G + params.mu * hold_piece_rad) / (params.beta + params.mu * float(np.sum(w)))
    t = np.linspace(0.0, HOLD_S, 601)
    try:
        r = reference_rollout(params, G=G, w=w, t_s=t, x0=np.full(w.size, c + KICK_REL * scale),
                              theta_R=hold_piece_rad)
    except RuntimeError:
        return SOLVER_FAILED
    err = np.abs(r.theta - float(np.sum(w)) * c)
    if not np.all(np.isfinite(err)):
        return SOLVER_FAILED
    last = err[t >= HOLD_S - 6.0]
    return bool(last.max() < 0.5 * err.max() and last.max() < 1e-2 * scale)


def _refuted_horizon_s(rate: float) -> float | None:
    """How long a witness with growth rate ``rate`` [1/s] is simulated: HOLD_S, or longer (up to HOLD_MAX_S) until
    exp(rate t) = PREDICTED_GROWTH (the kick's share of the unstable mode may be small); None: too slow even then."""
    if not rate > 0 or rate * HOLD_MAX_S < np.log(PREDICTED_GROWTH):
        return None
    return float(max(HOLD_S, np.log(PREDICTED_GROWTH) / rate))


def _leaves_equilibrium(params, G, w, hold_piece_rad, horizon_s: float = HOLD_S):
    """Held at the witness, from KICK_REFUTED_REL x the scale off the equilibrium: the error grows to
    GROWTH_FACTOR x the kick within ``horizon_s`` and stays above the kick over its last tenth (the module
    docstring); :data:`SOLVER_FAILED` when cvodes fails or returns non-finite values."""
    from tfs.stepper import reference_rollout

    scale = float(np.sqrt(params.eps / EPS_REL))
    c = (params.beta * G + params.mu * hold_piece_rad) / (params.beta + params.mu * float(np.sum(w)))
    t = np.linspace(0.0, horizon_s, 4001)
    kick = KICK_REFUTED_REL * scale
    try:
        r = reference_rollout(params, G=G, w=w, t_s=t, x0=np.full(w.size, c + kick), theta_R=hold_piece_rad)
    except RuntimeError:
        return SOLVER_FAILED
    err = np.abs(r.theta - float(np.sum(w)) * c)
    if not np.all(np.isfinite(err)):
        return SOLVER_FAILED
    e0 = max(float(err[0]), 1e-300)
    return bool(err.max() >= GROWTH_FACTOR * e0 and err[t >= 0.9 * horizon_s].max() >= e0)


def _model_report(model, *, agreement: bool) -> dict:
    from proofs.pieces import model_piece_systems
    from proofs.tier1 import tier1_obligations
    from proofs.tier2 import verify_model

    t0, c0 = time.perf_counter(), time.process_time()
    tier1 = {c.obligation_id: c for c in (ob.check() for ob in tier1_obligations(model.params))}
    certs = verify_model(model, tier1=tier1)
    verify_s, verify_cpu_s = time.perf_counter() - t0, time.process_time() - c0
    counts = collections.Counter()
    by_piece = {}
    for c in certs:
        if c.obligation_id.startswith("piece["):
            where, case = c.obligation_id.rsplit(".", 1)
            counts[(case, c.verdict.value)] += 1
            by_piece.setdefault(where, {})[case] = c
        else:
            counts[("lemma", c.verdict.value)] += 1
    agree = collections.Counter()
    growth_rates = []
    if agreement:
        for k, name, j, sys_ in model_piece_systems(model):
            blocked = by_piece[f"piece[segment {k}, {name}, {j}]"]["blocked"]
            params = next(p.params for p in model.segments[k].pieces[model.joint_names.index(name)][j:j + 1])
            if blocked.verdict.value == "PROVED":
                holds = np.linspace(sys_.hold_rad[0], sys_.hold_rad[1], HOLD_ANGLES) - sys_.theta_switch_rad
                res = [_settles(params, sys_.G, sys_.weights, float(h)) for h in holds]
                agree["proved_solver_failed" if SOLVER_FAILED in res else
                      "proved_settle" if all(res) else "proved_DISAGREE"] += 1
            elif blocked.verdict.value == "REFUTED":
                h = blocked.witness["hold_rad"] - sys_.theta_switch_rad
                rate = float(blocked.witness["max_re_lambda_float"])
                growth_rates.append(rate)
                horizon = _refuted_horizon_s(rate)
                if horizon is None:
                    agree["refuted_growth_too_slow"] += 1
                    continue
                ok = _leaves_equilibrium(params, sys_.G, sys_.weights, float(h), horizon)
                agree["refuted_solver_failed" if ok == SOLVER_FAILED else
                      "refuted_witness_leaves_equilibrium" if ok else "refuted_DISAGREE"] += 1
                if _settles(params, sys_.G, sys_.weights, float(h)) is False:
                    agree["refuted_witness_does_not_settle_old_test"] += 1
    return {"verify_s": verify_s, "verify_cpu_s": verify_cpu_s, "counts": counts, "agreement": agree, "growth_rates": growth_rates}


def _job(job):
    """One model: fit (or load), save and load back, report. Returns (report, fit seconds, failure or None)."""
    from tfs.datasets import load_arm_recording
    from tfs.model import FitSettings, fit_model, load_model, save_model

    i, kind, path, proved_pieces, agreement_every = job
    fit_s = 0.0
    try:
        if kind == "fit":
            t0 = time.perf_counter()
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                model = fit_model(load_arm_recording(path), settings=FitSettings(proved_pieces=proved_pieces))
            fit_s = time.perf_counter() - t0
            with tempfile.TemporaryDirectory() as tmp:
                model = load_model(save_model(model, Path(tmp) / "m.json"))
        else:
            model = load_model(path)
    except Exception as exc:  # noqa: BLE001 - reported, the run goes on
        return None, 0.0, f"{type(exc).__name__}: {exc}"
    rep = _model_report(model, agreement=i % max(1, agreement_every) == 0 or kind == "file")
    print(f"[{i + 1}] {path.name}: verify {rep['verify_s']:.2f} s", file=sys.stderr, flush=True)
    return rep, fit_s, None


def main(argv=None) -> int:
    from tfs.datasets import arm_recording_files

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", type=Path, default=DEFAULT_DATA)
    ap.add_argument("--every", type=int, default=1, help="every N-th recording of the set (1: all)")
    ap.add_argument("--agreement-every", type=int, default=1, help="simulate the pieces of every N-th model")
    ap.add_argument("--model", type=Path, nargs="*", default=[], help="model files to verify as well")
    ap.add_argument("--jobs", type=int, default=1, help="models verified at once (processes)")
    ap.add_argument("--proved-pieces", action="store_true",
                    help="fit with FitSettings(proved_pieces=True): every piece kept is proved exactly")
    args = ap.parse_args(argv)
    files = arm_recording_files(args.data)[:: args.every]
    totals = collections.Counter()
    agree = collections.Counter()
    rates = []
    times, cpu_times, fit_s, failures = {}, {}, 0.0, {}
    jobs = [(i, kind, path, args.proved_pieces, args.agreement_every)
            for i, (kind, path) in enumerate([("fit", f) for f in files] + [("file", m) for m in args.model])]
    t_wall = time.perf_counter()
    if args.jobs > 1:
        import multiprocessing

        with multiprocessing.get_context("spawn").Pool(args.jobs) as pool:
            results = list(pool.imap(_job, jobs))
    else:
        results = [_job(j) for j in jobs]
    wall_s = time.perf_counter() - t_wall
    for (i, kind, path, _, _), (rep, fs, fail) in zip(jobs, results):
        if fail is not None:
            failures[str(path)] = fail
            continue
        fit_s += fs
        totals.update(rep["counts"])
        agree.update(rep["agreement"])
        rates += rep["growth_rates"]
        times[path.name] = round(rep["verify_s"], 3)
        cpu_times[path.name] = round(rep["verify_cpu_s"], 3)
    cases = sorted({c for c, _ in totals})
    out = {
        "models": len(times),
        "verdicts_per_case": {c: {v: totals[(c, v)] for v in ("PROVED", "REFUTED", "OPEN", "NUMERICALLY_SUPPORTED")}
                              for c in cases},
        "numerically_supported": sum(n for (c, v), n in totals.items() if v == "NUMERICALLY_SUPPORTED"),
        "simulation_agreement": dict(agree),
        "refuted_growth_rate_per_s": {"min": min(rates, default=None),
                                      "median": float(np.median(rates)) if rates else None},
        "verify_s_per_model": {"max": max(times.values(), default=0.0),
                               "median": float(np.median(list(times.values()))) if times else 0.0,
                               "total": round(sum(times.values()), 2)},
        "verify_s_by_model": times,
        "verify_cpu_s_per_model": {"max": max(cpu_times.values(), default=0.0),
                                   "median": float(np.median(list(cpu_times.values()))) if cpu_times else 0.0,
                                   "total": round(sum(cpu_times.values()), 2)},
        "fit_s_total": round(fit_s, 2),
        "jobs": args.jobs,
        "wall_s": round(wall_s, 1),
        "failures": failures,
    }
    print(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
