"""Output directories (issue 23 §3-4): no log replaced or mixed unasked, one writer at a time,
and sweep job directories named so that they are distinct and short."""

import os
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from msev_cli.log import read_log

SMALL = ["plant=armax", "samples=60", "model.order=2", "progress=false"]


def one_line(proc):
    """The stderr of a refused command: exactly one line, ``msev: ...``, exit code 2."""
    assert proc.returncode == 2, (proc.returncode, proc.stderr[-2000:])
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("msev: "), proc.stderr[-2000:]
    assert "Traceback" not in proc.stderr
    return lines[0]


def overrides_of(job_dir):
    return yaml.safe_load((Path(job_dir) / ".hydra" / "overrides.yaml").read_text())


def test_a_run_into_a_directory_with_a_log_refuses_unless_resume_or_overwrite(tmp_path, msev):
    assert msev("run", *SMALL, "hydra.run.dir=one", cwd=tmp_path).returncode == 0
    log = tmp_path / "one" / "log.h5"
    before = log.stat().st_mtime_ns
    again = msev("run", *SMALL, "seed=5", "hydra.run.dir=one", cwd=tmp_path)
    line = one_line(again)
    assert line.startswith("msev: one already holds a log (one/log.h5)")
    assert "resume=true" in line and "overwrite=true" in line
    # nothing written: the log, and Hydra's record of the first run, are the first run's
    assert log.stat().st_mtime_ns == before and read_log(log, data=False).config["seed"] == 0
    assert "seed=5" not in overrides_of(tmp_path / "one")
    # overwrite=true: the new run replaces it
    proc = msev("run", *SMALL, "seed=5", "overwrite=true", "hydra.run.dir=one", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert read_log(log, data=False).config["seed"] == 5
    # resume=true: a complete log of the same config is kept (overwrite does not change results)
    proc = msev("run", *SMALL, "seed=5", "resume=true", "hydra.run.dir=one", cwd=tmp_path)
    assert proc.returncode == 0 and "skipped" in proc.stderr, proc.stderr


def test_overwrite_is_a_validated_key_listed_by_the_help(tmp_path, msev):
    from msev_cli.cli.help import KEYS

    proc = msev("run", *SMALL, "overwrite=maybe", "hydra.run.dir=x", cwd=tmp_path)
    assert one_line(proc) == "msev: invalid config: overwrite='maybe': must be true or false"
    assert not (tmp_path / "x").exists()
    assert "overwrite" in KEYS


@pytest.mark.slow
def test_a_monte_carlo_run_into_a_used_directory_refuses_and_overwrite_leaves_no_old_seed(
    tmp_path, msev
):
    args = ["run", *SMALL, "montecarlo.jobs=1", "hydra.run.dir=mc"]
    assert msev(*args, "montecarlo.seeds=3", cwd=tmp_path).returncode == 0
    line = one_line(msev(*args, "montecarlo.seeds=3", cwd=tmp_path))
    assert line.startswith("msev: mc already holds 3 logs (mc/seed=0/log.h5 and 2 more)")
    proc = msev(*args, "montecarlo.seeds=2", "seed=5", "overwrite=true", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    # the report of mc is that of this run only
    assert sorted(p.parent.name for p in (tmp_path / "mc").rglob("log.h5")) == ["seed=5", "seed=6"]
    assert not (tmp_path / "mc" / "seed=0").exists()


def _start(tmp_path, *args):
    env = {**os.environ, "HYDRA_FULL_ERROR": "0"}
    return subprocess.Popen([sys.executable, "-m", "msev_cli", "run", *args], cwd=tmp_path,
                            env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)  # fmt: skip


@pytest.mark.slow
def test_two_runs_started_together_into_one_directory_do_not_both_succeed(tmp_path):
    args = [*SMALL, "samples=4000", "hydra.run.dir=both"]
    procs = [_start(tmp_path, *args, f"seed={s}") for s in (1, 2)]
    results = [(p.wait(timeout=600), *p.communicate()) for p in procs]
    codes = sorted(code for code, _, _ in results)
    assert codes == [0, 2], [err[-1500:] for _, _, err in results]
    winner = next(i for i, (code, _, _) in enumerate(results) if code == 0)
    refused = results[1 - winner][2].strip()
    assert "\n" not in refused and refused.startswith("msev: both")
    # the one log is complete and is the log of the run that said so
    log = read_log(tmp_path / "both" / "log.h5", data=False)
    assert log.complete and log.config["seed"] == winner + 1


@pytest.mark.slow
def test_a_run_into_a_directory_that_another_run_writes_refuses_at_once(tmp_path, msev):
    import signal

    first = _start(tmp_path, *SMALL, "samples=2000000", "hydra.run.dir=busy")
    try:
        deadline = time.time() + 300
        while not (tmp_path / "busy" / ".hydra").exists() and time.time() < deadline:
            time.sleep(0.1)
        second = msev("run", *SMALL, "seed=9", "hydra.run.dir=busy", cwd=tmp_path)
        assert first.poll() is None, "the first run ended before the second"
    finally:
        first.send_signal(signal.SIGKILL)
        first.communicate(timeout=60)
    line = one_line(second)
    assert line.startswith("msev: busy: another msev process (pid ") and "is writing" in line
    assert f"(pid {first.pid})" in line
    # the second wrote nothing: neither a log nor Hydra's record of its overrides
    assert not (tmp_path / "busy" / "log.h5").exists()
    assert "seed=9" not in overrides_of(tmp_path / "busy")


def test_a_sweep_into_a_used_sweep_directory_refuses_unless_resume(tmp_path, msev):
    args = ["run", "-m", *SMALL, "seed=1,2", "hydra.sweep.dir=sw"]
    assert msev(*args, cwd=tmp_path).returncode == 0
    multirun = tmp_path / "sw" / "multirun.yaml"
    before = multirun.stat().st_mtime_ns
    other = msev("run", "-m", *SMALL, "seed=3,4", "hydra.sweep.dir=sw", cwd=tmp_path)
    line = one_line(other)
    assert line == (
        "msev: sw already holds a sweep (multirun.yaml and 2 logs); resume=true runs only its "
        "jobs without a complete log, or choose another hydra.sweep.dir"
    )
    assert multirun.stat().st_mtime_ns == before
    assert sorted(p.parent.name for p in (tmp_path / "sw").rglob("log.h5")) == ["seed=1", "seed=2"]
    again = msev(*args, "resume=true", cwd=tmp_path)
    assert again.returncode == 0 and again.stderr.count("skipped") == 2, again.stderr


def test_a_sweep_refuses_a_job_twice_and_jobs_that_would_share_a_directory(tmp_path, msev):
    twice = msev("run", "-m", *SMALL, "seed=0,0", "hydra.sweep.dir=sw", cwd=tmp_path)
    assert one_line(twice) == (
        "msev: the sweep has the job seed=0 twice: give each job its own values (one directory "
        "would hold only one of their logs)"
    )
    shared = msev("run", "-m", *SMALL[:3], "seed=1", "progress=true,false", "hydra.sweep.dir=sw",
                  cwd=tmp_path)  # fmt: skip
    line = one_line(shared)
    assert line.startswith("msev: the jobs progress=True and progress=False would share ")
    assert "leaves out progress" in line
    assert not (tmp_path / "sw").exists()


@pytest.mark.slow
def test_sweep_jobs_are_named_by_the_swept_keys_and_a_long_name_by_a_hash(tmp_path, msev):
    # 15 overrides besides the swept one: Hydra named the job by all of them (and crashed
    # with "File name too long" beyond 255 bytes)
    fixed = [*SMALL, "T=0.5", "horizon=4", "max_error=1000000.0", "noise.var=0.25",
             "model.p0=1000.0", "model.forgetting=1.0", "model.residual=posterior", "log=full",
             "plant.noise_std=1.0", "plant.excitation_std=1.0", "plant.a=[-1.5,0.7]",
             "plant.b=[1.0,0.5]", "cases=[adaptive,fixed,open_loop,lqg,lqg_fixed,gmv,pid]"]  # fmt: skip
    assert len(",".join(fixed)) > 255
    proc = msev("run", "-m", *fixed, "seed=1,2", "hydra.sweep.dir=sw", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-3000:]
    jobs = sorted(p for p in (tmp_path / "sw").iterdir() if p.is_dir())
    assert [p.name for p in jobs] == ["seed=1", "seed=2"]
    for job, seed in zip(jobs, (1, 2), strict=True):
        # the full overrides stay in .hydra and in the log
        given = overrides_of(job)  # as Hydra's sweeper passes them (progress=False)
        assert [o.lower() for o in given] == [o.lower() for o in [*fixed, f"seed={seed}"]]
        assert list(read_log(job / "log.h5", data=False).attrs["overrides"]) == overrides_of(job)

    # a swept name beyond 120 bytes is a hash of it; report and resume work as by name
    v = "0.0123456789012345"
    theta = f"model.theta0=[{','.join([v] * 6)}],[0.0,0.0,0.0,0.0,0.0,0.0]"
    args = ["run", "-m", *SMALL, theta, "plant.d=[-0.2,0.1],[-0.1,0.1]", "hydra.sweep.dir=long"]
    proc = msev(*args, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-3000:]
    names = sorted(p.parent.name for p in (tmp_path / "long").rglob("log.h5"))
    hashed = [n for n in names if n.startswith("job-")]
    assert len(names) == 4 and len(hashed) == 2, names
    assert all(len(n.encode()) <= 120 for n in names)
    assert "model.theta0=[0.0,0.0,0.0,0.0,0.0,0.0],plant.d=[-0.1,0.1]" in names
    for name in hashed:
        given = dict(o.split("=", 1) for o in overrides_of(tmp_path / "long" / name))
        assert given["model.theta0"] == f"[{','.join([v] * 6)}]"
    report = msev("report", "long", cwd=tmp_path)
    assert report.returncode == 0, report.stderr
    table = (tmp_path / "long" / "report" / "tables" / "jobs.csv").read_text()
    assert all(name in table for name in names) and "model.theta0" in table.splitlines()[0]
    again = msev(*args, "resume=true", cwd=tmp_path)
    assert again.returncode == 0 and again.stderr.count("skipped") == 4, again.stderr


def test_job_dirname_is_the_name_or_a_short_hash():
    from msev_cli.cli.sweep import MAX_NAME_BYTES, job_dirname

    assert job_dirname("horizon=2,seed=3") == "horizon=2,seed=3"
    long = ",".join(f"key{i}=value{i}" for i in range(40))
    assert job_dirname(long) == job_dirname(long) != job_dirname(long + "0")
    assert job_dirname(long).startswith("job-") and len(job_dirname(long)) == 16
    assert job_dirname("x" * MAX_NAME_BYTES) == "x" * MAX_NAME_BYTES
    assert job_dirname("x" * (MAX_NAME_BYTES + 1)).startswith("job-")
    assert job_dirname("é" * 61).startswith("job-")  # bytes, not characters: 122 bytes
    assert job_dirname("trajectory.file=a/b.csv").startswith("job-")  # one directory, not two


def test_the_config_names_jobs_through_job_dirname(repo_root):
    from omegaconf import OmegaConf

    from msev_cli.cli.sweep import DEFAULT_SUBDIR

    cfg = OmegaConf.load(repo_root / "conf" / "config.yaml")
    assert OmegaConf.to_container(cfg.hydra.sweep, resolve=False)["subdir"] == DEFAULT_SUBDIR
    callbacks = [c["_target_"] for c in cfg.hydra.callbacks.values()]
    assert callbacks[0] == "msev_cli.cli.sweep.OutputDirectories"


def test_a_subdir_that_names_two_jobs_alike_stops_the_sweep_and_keeps_the_first_log(tmp_path, msev):
    proc = msev("run", "-m", *SMALL, "seed=1,2", "hydra.sweep.dir=sw", "hydra.sweep.subdir=same",
                cwd=tmp_path)  # fmt: skip
    assert proc.returncode == 2, proc.stderr[-2000:]
    errors = [line for line in proc.stderr.splitlines() if line.startswith("msev: ")]
    assert errors[-1].endswith(
        "sw/same: this job's directory already holds the log of another job of this sweep; "
        "hydra.sweep.subdir must give every job its own directory"
    )
    assert "Traceback" not in proc.stderr
    assert read_log(tmp_path / "sw" / "same" / "log.h5", data=False).config["seed"] == 1


def test_rerun_into_a_directory_with_a_log_refuses_unless_overwrite(tmp_path, msev):
    assert msev("run", *SMALL, "hydra.run.dir=one", cwd=tmp_path).returncode == 0
    assert msev("rerun", "one", cwd=tmp_path).returncode == 0
    line = one_line(msev("rerun", "one", cwd=tmp_path))
    assert line.startswith("msev: one-rerun already holds a log (one-rerun/log.h5)")
    assert "--overwrite" in line
    proc = msev("rerun", "one", "--overwrite", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr


@pytest.mark.slow
@pytest.mark.skipif(not hasattr(os, "fork"), reason="flock of POSIX")
def test_a_killed_run_leaves_no_lock_behind(tmp_path, msev):
    import signal

    proc = _start(tmp_path, *SMALL, "samples=2000000", "hydra.run.dir=killed")
    deadline = time.time() + 300
    while not (tmp_path / "killed" / ".hydra").exists() and time.time() < deadline:
        time.sleep(0.1)
    proc.send_signal(signal.SIGKILL)
    proc.communicate(timeout=60)
    assert (tmp_path / "killed" / ".msev.lock").exists()
    again = msev("run", *SMALL, "hydra.run.dir=killed", cwd=tmp_path)  # no log: not refused
    assert again.returncode == 0, again.stderr
