"""Running sweeps: results.csv, resumability, failures, process pool and dask executors.

The trials here are a fake of ``asvsim.mission.run.run_trial`` with the same contract (writes
config.toml, metrics.csv, then summary.json; logs each run), so these tests check the
sweep machinery alone, in a fraction of a second per trial.
"""

import csv
import json
import math
import os
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest

from asvsim.errors import ConfigError
from asvsim.core.config import bounds, dumps_toml, to_mapping
from asvsim.errors import ExecutorError
from asvsim.experiments.executors import DaskExecutor, LocalExecutor
from asvsim.core.fingerprint import code_fingerprint, source_files
from asvsim.core.io import atomic_write_csv, atomic_write_json, atomic_write_npz, atomic_write_text
from asvsim.core.rng import stream
from asvsim.errors import SweepError
from asvsim.core.lock import FolderLock, Owner
from asvsim.experiments.sweep import TrialTask, run_sweep, run_task
from asvsim.experiments.config import SweepConfig
from tests.experiments.faults import make_partial_of

RUNNER = "tests.experiments.test_sweep_run:fake_trial"
FAILING_SEED = 66  # fake_trial raises on it
CRASHING_SEED = 13  # crashing_trial kills its process on it


@dataclass(frozen=True)
class FakeTrialConfig:
    """A stand-in for the trial configuration with the fields a sweep sets (shared by the
    sweep tests)."""

    world: str = "lake"
    planner: str = field(default="informative", metadata=bounds(
        choices=("informative", "lawnmower-high", "lawnmower-low", "random")))
    platform: str = field(default="kinematic", metadata=bounds(choices=("kinematic", "mujoco")))
    rho0: float = field(default=0.6, metadata=bounds(gt=0, le=1))
    seed: int = field(default=0, metadata=bounds(ge=0))
    samples: int = field(default=40, metadata=bounds(ge=1))
    capacity: int = field(default=100, metadata=bounds(ge=1))
    start_xy: tuple[float, float] | None = None  # accepted and ignored, as a harmless change


#: Per planner: (initial NMSE, decay samples, floor, fraction of `samples` the path lasts).
CURVES = {"informative": (1.0, 10.0, 0.05, 1.0), "lawnmower-high": (1.0, 30.0, 0.08, 0.9),
          "lawnmower-low": (1.0, 25.0, 0.2, 0.5), "random": (1.0, 20.0, 0.1, 1.0)}
TRUTH_VAR = 4.0  # variance of the fake truth [m^2], so MSE = 4 NMSE


def fake_curve(cfg) -> np.ndarray:
    """The fake trial's NMSE after each sample: a noisy exponential decay per planner, to a
    floor that rises as the capacity shrinks (as a smaller SOGP maps worse)."""
    a, tau, floor, frac = CURVES[cfg.planner]
    floor *= (100 / cfg.capacity) ** 0.5
    n = np.arange(1, max(2, int(cfg.samples * frac)) + 1)
    noise = stream(cfg.seed, "fake.noise").normal(0, 0.01, n.size)
    return np.maximum(a * np.exp(-n / tau) * (0.6 + cfg.rho0 / 2) + floor + noise, 1e-3)


def fake_trial(cfg, out_dir, progress=False, figures=False):
    """Writes what run_trial writes (config first, summary last; model.npz with the keys
    asvsim plot reads); fails on seed FAILING_SEED."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    with open(out.parent / "runs.log", "a") as fh:
        fh.write(out.name + "\n")
    atomic_write_text(out / "config.toml", dumps_toml(to_mapping(cfg)))
    if cfg.seed == FAILING_SEED:
        raise RuntimeError("sounder fault")
    nmse = fake_curve(cfg)
    n = np.arange(1, nmse.size + 1)
    atomic_write_csv(out / "metrics.csv",
                     ["sample", "sim_time_s", "distance_m", "mse", "nmse", "mean_var", "n_bv",
                      "reestimated"],
                     zip(n, n * 1.0, n * 1.5, nmse * TRUTH_VAR, nmse, nmse, np.minimum(n, 100),
                         (n % 17 == 0).astype(int)))
    x, y = np.linspace(-20, 20, 9), np.linspace(-10, 10, 5)
    truth = 5 + np.add.outer(y / 10, x / 20)
    atomic_write_npz(out / "model.npz", x=x, y=y, truth=truth, mean=truth + nmse[-1],
                     var=np.full_like(truth, nmse[-1]), bv_inputs=np.array([[0.0, 0.0], [5, 5]]),
                     path_true=np.column_stack([n * 0.1, n * 0.05]))
    summary = {"world": cfg.world, "planner": cfg.planner, "platform": cfg.platform,
               "seed": cfg.seed, "samples": int(n[-1]), "final_mse": float(nmse[-1] * TRUTH_VAR),
               "final_nmse": float(nmse[-1]), "distance_m": float(n[-1] * 1.5),
               "sim_time_s": float(n[-1]), "wall_time_s": 0.01, "reestimations": [3, 9],
               "code_fingerprint": code_fingerprint()}
    atomic_write_json(out / "summary.json", summary)
    return summary


def crashing_trial(cfg, out_dir, progress=False, figures=False):
    """fake_trial, except that on seed CRASHING_SEED it kills its process (as a native fault
    in MuJoCo would)."""
    if cfg.seed == CRASHING_SEED:
        os._exit(3)
    return fake_trial(cfg, out_dir, progress, figures)


def overtaken_trial(cfg, out_dir, progress=False, figures=False):
    """A trial another run finishes while it runs: its own final rename then fails, leaving
    the partial folder it was assembled in."""
    from asvsim.core.lock import make_partial

    (make_partial(Path(out_dir)) / "metrics.csv").write_text("sample\n")
    fake_trial(cfg, out_dir, progress, figures)
    raise OSError(39, "Directory not empty")


def run_fake(sweep, out, executor=None, runner=RUNNER, **kw):
    """Run ``sweep`` with the fake trials (in this process unless an executor is given)."""
    return run_sweep(sweep, out, executor or LocalExecutor(in_process=True), runner=runner,
                     config_cls=FakeTrialConfig, progress=False, **kw)


def read_rows(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def runs_logged(out):
    log = Path(out) / "runs.log"
    return log.read_text().split() if log.exists() else []


def sweep_of(**kw):
    base = dict(planners=("informative", "random"), seeds=(0, 1), trial={"samples": 30})
    return SweepConfig(**{**base, **kw})


def test_results_csv_matches_each_trials_summary(tmp_path):
    sweep = sweep_of(rho0=(0.3, 0.9))
    outcome = run_fake(sweep, tmp_path)
    assert (outcome.ran, outcome.reused, outcome.failed) == (8, 0, 0)
    rows = read_rows(tmp_path / "results.csv")
    assert len(rows) == 8 and all(r["status"] == "done" for r in rows)
    for r in rows:
        summary = json.loads((tmp_path / r["trial_id"] / "summary.json").read_text())
        assert float(r["final_nmse"]) == summary["final_nmse"]
        assert int(r["samples"]) == summary["samples"]
        assert float(r["reestimations"]) == len(summary["reestimations"])
        assert (r["planner"], int(r["seed"])) == (summary["planner"], summary["seed"])
    assert (tmp_path / "sweep.toml").is_file()
    assert not list(tmp_path.glob(".*.tmp"))


def test_finished_trials_are_not_rerun_and_interrupted_ones_are(tmp_path, dead_owner):
    sweep = sweep_of()
    run_fake(sweep, tmp_path)
    first = sorted(runs_logged(tmp_path))
    assert len(first) == 4
    # Simulate an interruption: one trial lost its summary (killed before writing it)
    # and left a stray partial file behind.
    victim = tmp_path / first[0]
    (victim / "summary.json").unlink()
    (victim / "partial.npz").write_text("half")
    # ...and another was killed while its folder was still being assembled.
    killed = make_partial_of(tmp_path / first[1], dead_owner)
    (tmp_path / first[1] / "summary.json").unlink()
    outcome = run_fake(sweep, tmp_path)
    assert (outcome.ran, outcome.reused) == (2, 2)
    assert sorted(runs_logged(tmp_path)) == sorted(first + first[:2])
    assert (victim / "summary.json").is_file() and not (victim / "partial.npz").exists()
    assert not killed.exists()
    # Extending the sweep by a seed (a change of its axes, so --force) runs only the new trials.
    outcome = run_fake(sweep_of(seeds=(0, 1, 2)), tmp_path, force=True)
    assert (outcome.ran, outcome.reused) == (2, 4)
    assert outcome.rows[-1]["seed"] == 2


def test_partial_folders_are_removed_only_when_their_owner_is_gone(tmp_path, dead_owner, caplog):
    """A partial folder whose owner lives (this process), is on another host, or is not
    recorded (made before owners were) is left alone, named in a warning; a dead owner's goes,
    also one of a trial no longer in the sweep."""
    sweep = sweep_of(planners=("random",), seeds=(0,))
    trial = tmp_path / "lake__random__kinematic__rho0.6__seed0"
    here = Owner.current()
    kept = [make_partial_of(trial, here, "live0000"),
            make_partial_of(trial, Owner("elsewhere.example", dead_owner.pid, dead_owner.start),
                            "other000"),
            tmp_path / f".{trial.name}.partial-k3j_x9q2"]
    kept[-1].mkdir()
    dead = [make_partial_of(trial, dead_owner, "dead0000"),
            make_partial_of(trial, Owner(here.host, here.pid, here.start + 1), "reused00"),
            make_partial_of(tmp_path / "old_trial", dead_owner)]
    outcome = run_fake(sweep, tmp_path)
    assert outcome.ran == 1 and [r["status"] for r in read_rows(tmp_path / "results.csv")] == \
        ["done"]
    assert all(p.is_dir() for p in kept) and not any(p.exists() for p in dead)
    warning = [r.getMessage() for r in caplog.records if "partial" in r.getMessage()]
    assert len(warning) == 1 and all(p.name in warning[0] for p in kept)


def test_changed_axes_are_refused_and_force_keeps_every_finished_result(tmp_path):
    run_fake(sweep_of(planners=("informative", "random", "lawnmower-low")), tmp_path)
    before = {r["trial_id"]: r for r in read_rows(tmp_path / "results.csv")}
    toml = (tmp_path / "sweep.toml").read_text()
    with pytest.raises(SweepError, match=r"holds a sweep with planners = \['informative', "
                                         r"'random', 'lawnmower-low'\], not \['random'\].*--force"):
        run_fake(sweep_of(planners=("random",)), tmp_path)
    with pytest.raises(SweepError, match=r"seeds = \[0, 1\], not \[0, 1, 2\]"):
        run_fake(sweep_of(planners=("informative", "random", "lawnmower-low"), seeds=(0, 1, 2)),
                 tmp_path)
    assert (tmp_path / "sweep.toml").read_text() == toml
    assert {r["trial_id"]: r for r in read_rows(tmp_path / "results.csv")} == before
    # With force: the new settings run (one new trial), and no finished row is dropped, now
    # or on a later resume of the new settings.
    narrow = sweep_of(planners=("random",), seeds=(0, 1, 2))
    for _ in range(2):
        outcome = run_fake(narrow, tmp_path, force=True)
        rows = {r["trial_id"]: r for r in read_rows(tmp_path / "results.csv")}
        assert set(rows) == set(before) | {"lake__random__kinematic__rho0.6__seed2"}
        assert all(rows[t] == before[t] for t in before)
        assert outcome.kept == 4 and len(outcome.rows) == 7
    assert runs_logged(tmp_path).count("lake__random__kinematic__rho0.6__seed2") == 1
    # results.csv lists the sweep's own trials first, in its order, then the kept ones by name.
    ids = [r["trial_id"] for r in read_rows(tmp_path / "results.csv")]
    assert ids[:3] == [f"lake__random__kinematic__rho0.6__seed{s}" for s in (0, 1, 2)]
    assert ids[3:] == sorted(ids[3:])


def test_a_second_sweep_into_a_held_folder_is_refused_naming_the_holder(tmp_path):
    holder = FolderLock(tmp_path)
    assert holder.acquire() is None
    try:
        me = Owner.current()
        with pytest.raises(SweepError, match=rf"another sweep holds this folder \(pid {me.pid} "
                                             rf"on host {re.escape(me.host)} since 20"):
            run_fake(sweep_of(), tmp_path)
    finally:
        holder.release()
    assert not any(p.is_dir() for p in tmp_path.iterdir())  # nothing ran
    run_fake(sweep_of(), tmp_path)
    assert not (tmp_path / "sweep.lock").exists()  # released at the end


def test_a_trial_finished_meanwhile_is_reported_not_redone(tmp_path):
    """run_task finds a folder finished by another run: before starting, or when its own
    rename fails because the other one got there first."""
    cfg = FakeTrialConfig(seed=5)
    first = TrialTask("t", str(tmp_path / "t"), cfg, False, RUNNER)
    assert run_task(first)[2] == ""
    assert run_task(first) == ("t", json.loads((tmp_path / "t/summary.json").read_text()), "")
    assert runs_logged(tmp_path) == ["t"]
    late = TrialTask("u", str(tmp_path / "u"), cfg, False,
                     "tests.experiments.test_sweep_run:overtaken_trial")
    tid, summary, error = run_task(late)
    assert error == "" and summary["seed"] == 5 and not (tmp_path / "u/error.txt").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["runs.log", "t", "u"]


def test_finished_trial_of_another_configuration_is_an_error_before_any_run(tmp_path):
    run_fake(sweep_of(), tmp_path)
    before = runs_logged(tmp_path)
    with pytest.raises(SweepError, match=r"trial\.samples = 30, not 50"):
        run_fake(sweep_of(trial={"samples": 50}), tmp_path)
    # --force changes the sweep's settings, never a finished trial's results.
    with pytest.raises(SweepError, match="samples: expected 50, found 30"):
        run_fake(sweep_of(trial={"samples": 50}), tmp_path, force=True)
    assert runs_logged(tmp_path) == before


def test_config_difference_names_the_nested_key():
    from asvsim.experiments.sweep import _first_difference

    a = {"gp": {"noise_var": 0.1, "tol": 1.0}, "samples": 5}
    assert _first_difference(a, a) is None
    assert _first_difference(a, {"gp": {"noise_var": 0.2, "tol": 1.0}, "samples": 5}) == \
        ("gp.noise_var", 0.1, 0.2)
    assert _first_difference(a, {"gp": {"noise_var": 0.1}, "samples": 5}) == \
        ("gp.tol", 1.0, None)


def test_a_failing_trial_is_recorded_and_the_others_finish(tmp_path):
    sweep = sweep_of(seeds=(0, FAILING_SEED))
    outcome = run_fake(sweep, tmp_path)
    assert outcome.failed == 2
    rows = {r["trial_id"]: r for r in read_rows(tmp_path / "results.csv")}
    broken = [r for r in rows.values() if int(r["seed"]) == FAILING_SEED]
    assert len(broken) == 2
    assert all(r["status"] == "failed" and "sounder fault" in r["error"] for r in broken)
    assert all(math.isnan(float(r["final_mse"])) for r in broken)
    assert all(r["status"] == "done" for r in rows.values() if int(r["seed"]) == 0)
    assert "sounder fault" in (tmp_path / broken[0]["trial_id"] / "error.txt").read_text()
    # The failed ones are retried next time; the finished ones are not.
    outcome = run_fake(sweep, tmp_path)
    assert (outcome.ran, outcome.reused) == (2, 2)


def test_a_crashed_worker_fails_its_trial_and_the_sweep_goes_on(tmp_path):
    # Two trials before the crashing one and two after, on two workers: the bystander in
    # flight when its process died, and those still queued, must all finish.
    sweep = sweep_of(planners=("informative",), seeds=(0, 1, CRASHING_SEED, 2, 3))
    outcome = run_fake(sweep, tmp_path, LocalExecutor(2), runner="tests.experiments.test_sweep_run:crashing_trial")
    assert (outcome.ran, outcome.failed) == (5, 1)
    rows = {int(r["seed"]): r for r in read_rows(tmp_path / "results.csv")}
    crashed = rows.pop(CRASHING_SEED)
    assert crashed["status"] == "failed" and "worker process died" in crashed["error"]
    assert "worker process died" in (tmp_path / crashed["trial_id"] / "error.txt").read_text()
    assert all(r["status"] == "done" for r in rows.values())
    # (a bystander in flight beside the crash is rerun, so it may be logged twice)
    assert set(runs_logged(tmp_path)) == {r["trial_id"] for r in rows.values()}
    # Each bystander's results are those of an undisturbed run.
    run_fake(sweep_of(planners=("informative",), seeds=(0, 1, 2, 3)), tmp_path / "ref")
    for r in rows.values():
        assert (tmp_path / r["trial_id"] / "metrics.csv").read_bytes() == \
            (tmp_path / "ref" / r["trial_id"] / "metrics.csv").read_bytes()


def test_finished_trial_of_other_code_is_an_error_before_any_run(tmp_path):
    run_fake(sweep_of(), tmp_path)
    before = runs_logged(tmp_path)
    stale = tmp_path / sorted(before)[1]
    summary = json.loads((stale / "summary.json").read_text())
    summary["code_fingerprint"] = "0" * 64
    atomic_write_json(stale / "summary.json", summary)
    with pytest.raises(SweepError, match=rf"{stale.name}: finished trial ran on other code "
                                         r"\(code fingerprint 000000000000.*another --out"):
        run_fake(sweep_of(), tmp_path)
    del summary["code_fingerprint"]  # a trial of a version that did not record it
    atomic_write_json(stale / "summary.json", summary)
    with pytest.raises(SweepError, match="no code fingerprint"):
        run_fake(sweep_of(), tmp_path)
    assert runs_logged(tmp_path) == before


def test_unloadable_world_is_an_error_before_any_folder(tmp_path):
    for world in ("lake:x", "nowhere", str(tmp_path / "missing.csv")):
        with pytest.raises(ConfigError, match="worlds: .*" + re.escape(world.split("/")[-1])):
            run_fake(sweep_of(worlds=("lake", world)), tmp_path / "out")
    assert not (tmp_path / "out").exists()


def test_process_pool_gives_the_same_files_as_serial(tmp_path):
    sweep = sweep_of(seeds=(0, 1, 2))
    run_fake(sweep, tmp_path / "a")
    run_fake(sweep, tmp_path / "b", LocalExecutor(2))
    assert (tmp_path / "a/results.csv").read_bytes() == (tmp_path / "b/results.csv").read_bytes()
    for folder in (tmp_path / "a").iterdir():
        if folder.is_dir():
            for f in folder.iterdir():
                assert f.read_bytes() == (tmp_path / "b" / folder.name / f.name).read_bytes()


def test_dask_local_cluster_runs_the_sweep(tmp_path):
    distributed = pytest.importorskip("distributed")
    sweep = sweep_of()
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster:
        executor = DaskExecutor(cluster.scheduler_address)
        try:
            outcome = run_fake(sweep, tmp_path / "dask", executor)
        finally:
            executor.close()
    assert (outcome.ran, outcome.failed) == (4, 0)
    run_fake(sweep, tmp_path / "local")
    assert (tmp_path / "dask/results.csv").read_bytes() == \
        (tmp_path / "local/results.csv").read_bytes()


def test_dask_worker_processes_run_a_real_trial_as_the_local_pool_does(tmp_path):
    """The real trial (kinematic, 40 samples) in dask worker processes: the task function,
    its configuration and the trial's imports must survive pickling to another process."""
    distributed = pytest.importorskip("distributed")
    sweep = SweepConfig(planners=("informative",), seeds=(0,),
                        trial={"samples": 40, "duration_s": 0.0})
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        executor = DaskExecutor(cluster.scheduler_address)
        try:
            outcome = run_sweep(sweep, tmp_path / "dask", executor, progress=False)
        finally:
            executor.close()
    assert (outcome.ran, outcome.failed) == (1, 0)
    run_sweep(sweep, tmp_path / "local", LocalExecutor(1), progress=False)
    for name in ("results.csv", f"{outcome.rows[0]['trial_id']}/metrics.csv"):
        assert (tmp_path / "dask" / name).read_bytes() == (tmp_path / "local" / name).read_bytes()
    summary = json.loads((tmp_path / "dask" / outcome.rows[0]["trial_id"] /
                          "summary.json").read_text())
    assert summary["samples"] == 40 and summary["code_fingerprint"] == code_fingerprint()


def test_fingerprint_covers_every_package_source_and_model_file():
    import asvsim
    import learning
    import planning

    expected = set()
    for package, pattern in ((asvsim, "*.py"), (asvsim, "*.xml"), (learning, "*.py"),
                             (planning, "*.py")):
        top = Path(package.__file__).parent
        expected |= {f"{package.__name__}/{p.relative_to(top).as_posix()}" for p in
                     top.rglob(pattern)}
    assert {"asvsim/mission/trial.py", "asvsim/core/config.py", "asvsim/experiments/config.py",
            "learning/sogp.py", "asvsim/models/otter.xml"} <= expected
    names = [name for name, _ in source_files()]
    assert names == sorted(expected)
    assert re.fullmatch("[0-9a-f]{64}", code_fingerprint())


def test_unreachable_scheduler_is_a_clear_error():
    pytest.importorskip("distributed")
    with pytest.raises(ExecutorError,
                       match=r"cannot reach the dask scheduler at 'tcp://127\.0\.0\.1:9'"):
        DaskExecutor("tcp://127.0.0.1:9", timeout_s=1.0)


def test_bad_worker_count_is_a_clear_error():
    with pytest.raises(ExecutorError, match="--workers"):
        LocalExecutor(0)
