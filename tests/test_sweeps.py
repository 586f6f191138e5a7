"""Sweeps at scale: launchers, failures that do not stop a sweep, kills, resume, rerun."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from msev_cli.log import read_log
from msev_cli.simulate import execute

SMALL = ["plant=armax", "samples=60", "model.order=2"]


def logs_below(path):
    return sorted(path.rglob("log.h5"))


def test_a_failing_job_does_not_stop_the_sweep_and_exits_nonzero(tmp_path, msev):
    # plant.a=[-2.2,1.3] is unstable: that job diverges; the other completes
    proc = msev(
        "run", "-m", "plant=armax", "samples=300", "model.order=2",
        "plant.a=[-1.5,0.7],[-2.2,1.3]", "hydra.sweep.dir=sw", cwd=tmp_path,
    )  # fmt: skip
    assert proc.returncode == 1
    assert "1 job(s) of the sweep failed" in proc.stderr and "max_error" in proc.stderr
    statuses = sorted(read_log(p).status for p in logs_below(tmp_path / "sw"))
    assert statuses == ["complete", "failed"]
    report = msev("report", "sw", cwd=tmp_path)
    assert "complete" in report.stdout and "failed" in report.stdout


@pytest.mark.slow
def test_joblib_launcher_runs_the_sweep_in_parallel_processes(tmp_path, msev):
    proc = msev(
        "run", "-m", "hydra/launcher=joblib", "hydra.launcher.n_jobs=2", *SMALL,
        "seed=1,2,3", "hydra.sweep.dir=sw", cwd=tmp_path,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert len(logs_below(tmp_path / "sw")) == 3
    assert "Joblib.Parallel(n_jobs=2," in proc.stdout  # Hydra's launcher line (its log: stdout)


@pytest.mark.slow
def test_ray_launcher_runs_a_sweep_on_a_local_ray_instance(tmp_path, msev):
    pytest.importorskip("ray", reason="the optional extra msev[ray]")
    proc = msev(
        "run", "-m", "hydra/launcher=ray_local", "+hydra.launcher.ray.init.num_cpus=2", *SMALL,
        "seed=1,2,3,4", "hydra.sweep.dir=sw", cwd=tmp_path, timeout=600,
        env={"RAY_USAGE_STATS_ENABLED": "0"},
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "Ray Launcher is launching 4 jobs" in proc.stdout + proc.stderr
    logs = logs_below(tmp_path / "sw")
    assert len(logs) == 4 and all(read_log(p, data=False).complete for p in logs)
    assert "include_dashboard': False" in proc.stdout + proc.stderr


@pytest.mark.slow
def test_submitit_local_launcher_runs_the_same_machinery(tmp_path, msev):
    proc = msev(
        "run", "-m", "hydra/launcher=submitit_local", "hydra.launcher.timeout_min=5", *SMALL,
        "seed=1,2", "hydra.sweep.dir=sw", cwd=tmp_path, timeout=600,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert [read_log(p).status for p in logs_below(tmp_path / "sw")] == ["complete"] * 2


def test_slurm_launcher_config_composes_with_msev_defaults():
    from hydra import compose, initialize_config_module

    with initialize_config_module(config_module="msev_cli.conf", version_base="1.3"):
        cfg = compose("config", overrides=["hydra/launcher=slurm"], return_hydra_config=True)
    launcher = cfg.hydra.launcher
    assert launcher._target_.endswith("SlurmLauncher")
    assert (launcher.timeout_min, launcher.cpus_per_task, launcher.mem_gb) == (30, 1, 2)


def test_sigkill_mid_run_leaves_no_log_that_reads_as_complete(tmp_path):
    env = {**os.environ, "HYDRA_FULL_ERROR": "0"}
    proc = subprocess.Popen(
        [sys.executable, "-m", "msev_cli", "run", "plant=armax", "samples=2000000",
         "model.order=2", "hydra.run.dir=killed"],
        cwd=tmp_path, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )  # fmt: skip
    deadline = time.time() + 60
    while not (tmp_path / "killed" / ".hydra").exists() and time.time() < deadline:
        time.sleep(0.2)
    time.sleep(1.0)  # well inside the simulation of 2e6 samples
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=30)
    assert proc.returncode == -signal.SIGKILL
    assert (tmp_path / "killed" / ".hydra").exists()
    assert not (tmp_path / "killed" / "log.h5").exists()


def _loky_workers(parent):
    """PIDs of the joblib (loky) worker processes of ``parent``, from /proc."""
    pids = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            ppid = int(stat.read_text().rsplit(")", 1)[1].split()[1])
            cmdline = (stat.parent / "cmdline").read_bytes().decode(errors="replace")
        except (OSError, IndexError, ValueError):
            continue
        if ppid == parent and "loky" in cmdline and "resource_tracker" not in cmdline:
            pids.append(int(stat.parent.name))
    return pids


@pytest.mark.slow
@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="reads worker PIDs from /proc")
def test_a_killed_worker_stops_the_sweep_with_a_summary_and_resume_finishes_it(tmp_path, msev):
    args = [
        "run", "-m", "hydra/launcher=joblib", "hydra.launcher.n_jobs=2", "plant=armax",
        "model.order=2", "samples=40000", "seed=1,2", "hydra.sweep.dir=sw",
    ]  # fmt: skip
    env = {**os.environ, "HYDRA_FULL_ERROR": ""}
    proc = subprocess.Popen(
        [sys.executable, "-m", "msev_cli", *args], cwd=tmp_path, env=env,
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    deadline = time.time() + 60
    while len(_loky_workers(proc.pid)) < 2 and time.time() < deadline:
        time.sleep(0.2)
    time.sleep(2.0)  # both workers are inside their job (about 10 s each on a quiet machine)
    workers = _loky_workers(proc.pid)
    assert workers, "no joblib worker found"
    os.kill(workers[0], signal.SIGKILL)
    _, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 1
    assert "Traceback" not in stderr
    assert "msev: the sweep stopped: A worker process" in stderr
    assert "of 2 job(s) complete" in stderr and "hydra.sweep.dir=sw resume=true" in stderr
    complete = [p for p in logs_below(tmp_path / "sw") if read_log(p).complete]
    assert len(complete) < 2  # the killed job left no complete log
    again = msev(*args, "resume=true", cwd=tmp_path, timeout=300)
    assert again.returncode == 0, again.stderr
    assert [read_log(p).status for p in logs_below(tmp_path / "sw")] == ["complete"] * 2


@pytest.mark.slow
def test_resume_skips_complete_jobs_and_reruns_missing_ones(tmp_path, msev):
    args = ["run", "-m", *SMALL, "seed=1,2", "hydra.sweep.dir=sw"]
    assert msev(*args, cwd=tmp_path).returncode == 0
    logs = logs_below(tmp_path / "sw")
    mtimes = [p.stat().st_mtime_ns for p in logs]
    logs[1].unlink()
    proc = msev(*args, "resume=true", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr.count("skipped") == 1
    assert logs[0].stat().st_mtime_ns == mtimes[0] and logs[1].exists()
    # keys that do not change results (nor the job's directory) do not stop a resume
    again = msev(*args, "resume=true", "progress=true", "cache_dir=elsewhere", cwd=tmp_path)
    assert again.returncode == 0 and again.stderr.count("skipped") == 2, again.stderr


@pytest.mark.slow
def test_same_sweep_twice_is_bitwise_identical_and_rerun_repeats_a_job(tmp_path, msev):
    for name in ("a", "b"):
        args = ["run", "-m", *SMALL, "seed=1,2", f"hydra.sweep.dir={name}"]
        assert msev(*args, cwd=tmp_path).returncode == 0
    for pa, pb in zip(logs_below(tmp_path / "a"), logs_below(tmp_path / "b"), strict=True):
        la, lb = read_log(pa), read_log(pb)
        for key in la.data:
            np.testing.assert_array_equal(la.data[key], lb.data[key], err_msg=key)
    job = logs_below(tmp_path / "a")[0].parent
    proc = msev("rerun", str(job), "--out", "again", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    first, again = read_log(job / "log.h5"), read_log(tmp_path / "again" / "log.h5")
    assert again.config == first.config
    for key in first.data:
        np.testing.assert_array_equal(first.data[key], again.data[key], err_msg=key)


def test_trace_bound_keeps_a_loop_bounded_that_the_plain_estimator_loses(tmp_path, compose):
    # Covariance windup: with forgetting (λ = 0.9) in a quiet loop (no excitation, tiny noise) the
    # regressors carry no information, T(k) grows like λ^-k and overflows after about 6700 steps;
    # the estimate turns NaN and the case fails. The bounded trace (model.max_trace) keeps it.
    base = [
        "plant=armax", "model.order=2", "samples=8000", "cases=[adaptive]",
        "plant.excitation_std=0", "plant.noise_std=1e-3", "model.forgetting=0.9",
        "controller.W=1.0", "controller.S=0", "controller.U=0.5",
    ]  # fmt: skip
    with np.errstate(all="ignore"):
        plain = execute(compose(*base), tmp_path / "plain")
    guard = execute(compose(*base, "model.max_trace=1000"), tmp_path / "guard")
    assert plain[1] == "failed"
    attrs = read_log(plain[0]).group_attrs["cases/adaptive"]
    assert 6000 < attrs["failed_step"] < 8000
    assert guard[1] == "complete"
    attrs = read_log(guard[0]).group_attrs["cases/adaptive"]
    assert attrs["events_trace_clips"] > 0


BAD = [
    (["model.order=-3"], "model.order"),
    (["model.order=2.5"], "model.order"),
    (["controller.U=abc"], "controller.U"),
    (["controller.S=[1,2,3]", "model.order=2"], "controller.S"),
    (["controller.W=[-1,0]", "model.order=2"], "controller.W"),
    (["model.theta0=[1,2]"], "model.theta0"),
    (["noise.var=nan"], "noise.var"),
    (["T=-0.5"], "T"),
    (["samples=0"], "samples"),
    (["seed=-1"], "seed"),
    (["cases=[]"], "cases"),
    (["cases=adaptive"], "cases"),
    (["model.residual=7"], "model.residual"),
    (["plant.noise_std=-1"], "plant.noise_std"),
    (["plant.b=[]"], "plant.b"),
    (["resume=maybe"], "resume"),
    (["model=nosuch"], "model"),
    (["controller=nosuch"], "controller"),
    (["+foo=1"], "foo"),
    (["+model.bar=2"], "model.bar"),
    (["model.ordr=3"], "model.ordr"),
    (["hydra/launcher=jobllib"], "hydra/launcher"),
    (["hydra/sweeper=basic,nosuch"], "hydra/sweeper"),
    (["hydra/launcher=joblib", "hydra.launcher.n_jobs=two"], "hydra.launcher.n_jobs=two"),
    (["hydra.launcher.nosuchkey=1"], "nosuchkey"),
]


@pytest.mark.parametrize(("overrides", "key"), BAD)
def test_bad_input_matrix_one_line_nonzero_nothing_written(tmp_path, overrides, key, msev):
    proc = msev("run", "plant=armax", *overrides, "hydra.run.dir=out", cwd=tmp_path)
    assert proc.returncode != 0
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and key in lines[0] and "Traceback" not in proc.stderr, proc.stderr
    assert not (tmp_path / "out").exists()


def test_unwritable_output_directory_is_one_line(tmp_path, msev):
    blocker = tmp_path / "file"
    blocker.write_text("not a directory")
    proc = msev("run", *SMALL, f"hydra.run.dir={blocker}/run", cwd=tmp_path)
    assert proc.returncode != 0
    assert len(proc.stderr.strip().splitlines()) == 1 and "Traceback" not in proc.stderr


@pytest.mark.parametrize("kind", ["corrupt", "foreign", "newer", "missing"])
def test_report_refuses_bad_files_with_one_line(tmp_path, kind, msev):
    import h5py

    from msev_cli.log import SCHEMA_VERSION, write_log

    path = tmp_path / "x.h5"
    if kind == "corrupt":
        path.write_bytes(b"\x89HDF\r\n\x1a\n" + b"\0" * 64)
    elif kind == "foreign":
        with h5py.File(path, "w") as f:
            f["data"] = [1, 2, 3]
    elif kind == "newer":
        write_log(path, config_yaml="{}", status="complete", datasets={})
        with h5py.File(path, "a") as f:
            f.attrs["schema_version"] = SCHEMA_VERSION + 1
    proc = msev("report", str(path), cwd=tmp_path)
    assert proc.returncode != 0
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "x.h5" in lines[0] and "Traceback" not in proc.stderr


@pytest.mark.parametrize(
    "overrides",
    [
        ["seed=3"],
        ["plant=armax", "model.order=2", "controller.W=[1,2]", "seed=4"],
        ["controller=paper", "disturbance=dryden", "disturbance.W20=3.0", "horizon=20"],
        ["mismatch.mass_scale=1.05", "cases=[adaptive]", "+experiment=paper"],
    ],
)
def test_sweep_validation_composes_each_job_as_hydra_does(overrides):
    from msev_cli.cli.compose import _job_configs, compose_config

    ((_, fast),) = list(_job_configs([overrides]))
    assert fast == compose_config(overrides)


def test_sweep_composes_each_job_once_after_the_up_front_check(tmp_path, monkeypatch):
    # Hydra's basic sweeper would compose every job again before launching (0.19 s a job);
    # after prevalidate has checked them all, only the launcher composes each job, once.
    from hydra._internal.config_loader_impl import ConfigLoaderImpl
    from hydra._internal.core_plugins.basic_sweeper import BasicSweeper

    from msev_cli.cli import main

    monkeypatch.setattr(
        BasicSweeper, "validate_batch_is_legal", BasicSweeper.validate_batch_is_legal
    )
    calls = []
    original = ConfigLoaderImpl.load_sweep_config

    def counting(self, master_config, sweep_overrides):
        calls.append(list(sweep_overrides))
        return original(self, master_config, sweep_overrides)

    monkeypatch.setattr(ConfigLoaderImpl, "load_sweep_config", counting)
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(sys, "argv", list(sys.argv))
    code = main(["run", "-m", *SMALL, "seed=1,2,3", "progress=false", "hydra.sweep.dir=sw"])
    assert code == 0
    assert len(logs_below(tmp_path / "sw")) == 3
    seeds = sorted(o for c in calls for o in c if o.startswith("seed="))
    assert seeds == ["seed=1", "seed=2", "seed=3"]


#: The hydra-core release whose BasicSweeper msev_cli.cli.run._skip_sweeper_recomposition was
#: read against. On a new pin in constraints.txt, read BasicSweeper.sweep again, then update.
SWEEPER_PATCH_CHECKED_ON = "1.3.8"


def test_the_sweeper_patch_still_fits_hydras_internals(repo_root, monkeypatch):
    # No public Hydra hook turns the basic sweeper's second composition off, so msev patches the
    # private class (see _skip_sweeper_recomposition); this fails when what the patch relies on
    # changes, instead of the patch silently doing nothing or breaking `msev run -m`.
    import importlib.metadata
    import inspect

    from hydra._internal.core_plugins import basic_sweeper
    from hydra._internal.core_plugins.basic_sweeper import BasicSweeper
    from hydra.plugins.sweeper import Sweeper

    from msev_cli.cli.run import _skip_sweeper_recomposition

    lines = (repo_root / "constraints.txt").read_text(encoding="utf-8").splitlines()
    pins = dict(line.split("==", 1) for line in lines if "==" in line and line[0] != "#")
    installed = importlib.metadata.version("hydra-core")
    assert installed == pins["hydra-core"] == SWEEPER_PATCH_CHECKED_ON
    # the method is the public Sweeper interface's, inherited and called once a batch by sweep
    params = list(inspect.signature(Sweeper.validate_batch_is_legal).parameters)
    assert params == ["self", "batch"]
    assert "load_sweep_config" in inspect.getsource(Sweeper.validate_batch_is_legal)
    assert "def validate_batch_is_legal" not in inspect.getsource(basic_sweeper)
    sweep = inspect.getsource(BasicSweeper.sweep)
    assert sweep.count("validate_batch_is_legal") == 1
    assert "self.validate_batch_is_legal(batch)" in sweep
    # the patch shadows it on BasicSweeper only, with a no-op
    original = Sweeper.validate_batch_is_legal
    monkeypatch.setattr(BasicSweeper, "validate_batch_is_legal", original)
    _skip_sweeper_recomposition()
    assert BasicSweeper.validate_batch_is_legal is not original
    assert BasicSweeper.validate_batch_is_legal(object(), [["seed=1"]]) is None
    assert Sweeper.validate_batch_is_legal is original
