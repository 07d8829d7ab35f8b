"""Sweeps on Dask: specification parsing, run counting and expansion, and sweeps on real
clusters (local default, a killed worker, interrupt and resume, resume refused after an
input changed, an external scheduler on loopback whose workers have no checkout)."""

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

from fuzzycosim.cluster import VersionMismatch, check_versions, input_hashes
from fuzzycosim.orchestrator.loader import load_system
from fuzzycosim.sweep import (
    VOLATILE_COLUMNS,
    SweepError,
    SweepSpec,
    count_runs,
    execute_run,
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


def test_a_huge_grid_is_counted_never_built():
    """1e10 grid points: one line with the count, at once and without memory; the limit is configurable."""
    huge = SweepSpec(("pendulum-ffb",), (parse_range("plant.m=0:1:100000"), parse_range("plant.l=0.1:1:100000")))
    assert count_runs(huge) == 10**10
    t0 = time.perf_counter()
    with pytest.raises(SweepError, match=r"^the sweep has 10,000,000,000 runs \(1 system\(s\) x 100000 x 100000 "
                                         r"grid points\), more than the limit of 100,000; .*--max-runs$"):
        expand_runs(huge, FMU_DIR)
    with pytest.raises(SweepError, match="10,000,000,000 runs"):  # the driver refuses before it builds anything
        run_sweep(huge, Path("/nonexistent/out"), build_dir=Path("/nonexistent/build"), progress=False)
    with pytest.raises(SweepError, match=r"1 system\(s\) x 10,000,000,000 samples"):
        expand_runs(SweepSpec(("pendulum-ffb",), (parse_range("plant.m=0:1"),), sample="lhs", samples=10**10),
                    FMU_DIR)
    with pytest.raises(SweepError, match=r"--seeds '1\.\.10000000000': 10,000,000,000 seeds"):
        parse_seeds("1..10000000000")
    assert time.perf_counter() - t0 < 1.0
    grid = SweepSpec(("pendulum-ffb", "pendulum-fb"), (parse_range("plant.m=-10%:10%:3"),))
    assert count_runs(grid) == 6
    with pytest.raises(SweepError, match="6 runs .* limit of 5"):
        expand_runs(grid, FMU_DIR, max_runs=5)
    assert len(expand_runs(grid, FMU_DIR, max_runs=6)) == 6


def test_cli_max_runs(capsys):
    from fuzzycosim.cli import main

    rc = main(["sweep", "pendulum-ffb", "--param", "plant.m=0:1:1000", "--param", "plant.l=0.1:1:1000",
               "--no-progress"])
    assert rc == 2
    assert capsys.readouterr().err.strip() == (
        "fuzzycosim: error: the sweep has 1,000,000 runs (1 system(s) x 1000 x 1000 grid points), more than "
        "the limit of 100,000; sweep fewer points or raise --max-runs")
    assert main(["sweep", "pendulum-ffb", "--param", "plant.m=0:1:3", "--max-runs", "2", "--no-progress"]) == 2
    assert "limit of 2;" in capsys.readouterr().err


def test_worker_with_another_version_is_one_line():
    import fuzzycosim

    class Workers:
        def __init__(self, found):
            self.found = found

        def run(self, function, *args, **kwargs):
            assert kwargs == {"on_error": "return"}
            return {address: (v if isinstance(v, Exception) else function(*args) if v is None else v)
                    for address, v in self.found.items()}

    mine = fuzzycosim.__version__
    assert check_versions(Workers({"tcp://10.0.0.2:4001": None})) == {"tcp://10.0.0.2:4001": mine}
    with pytest.raises(VersionMismatch, match=rf"^worker tcp://10\.0\.0\.3:4001 has fuzzycosim 0\.0\.9, this "
                                              rf"driver has {mine}; install the same version everywhere"):
        check_versions(Workers({"tcp://10.0.0.2:4001": None, "tcp://10.0.0.3:4001": "0.0.9"}))
    from importlib.metadata import PackageNotFoundError

    with pytest.raises(VersionMismatch, match=rf"^worker tcp://h:1 has no fuzzycosim installed \(this driver has "
                                              rf"{mine}\); install it there: pip install fuzzycosim=={mine}$"):
        check_versions(Workers({"tcp://h:1": PackageNotFoundError("fuzzycosim")}))


def test_inputs_of_a_sweep_cover_the_files_it_extends_and_the_fmus(fmu_dir):
    car = load_system("car-fuzzy-ekf")
    hashes = input_hashes(car, fmu_dir)
    assert [Path(f).name for f in hashes["files"]] == ["car-fuzzy-ekf.yaml", "car.yaml"]
    assert set(hashes["fmus"]) == {f"{c.fmu}.fmu" for c in car.components.values()}
    assert all(len(h) >= 16 for h in hashes["fmus"].values())
    assert input_hashes(car, fmu_dir, {"kinematic.k": 1.0})["structure"] != hashes["structure"]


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


def test_shipped_run_equals_the_run_in_place_and_resume_after_an_input_changed_is_refused(tmp_path, fmu_dir,
                                                                                          monkeypatch):
    """A run on the shipped system (FMUs and designed gains travel, trajectories come back) gives the
    row of the same run from the system file in place; --resume after the system file or an FMU
    changed is one line naming what changed."""
    import shutil

    system_file = tmp_path / "pendulum-copy.yaml"
    shutil.copy(ROOT / "systems" / "pendulum-ffb.yaml", system_file)
    spec = SweepSpec((str(system_file),), (parse_range("plant.m=-10%:10%:2"),), stop=0.3, trajectories=True)
    out = tmp_path / "out"
    meta = run_sweep(spec, out, workers=1, progress=False, build_dir=ROOT / "build")
    assert meta["ok"] == 2 and set(meta["inputs"][str(system_file)]["files"]) == {str(system_file)}
    rows = read_table(out)
    for r in rows:
        assert (out / "runs" / f"run{r['run']:05d}" / "results.csv").stat().st_size > 1000
        assert json.loads((out / "runs" / f"run{r['run']:05d}" / "run.json").read_text())["status"] == "ok"
    task = dict(expand_runs(spec, fmu_dir)[1], build_dir=str(ROOT / "build"), stop=0.3)
    in_place = execute_run(task)
    assert _stable([in_place]) == _stable([{k: v for k, v in rows[1].items() if k in in_place}])

    import fuzzycosim.sweep as sweep_module

    def rebuilt(system, fmu_dir, design=None):
        hashes = input_hashes(system, fmu_dir, design)
        hashes["fmus"] = {k: "0" * 16 for k in hashes["fmus"]}
        return hashes

    monkeypatch.setattr(sweep_module, "input_hashes", rebuilt)
    with pytest.raises(SweepError, match=r"^--resume: the inputs of the sweep in .* changed since it began \(FMU "
                                         r"\w+\.fmu of .*pendulum-copy\.yaml was rebuilt from other sources\); its "
                                         r"rows would mix two models"):
        run_sweep(spec, out, workers=1, progress=False, build_dir=ROOT / "build", resume=True)
    monkeypatch.undo()
    system_file.write_text(system_file.read_text() + "\n# edited\n")
    with pytest.raises(SweepError, match=rf"\(system file {system_file} changed\)"):
        run_sweep(spec, out, workers=1, progress=False, build_dir=ROOT / "build", resume=True)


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


def _without_checkout(env: dict[str, str]) -> dict[str, str]:
    """The environment with nothing that points into the checkout (PYTHONPATH and the
    checkout's virtual environment dropped, PATH entries inside the checkout removed)."""
    out = {k: v for k, v in env.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV", "PYTHONHOME")
           and str(ROOT) not in v}
    out["PATH"] = os.pathsep.join(p for p in env.get("PATH", "").split(os.pathsep) if p and str(ROOT) not in p)
    return out


@pytest.fixture(scope="module")
def stripped_cluster(tmp_path_factory, fmu_dir):
    """``dask scheduler`` and ``dask worker --nworkers 2`` on 127.0.0.1, the workers in a fresh
    virtual environment with fuzzycosim installed from a wheel (not editable: no path into the
    checkout), started in an empty folder with an environment stripped of the checkout.

    The third-party dependencies come from this environment's site-packages (listed in a
    ``.pth``: nothing is downloaded; a ``.pth`` of that folder itself, such as an editable
    install's, is not processed there). What the workers can import of the project is the
    installed wheel only, which the fixture checks from inside a worker."""
    import shutil

    base = tmp_path_factory.mktemp("stripped")
    venv = base / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True, capture_output=True)
    py = venv / "bin" / "python"
    site = Path(subprocess.run([str(py), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                               capture_output=True, text=True, check=True).stdout.strip())
    (site / "_fcs_test_deps.pth").write_text("\n".join(p for p in sys.path if p.endswith("site-packages")) + "\n")
    src = base / "src"  # a copy: building in place would leave build/lib in the checkout
    shutil.copytree(ROOT, src, ignore=shutil.ignore_patterns(".venv", "build", "runs", ".git", "__pycache__",
                                                             "*.egg-info", ".pytest_cache", ".ruff_cache"))
    pip = subprocess.run([str(py), "-m", "pip", "install", "--quiet", "--no-deps", str(src)], capture_output=True,
                         text=True, timeout=600, check=False)
    assert pip.returncode == 0, pip.stderr[-2000:]
    shutil.rmtree(src)
    cwd, tmp = base / "cwd", base / "tmp"
    cwd.mkdir()
    tmp.mkdir()
    env = {**_without_checkout(dict(os.environ)), "TMPDIR": str(tmp)}
    where = subprocess.run([str(py), "-c", "import fuzzycosim, sys; print(fuzzycosim.__file__); print(sys.path)"],
                           cwd=cwd, env=env, capture_output=True, text=True, check=True).stdout.splitlines()
    assert where[0].startswith(str(site)), where  # the installed copy, not the checkout
    log = (base / "dask.log").open("w")
    sched_file = base / "scheduler.json"

    def start(*args):
        return subprocess.Popen([str(py), "-m", "dask", *args], stdout=log, stderr=subprocess.STDOUT, cwd=cwd,
                                env=env)

    procs = [start("scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                   "--scheduler-file", str(sched_file))]
    try:
        for _ in range(300):
            if sched_file.exists() and sched_file.stat().st_size:
                break
            time.sleep(0.1)
        address = json.loads(sched_file.read_text())["address"]
        procs.append(start("worker", address, "--nthreads", "1", "--nworkers", "2", "--no-dashboard",
                           "--host", "127.0.0.1"))
        from dask.distributed import Client

        with Client(address, timeout="30s") as client:
            client.wait_for_workers(2, timeout=120)
            files = client.run(eval, "__import__('fuzzycosim').__file__")
            cwds = client.run(os.getcwd)
        assert all(f.startswith(str(site)) for f in files.values()), files
        assert set(cwds.values()) == {str(cwd)}
        yield {"address": address, "cwd": cwd, "tmp": tmp}
    finally:
        for p in reversed(procs):
            p.terminate()
            try:
                p.wait(timeout=30)
            except subprocess.TimeoutExpired:
                p.kill()
        log.close()


@pytest.mark.slow
def test_workers_without_the_checkout_run_every_system_and_the_studies(stripped_cluster, tmp_path):
    """The CLI on the driver submits to workers that have only fuzzycosim installed (no checkout,
    no build folder, no shared disk): every bundled system runs, and the tables (every bundled
    system; the arm study, swept parameters; the car study, seeds and trajectories) equal
    the local cluster's. Nothing of the runs is left on the workers' disks."""
    from fuzzycosim.orchestrator.loader import available_systems

    address = stripped_cluster["address"]
    py = sys.executable
    studies = [
        ("all", [*available_systems(), "--stop", "0.02"], len(available_systems())),
        ("arm", ["--spec", str(ROOT / "systems" / "sweeps" / "arm-robustness.yaml"), "--samples", "2",
                 "--stop", "0.3"], 4),
        ("car", ["--spec", str(ROOT / "systems" / "sweeps" / "car-noise.yaml"), "--seeds", "1..2", "--stop", "0.05",
                 "--trajectories"], 8),
    ]
    for name, args, n in studies:
        common = [py, "-m", "fuzzycosim", "sweep", *args, "--no-progress"]
        ext = subprocess.run([*common, "--scheduler", address, "--out", str(tmp_path / f"ext-{name}")], cwd=ROOT,
                             capture_output=True, text=True, timeout=600)
        assert ext.returncode == 0, ext.stderr[-3000:]
        assert "external cluster" in ext.stdout
        loc = subprocess.run([*common, "--workers", "2", "--out", str(tmp_path / f"loc-{name}")], cwd=ROOT,
                             capture_output=True, text=True, timeout=600)
        assert loc.returncode == 0, loc.stderr[-3000:]
        a, b = read_table(tmp_path / f"ext-{name}"), read_table(tmp_path / f"loc-{name}")
        assert len(a) == n and all(r["status"] == "ok" for r in a), [r["error"] for r in a]
        assert _stable(a) == _stable(b)
        meta = json.loads((tmp_path / f"ext-{name}" / "sweep.json").read_text())
        assert meta["cluster"]["kind"] == "external" and meta["cluster"]["scheduler"] == address
    for run in range(8):  # the trajectories came back to the driver, identical
        for f in ("results.csv", "run.json"):
            assert (tmp_path / "ext-car" / "runs" / f"run{run:05d}" / f).exists()
        assert ((tmp_path / "ext-car" / "runs" / f"run{run:05d}" / "results.csv").read_bytes()
                == (tmp_path / "loc-car" / "runs" / f"run{run:05d}" / "results.csv").read_bytes())
    assert not list(stripped_cluster["cwd"].iterdir())
    left = [p for p in stripped_cluster["tmp"].rglob("*") if p.name in ("results.csv", "run.json")]
    assert not left, left
    # each worker holds each FMU at most once (one folder per content hash), whatever the number of runs
    from dask.distributed import Client

    used = {load_system(s).resolve_fmu(c.fmu, ROOT / "build" / "fmus") for s in available_systems()
            for c in load_system(s).components.values()}
    with Client(address, timeout="30s") as client:  # on loopback the workers' folders can be listed here
        folders = [Path(w["local_directory"]) / "fuzzycosim" / "fmus"
                   for w in client.scheduler_info()["workers"].values()]
    assert len(folders) == 2
    seen: set[str] = set()
    for folder in folders:  # a worker writes an FMU when it first runs a system that uses it, once
        names = [f.name for f in folder.rglob("*.fmu")]
        assert len(names) == len(set(names)) and set(names) <= {p.name for p in used}
        seen |= set(names)
    assert seen == {p.name for p in used}


@pytest.mark.slow
def test_a_worker_without_the_checkout_that_dies_is_replaced(stripped_cluster, tmp_path):
    """A worker process killed mid-sweep is restarted by its nanny; the replacement receives the
    FMUs from its peer and the table is complete, each run once, equal to the local cluster's."""
    from dask.distributed import Client

    spec = SweepSpec(("pendulum-ffb",), (parse_range("plant.m=-10%:10%:4"), parse_range("plant.l=0.4:0.6:2")),
                     stop=1.0)
    killed: list[int] = []

    def kill_the_worker_of_the_first_row(row):
        if not killed:
            pid = int(row["worker"].rsplit(":", 1)[1])
            killed.append(pid)
            os.kill(pid, signal.SIGKILL)  # it has its next run in hand by now

    address = stripped_cluster["address"]
    with Client(address, timeout="30s") as client:  # closed before the sweep: one client at a time
        before = set(client.run(os.getpid).values())
    meta = run_sweep(spec, tmp_path / "ext", scheduler=address, progress=False, build_dir=ROOT / "build",
                     on_row=kill_the_worker_of_the_first_row)
    with Client(address, timeout="30s") as client:
        client.wait_for_workers(2, timeout=120)
        after = set(client.run(os.getpid).values())
    rows = read_table(tmp_path / "ext")
    assert killed and killed[0] in before and killed[0] not in after and len(after) == 2
    assert [r["run"] for r in rows] == list(range(8)) and meta["ok"] == 8
    ref = run_sweep(spec, tmp_path / "ref", workers=2, progress=False, build_dir=ROOT / "build")
    assert ref["ok"] == 8 and _stable(read_table(tmp_path / "ref")) == _stable(rows)
