"""Sweeps on Dask: specification parsing, run expansion, and sweeps on real clusters
(local default, a killed worker, interrupt and resume, an external scheduler on loopback)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from fuzzycosim.sweep import (
    VOLATILE_COLUMNS,
    SweepError,
    SweepSpec,
    expand_runs,
    load_sweep_spec,
    parse_range,
    parse_seeds,
    read_table,
    run_sweep,
)

ROOT = Path(__file__).resolve().parents[2]
FMU_DIR = ROOT / "build" / "fmus"


def _stable(rows):
    return [{k: v for k, v in r.items() if k not in VOLATILE_COLUMNS} for r in rows]


# ---------------------------------------------------------------------- parsing
def test_parse_range_absolute_relative_and_grid():
    r = parse_range("plant.l=0.4:0.6:3")
    assert (r.key, r.low, r.high, r.n, r.relative) == ("plant.l", 0.4, 0.6, 3, False)
    r = parse_range("plant.p1=-15%:15%")
    assert r.relative and r.low == pytest.approx(-0.15) and r.high == pytest.approx(0.15) and r.n is None
    assert r.bounds(2.0) == pytest.approx((1.7, 2.3))
    assert parse_range("reference.phase[2]=0:pi/2:2").high == pytest.approx(np.pi / 2)


@pytest.mark.parametrize(
    "text, message",
    [
        ("plant.l", "expected INSTANCE.VARIABLE=LOW:HIGH"),
        ("l=0:1", "expected INSTANCE.VARIABLE=LOW:HIGH"),
        ("plant.l=1:0", "LOW <= HIGH"),
        ("plant.l=0:1:0", "positive integer"),
        ("plant.l=-10%:1", "percentages or neither"),
        ("plant.l=0", "LOW:HIGH"),
        ("plant.l=a:b", "plant.l"),
    ],
)
def test_parse_range_errors(text, message):
    with pytest.raises(SweepError, match=message):
        parse_range(text)


def test_parse_seeds():
    assert parse_seeds("1..5") == (1, 2, 3, 4, 5)
    assert parse_seeds("3,1,2") == (3, 1, 2)
    assert parse_seeds("7") == (7,)
    for bad in ("5..1", "x", "1..", "1,1"):
        with pytest.raises(SweepError):
            parse_seeds(bad)


def test_spec_validation_errors():
    with pytest.raises(SweepError, match="needs LOW:HIGH:N"):
        SweepSpec(("pendulum-ffb",), (parse_range("plant.l=0.4:0.6"),)).validate()
    with pytest.raises(SweepError, match="needs --samples"):
        SweepSpec(("pendulum-ffb",), (parse_range("plant.l=0.4:0.6"),), sample="lhs").validate()
    with pytest.raises(SweepError, match="choose one of"):
        SweepSpec(("pendulum-ffb",), sample="sobol").validate()
    with pytest.raises(SweepError, match="both swept/seeded and fixed"):
        SweepSpec(("pendulum-ffb",), (parse_range("plant.l=0.4:0.6:2"),), sets={"plant.l": 0.5}).validate()


# ---------------------------------------------------------------------- expansion
def test_grid_expansion_order_and_values(fmu_dir):
    spec = SweepSpec(("pendulum-ffb", "pendulum-fb"), (parse_range("plant.m=-10%:10%:3"),
                                                        parse_range("plant.l=0.4:0.6:2")))
    runs = expand_runs(spec, FMU_DIR)
    assert len(runs) == 2 * 3 * 2
    assert [r["run"] for r in runs] == list(range(12))
    assert [r["system"] for r in runs] == ["pendulum-ffb"] * 6 + ["pendulum-fb"] * 6
    # the pendulum's m is 0.1 in its YAML: -10 % .. +10 %
    assert sorted({round(r["params"]["plant.m"], 12) for r in runs}) == [0.09, 0.1, 0.11]
    assert sorted({r["params"]["plant.l"] for r in runs}) == [0.4, 0.6]
    # both systems get the same points
    assert [r["params"] for r in runs[:6]] == [r["params"] for r in runs[6:]]


def test_lhs_is_reproducible_and_stratified(fmu_dir):
    keys = [f"plant.p{i}" for i in range(1, 6)]
    spec = SweepSpec(("twolink-ffb",), tuple(parse_range(f"{k}=-15%:15%") for k in keys), sample="lhs",
                     samples=20, sample_seed=3)
    a, b = expand_runs(spec, FMU_DIR), expand_runs(spec, FMU_DIR)
    assert a == b
    from fuzzycosim.fmus.two_link_arm.dynamics import ArmParams

    nominal = ArmParams().p
    for i, k in enumerate(keys):
        rel = np.array([r["params"][k] for r in a]) / nominal[i] - 1.0
        assert rel.min() >= -0.15 - 1e-12 and rel.max() <= 0.15 + 1e-12
        # Latin hypercube: one draw in each of the 20 strata of every axis
        strata = np.floor((rel + 0.15) / 0.3 * 20).astype(int)
        assert sorted(strata) == list(range(20))
    c = expand_runs(replace(spec, sample_seed=4), FMU_DIR)
    assert [r["params"] for r in c] != [r["params"] for r in a]


def test_seeds_go_to_every_seed_parameter(fmu_dir):
    runs = expand_runs(SweepSpec(("car-fuzzy-ekf",), seeds=parse_seeds("1..3")), FMU_DIR)
    assert [r["sets"] for r in runs] == [{"sensors.seed": float(s)} for s in (1, 2, 3)]
    with pytest.raises(SweepError, match="no parameter named seed"):
        expand_runs(SweepSpec(("pendulum-ffb",), seeds=(1, 2)), FMU_DIR)


def test_unknown_parameter_is_named_with_the_alternatives(fmu_dir):
    with pytest.raises(SweepError, match=r"--param plant\.mass: system pendulum-ffb has no such parameter "
                                         r"\(its plant has: .*plant\.m\b"):
        expand_runs(SweepSpec(("pendulum-ffb",), (parse_range("plant.mass=0:1:2"),)), FMU_DIR)


def test_spec_files_of_the_two_studies_parse():
    arm = load_sweep_spec(ROOT / "systems" / "sweeps" / "arm-robustness.yaml")
    assert arm["systems"] == ("twolink-ffb", "twolink-fb") and arm["samples"] == 100
    assert len(arm["params"]) == 11 and all(p.relative and p.high == pytest.approx(0.15) for p in arm["params"])
    car = load_sweep_spec(ROOT / "systems" / "sweeps" / "car-noise.yaml")
    assert len(car["systems"]) == 4 and car["seeds"] == tuple(range(1, 51))


# ---------------------------------------------------------------------- sweeps on clusters
SMALL = SweepSpec(("pendulum-ffb",), (parse_range("plant.m=-10%:10%:2"), parse_range("plant.l=0.4:0.6:2")),
                  stop=0.5)


@pytest.fixture(scope="module")
def small_reference(tmp_path_factory, fmu_dir):
    out = tmp_path_factory.mktemp("sweep-ref")
    meta = run_sweep(SMALL, out, workers=2, progress=False)
    return meta, read_table(out), out


def test_local_sweep_writes_table_metadata_and_plot(small_reference):
    meta, rows, out = small_reference
    assert meta["status"] == "complete" and meta["rows"] == 4 and meta["ok"] == 4
    assert meta["cluster"]["kind"] == "local" and meta["cluster"]["workers"] == 2
    assert [r["run"] for r in rows] == [0, 1, 2, 3]
    assert all(r["status"] == "ok" and r["error"] is None for r in rows)
    assert all(np.isfinite(r["max_abs_angle"]) and r["wall_time_s"] > 0 for r in rows)
    # a larger pole mass with the same force gives a different response: the metric sees the parameter
    assert len({round(r["max_abs_control"], 9) for r in rows}) == 4
    csv = (out / "results.csv").read_text().splitlines()
    assert len(csv) == 5 and csv[0].startswith('"run","system","point","seed","plant.m","plant.l"')
    saved = json.loads((out / "sweep.json").read_text())
    assert saved["specification"]["params"][0]["key"] == "plant.m"
    assert saved["versions"]["dask"] and saved["versions"]["pyarrow"]
    assert saved["summary"]["pendulum-ffb"]["max_abs_angle"]["n"] == 4
    assert (out / "summary.png").stat().st_size > 10_000
    # both workers took runs (one process per run, not threads in one)
    assert len({r["worker"] for r in rows}) == 2


def test_same_specification_gives_an_identical_table(small_reference, tmp_path):
    _, rows, _ = small_reference
    run_sweep(SMALL, tmp_path, workers=1, progress=False)
    assert _stable(read_table(tmp_path)) == _stable(rows)


def test_failed_run_is_a_row_and_the_sweep_goes_on(tmp_path, fmu_dir):
    spec = SweepSpec(("pendulum-ffb",), (parse_range("plant.l=-0.5:0.5:2"),), stop=0.2)
    meta = run_sweep(spec, tmp_path, workers=2, progress=False)
    rows = read_table(tmp_path)
    assert meta["failed"] == 1 and meta["ok"] == 1
    bad, good = rows
    assert bad["status"] == "failed" and "l" in bad["error"] and bad["max_abs_angle"] is None
    assert good["status"] == "ok" and good["error"] is None


def test_killed_worker_runs_are_retried_and_each_run_appears_once(tmp_path, fmu_dir):
    from dask.distributed import Client, LocalCluster

    spec = SweepSpec(("pendulum-ffb",), (parse_range("plant.m=-10%:10%:4"), parse_range("plant.l=0.4:0.6:2")),
                     stop=1.0)
    killed: list[int] = []

    def kill_the_worker_of_the_first_row(row):
        if not killed:
            pid = int(row["worker"].rsplit(":", 1)[1])
            killed.append(pid)
            os.kill(pid, signal.SIGKILL)  # it has its next run in hand by now

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0") as cluster:
        with Client(cluster) as client:
            before = set(client.run(os.getpid).values())
            meta = run_sweep(spec, tmp_path, scheduler=cluster.scheduler_address, progress=False,
                             on_row=kill_the_worker_of_the_first_row)
            after = set(client.run(os.getpid).values())
    rows = read_table(tmp_path)
    assert killed and killed[0] in before and killed[0] not in after  # the nanny started a new process
    assert [r["run"] for r in rows] == list(range(8))  # every run exactly once
    assert all(r["status"] == "ok" for r in rows) and meta["ok"] == 8
    lines = (tmp_path / "rows.jsonl").read_text().splitlines()
    assert sorted(json.loads(x)["run"] for x in lines) == list(range(8))
    ref = run_sweep(spec, tmp_path / "ref", workers=2, progress=False)
    assert ref["ok"] == 8 and _stable(read_table(tmp_path / "ref")) == _stable(rows)


def test_interrupt_keeps_finished_rows_and_resume_finishes(small_reference, tmp_path):
    _, reference, _ = small_reference
    seen = []

    def interrupt_after_two(row):
        seen.append(row["run"])
        if len(seen) == 2:
            raise KeyboardInterrupt

    with pytest.raises(SweepError, match=r"interrupted: 2 of 4 runs .*--resume"):
        run_sweep(SMALL, tmp_path, workers=2, progress=False, on_row=interrupt_after_two)
    meta = json.loads((tmp_path / "sweep.json").read_text())
    assert meta["status"] == "interrupted" and meta["rows"] == 2
    assert len(read_table(tmp_path)) == 2
    resumed = []
    meta = run_sweep(SMALL, tmp_path, workers=2, progress=False, resume=True,
                     on_row=lambda r: resumed.append(r["run"]))
    assert meta["status"] == "complete" and meta["rows"] == 4
    assert sorted(resumed) == sorted(set(range(4)) - set(seen))  # only the missing runs ran
    assert _stable(read_table(tmp_path)) == _stable(reference)
    other = SweepSpec(SMALL.systems, SMALL.params, stop=0.4)
    with pytest.raises(SweepError, match="holds a different sweep"):
        run_sweep(other, tmp_path, workers=1, progress=False, resume=True)


def _start(cmd, log):
    return subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, cwd=ROOT)


def test_both_studies_on_an_external_scheduler_on_loopback(tmp_path, fmu_dir):
    """``dask scheduler`` + ``dask worker`` started separately; the CLI submits to them; the
    table equals the local default's for the same (shortened) specification."""
    sched_file = tmp_path / "scheduler.json"
    log = (tmp_path / "dask.log").open("w")
    py = sys.executable
    sched = _start([py, "-m", "dask", "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                    "--scheduler-file", str(sched_file)], log)
    worker = None
    try:
        for _ in range(300):
            if sched_file.exists() and sched_file.stat().st_size:
                break
            time.sleep(0.1)
        address = json.loads(sched_file.read_text())["address"]
        worker = _start([py, "-m", "dask", "worker", address, "--nthreads", "1", "--nworkers", "2",
                         "--no-dashboard"], log)
        studies = [
            ("arm-robustness.yaml", ["--samples", "2", "--stop", "0.3"], 4),
            ("car-noise.yaml", ["--seeds", "1..2", "--stop", "0.05"], 8),
        ]
        for spec_file, extra, n in studies:
            spec = ["--spec", str(ROOT / "systems" / "sweeps" / spec_file), *extra, "--no-progress"]
            ext = subprocess.run([py, "-m", "fuzzycosim", "sweep", *spec, "--scheduler", address,
                                  "--out", str(tmp_path / f"ext-{spec_file}")], cwd=ROOT, capture_output=True,
                                 text=True, timeout=600)
            assert ext.returncode == 0, ext.stderr[-3000:]
            assert "external cluster" in ext.stdout
            loc = subprocess.run([py, "-m", "fuzzycosim", "sweep", *spec, "--workers", "2",
                                  "--out", str(tmp_path / f"loc-{spec_file}")], cwd=ROOT, capture_output=True,
                                 text=True, timeout=600)
            assert loc.returncode == 0, loc.stderr[-3000:]
            a, b = read_table(tmp_path / f"ext-{spec_file}"), read_table(tmp_path / f"loc-{spec_file}")
            assert len(a) == n and all(r["status"] == "ok" for r in a)
            assert _stable(a) == _stable(b)
            meta = json.loads((tmp_path / f"ext-{spec_file}" / "sweep.json").read_text())
            assert meta["cluster"]["kind"] == "external" and meta["cluster"]["scheduler"] == address
    finally:
        for p in (worker, sched):
            if p is not None:
                p.terminate()
                try:
                    p.wait(timeout=30)
                except subprocess.TimeoutExpired:
                    p.kill()
        log.close()
