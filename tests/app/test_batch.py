"""Batch commands and campaigns on a real dask.distributed LocalCluster (2 worker processes): a corrupt file
among good ones, a worker killed mid-batch, a resumed batch, and the cluster's bytes against the serial loop's."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

from tfs.app.main import main

distributed = pytest.importorskip("distributed", reason='needs pip install "tfs-imitation[cluster]"')

DATA = Path(__file__).resolve().parents[2] / "tfs" / "data"


@pytest.fixture(scope="module")
def cluster():
    """A LocalCluster of 2 worker processes (one thread each), shared by the tests of this module."""
    import logging

    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                                  silence_logs=logging.ERROR) as c:
        yield c


@pytest.fixture(scope="module")
def recordings(tmp_path_factory) -> Path:
    """Three short good UE-ADL recordings (cut from the bundled ones) and two corrupt ones."""
    d = tmp_path_factory.mktemp("recs")
    lines = (DATA / "ADL007DR2angles.csv").read_text().splitlines(keepends=True)
    (d / "ADL007FR1angles.csv").write_bytes((DATA / "ADL007FR1angles.csv").read_bytes())
    (d / "ADL900DR1angles.csv").write_text("".join(lines[:200]))
    (d / "ADL901DR1angles.csv").write_text(lines[0] + "".join(lines[200:320]))
    (d / "ADL902DR1angles.csv").write_bytes(b"\x00\x01binary\x00" * 50)  # corrupt: binary
    (d / "ADL903DR1angles.csv").write_text(lines[0] + "0.1,2,3\n")  # corrupt: a row too short
    return d


GOOD = ("ADL007FR1angles", "ADL900DR1angles", "ADL901DR1angles")
BAD = ("ADL902DR1angles", "ADL903DR1angles")


def _fit(src, out, *extra) -> int:
    return main(["fit", str(src), "-o", str(out) + os.sep, *extra])


def _summary(folder: Path, command: str) -> dict:
    doc = json.loads((folder / f"_batch-{command}.json").read_text())
    assert doc["command"] == command and isinstance(doc["wall_s"], float) and doc["tasks"] == len(doc["rows"])
    rows = doc["rows"]
    return {Path(r["input"]).name.removesuffix(".csv"): r for r in rows}


def test_corrupt_files_do_not_stop_the_batch_and_the_cluster_gives_the_serial_bytes(cluster, recordings, tmp_path):
    rc = _fit(recordings, tmp_path / "cluster", "--scheduler", cluster.scheduler_address)
    assert rc == 1  # two inputs failed
    rows = _summary(tmp_path / "cluster", "fit")
    assert {n for n, r in rows.items() if r["status"] == "ok"} == set(GOOD)
    for name in BAD:
        assert rows[name]["status"] == "failed" and name in rows[name]["error"], rows[name]
        assert not (tmp_path / "cluster" / f"{name}.json").exists()
    assert "binary" in rows["ADL902DR1angles"]["error"]
    csv_text = (tmp_path / "cluster" / "_batch-fit.csv").read_text()
    assert csv_text.count("\n") == 1 + len(GOOD) + len(BAD) and "failed" in csv_text
    # the serial loop, and a one-file fit, give the same bytes
    assert _fit(recordings, tmp_path / "serial", "--serial") == 1
    for name in GOOD:
        a = (tmp_path / "cluster" / f"{name}.json").read_bytes()
        assert a == (tmp_path / "serial" / f"{name}.json").read_bytes()
    one = tmp_path / "one.json"
    assert main(["fit", str(recordings / "ADL007FR1angles.csv"), "-o", str(one)]) == 0
    assert one.read_bytes() == (tmp_path / "serial" / "ADL007FR1angles.json").read_bytes()
    # the compiled stepper was built once per worker (its per-process cache), not per task
    from tfs.stepper.compiled import compiled_step

    misses = cluster_client_run(cluster, lambda: compiled_step.cache_info().misses)
    assert misses and all(m == 1 for m in misses), misses


def cluster_client_run(cluster, fn) -> list:
    """``fn()`` on every worker of ``cluster``."""
    with distributed.Client(cluster) as client:
        return list(client.run(fn).values())


def test_a_rerun_skips_what_is_up_to_date_and_redoes_the_rest(recordings, tmp_path):
    out = tmp_path / "models"
    assert _fit(recordings, out, "--serial") == 1
    # an interrupted batch: one output lost, one written without its stamp, one stamp from other settings
    (out / "ADL007FR1angles.json").unlink()
    (out / ".ADL900DR1angles.json.stamp").unlink()
    stamp = out / ".ADL901DR1angles.json.stamp"
    s = json.loads(stamp.read_text())
    s["fingerprint"]["settings"]["force"] = True
    stamp.write_text(json.dumps(s))
    assert _fit(recordings, out, "--serial") == 1
    rows = _summary(out, "fit")
    assert all(rows[n]["status"] == "ok" for n in GOOD)  # all three redone
    assert all(rows[n]["status"] == "failed" for n in BAD)  # failures are never "up to date"
    # nothing changed: everything good is skipped, the outputs untouched
    before = {n: (out / f"{n}.json").read_bytes() for n in GOOD}
    mtimes = {n: (out / f"{n}.json").stat().st_mtime_ns for n in GOOD}
    assert _fit(recordings, out, "--serial") == 1
    rows = _summary(out, "fit")
    assert all(rows[n]["status"] == "skipped" and rows[n]["pieces"] > 0 for n in GOOD)
    assert mtimes == {n: (out / f"{n}.json").stat().st_mtime_ns for n in GOOD}
    # an output edited by hand is redone, the rest skipped
    (out / "ADL900DR1angles.json").write_text("{}")
    assert _fit(recordings, out, "--serial") == 1
    assert [_summary(out, "fit")[n]["status"] for n in GOOD] == ["skipped", "ok", "skipped"]
    assert (out / "ADL900DR1angles.json").read_bytes() == before["ADL900DR1angles"]
    # other settings: all redone
    assert _fit(recordings, out, "--serial", "--force") == 1
    assert all(_summary(out, "fit")[n]["status"] == "ok" for n in GOOD)


def _dies_once(marker: str, path: str, settings: dict):
    """The fit job, except that the first call anywhere kills its worker process (the marker remembers)."""
    from tfs.app.batch.jobs import fit_job

    if Path(path).name.startswith("ADL901") and not os.path.exists(marker):
        Path(marker).write_text("killed")
        os._exit(1)
    return fit_job(path, settings)


def test_a_worker_killed_mid_batch_loses_no_result(cluster, recordings, tmp_path):
    from tfs.app.batch.cluster import DaskRunner
    from tfs.app.batch.engine import Task, file_sha256, fingerprint, run_batch
    from tfs.app.batch.inputs import output_paths

    settings = {"format": "auto", "joints": None, "unit": None, "rate_hz": None, "force": False,
                "proved_pieces": False}
    inputs = [recordings / f"{n}.csv" for n in GOOD]
    marker = str(tmp_path / "killed")
    for folder in ("cluster", "serial"):
        (tmp_path / folder).mkdir()
    tasks = [Task(str(p), o, fingerprint(file_sha256(p), settings), (marker, str(p), settings))
             for p, o in zip(inputs, output_paths(inputs, tmp_path / "cluster"))]
    with distributed.Client(cluster) as client:
        res = run_batch(tasks, _dies_once, runner=DaskRunner(client), folder=tmp_path / "cluster", command="fit",
                        progress=False)
    assert Path(marker).exists()  # a worker did die
    assert [r["status"] for r in res.rows] == ["ok"] * len(GOOD), res.rows
    assert main(["fit", *map(str, inputs), "-o", str(tmp_path / "serial"), "--serial"]) == 0
    for n in GOOD:
        assert (tmp_path / "cluster" / f"{n}.json").read_bytes() == (tmp_path / "serial" / f"{n}.json").read_bytes()


def test_batch_verify_and_compare(recordings, tmp_path):
    models = tmp_path / "models"
    assert main(["fit", str(recordings / "ADL007FR1angles.csv"), "-o", str(models) + os.sep, "--serial"]) == 0
    (models / "broken.json").write_text("{not json")
    assert main(["verify", str(models), "--serial"]) == 1
    rows = _summary(models / "verify", "verify")
    assert rows["broken.json"]["status"] == "failed" and "not valid JSON" in rows["broken.json"]["error"]
    ok = rows["ADL007FR1angles.json"]
    assert ok["status"] == "ok" and 0 <= ok["proved_pieces"] <= ok["pieces"] == 8
    certs = json.loads((models / "verify" / "ADL007FR1angles.json").read_text())
    assert len(certs["pieces"]) >= 8
    out = tmp_path / "scores"
    rc = main(["compare", str(models / "ADL007FR1angles.json"), str(recordings), "-o", str(out), "--serial"])
    assert rc == 1
    rows = _summary(out, "compare")
    assert rows["ADL007FR1angles"]["status"] == "ok" and rows["ADL007FR1angles"]["score"] > 99
    assert all(rows[n]["status"] == "failed" for n in BAD)


def test_campaign_runs_are_reproducible_and_the_cluster_gives_the_serial_bytes(cluster, tmp_path):
    model = tmp_path / "m.json"
    assert main(["fit", str(DATA / "ADL007FR1angles.csv"), "-o", str(model)]) == 0
    rc = main(["campaign", str(model), "--pushes", "3", "--seed", "7", "-o", str(tmp_path / "c"),
               "--scheduler", cluster.scheduler_address, "--settle", "0.5"])
    assert rc == 0
    rc = main(["campaign", str(model), "--pushes", "2", "--seed", "7", "-o", str(tmp_path / "s"), "--serial",
               "--settle", "0.5"])
    assert rc == 0
    for i in range(2):  # run i is the same in a campaign of 2 and one of 3, serial or on the cluster
        name = f"runs/run-{i:05d}.json"
        assert (tmp_path / "c" / name).read_bytes() == (tmp_path / "s" / name).read_bytes()
    runs = json.loads((tmp_path / "c" / "runs.json").read_text())
    assert [r["index"] for r in runs] == [0, 1, 2]
    for r in runs:
        assert r["impulse_ns"] == pytest.approx(r["magnitude_n"] * (r["t_end_s"] - r["t_start_s"]))
        assert r["diverged"] or r["peak_torque_ratio"] > 0
    assert (tmp_path / "c" / "campaign.png").stat().st_size > 10_000
    stats = json.loads((tmp_path / "c" / "campaign.json").read_text())["stats"]
    assert stats["runs"] == 3 and stats["failed"] == 0


def test_missing_distributed_names_the_pip_command(monkeypatch):
    import sys

    from tfs.app.batch.cluster import require_distributed

    monkeypatch.setitem(sys.modules, "distributed", None)
    with pytest.raises(RuntimeError, match=r'pip install "tfs-imitation\[cluster\]"'):
        require_distributed()


def test_inputs_outputs_and_refusals(recordings, tmp_path, capsys):
    from tfs.app.batch.inputs import output_name

    assert output_name("x/ADL009DR1angles.csv") == "ADL009DR1angles.json"
    assert output_name("m07_s01_e01_angles.txt.gz") == "m07_s01_e01_angles.json"
    # an output that is an input is refused before any work
    models = tmp_path / "m"
    models.mkdir()
    (models / "a.json").write_text("{}")
    assert main(["verify", str(models), "-o", str(models), "--serial"]) == 2
    assert "would destroy the input" in capsys.readouterr().err
    assert main(["fit", str(tmp_path / "nothing-*.csv"), "-o", str(tmp_path) + os.sep, "--serial"]) == 2
    assert main(["fit", str(recordings), "-o", str(tmp_path) + os.sep, "--serial", "--workers", "2"]) == 2
