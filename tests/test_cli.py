"""The command line: help texts, output directories, sweeps, and an install outside the checkout."""

import os
import subprocess
import sys
from pathlib import Path

import h5py
import pytest

from msev_cli.log import read_log

SMALL = ["plant=armax", "samples=50", "model.order=2"]


@pytest.mark.parametrize(
    ("args", "words"),
    [
        (["--help"], ["msev run", "msev report", "example"]),
        (["run", "--help"], ["msev run", "examples", "plant", "model.order", "-m"]),
        (["report", "--help"], ["PATH", "--out", "example"]),
    ],
)
def test_help_says_what_the_command_does_and_shows_an_example(args, words, msev):
    proc = msev(*args)
    assert proc.returncode == 0, proc.stderr
    for word in words:
        assert word in proc.stdout, word


@pytest.mark.slow
def test_run_writes_log_under_hydra_run_dir_and_report_prints_table(tmp_path, msev):
    proc = msev("run", *SMALL, "hydra.run.dir=one", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    log = read_log(tmp_path / "one" / "log.h5")
    assert log.complete and log.config["samples"] == 50
    rep = msev("report", "one", cwd=tmp_path)
    assert rep.returncode == 0, rep.stderr
    # the terminal's compact table; the full one, with the parameters, in the report's files
    assert "rms e" in rep.stdout and "limited" in rep.stdout and "adaptive" in rep.stdout
    assert "a1" in (tmp_path / "one" / "report" / "tables" / "cases.md").read_text()
    titled = msev("report", "one", "--titles", "--out", "titled", cwd=tmp_path)
    assert titled.returncode == 0, titled.stderr


def test_default_run_dir_is_runs_timestamp(tmp_path, msev):
    proc = msev("run", *SMALL, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    logs = list((tmp_path / "runs").glob("*/log.h5"))
    assert len(logs) == 1 and logs[0].parent.name[:4].isdigit()


def test_multirun_names_job_directories_by_their_swept_overrides(tmp_path, msev):
    proc = msev("run", "-m", *SMALL[:2], "model.order=1,2", "seed=3,4", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    jobs = sorted(p.parent.name for p in (tmp_path / "runs" / "multirun").glob("*/*/log.h5"))
    # Hydra's override_dirname of the keys swept, sorted by key (docs/sweeps.md)
    assert jobs == [f"model.order={n},seed={s}" for n in (1, 2) for s in (3, 4)]


def test_a_bad_value_in_one_sweep_job_stops_the_sweep_before_any_work(tmp_path, msev):
    proc = msev("run", "-m", *SMALL[:2], "model.order=2,0", cwd=tmp_path)
    assert proc.returncode != 0
    assert "model.order" in proc.stderr and len(proc.stderr.strip().splitlines()) == 1
    assert not list(tmp_path.rglob("log.h5"))


def test_report_of_a_missing_path_is_one_line(tmp_path, msev):
    proc = msev("report", str(tmp_path / "nothing"), cwd=tmp_path)
    assert proc.returncode != 0
    assert len(proc.stderr.strip().splitlines()) == 1 and "nothing" in proc.stderr


@pytest.mark.slow
def test_plain_pip_install_finds_configs_without_the_checkout(tmp_path, repo_root):
    target = tmp_path / "site"
    subprocess.run(
        [sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--no-build-isolation",
         "--target", str(target), str(repo_root)],
        check=True, capture_output=True, timeout=300,
    )  # fmt: skip
    work = tmp_path / "elsewhere"
    work.mkdir()
    env = {**os.environ, "PYTHONPATH": str(target)}
    proc = subprocess.run(
        [sys.executable, "-m", "msev_cli", "run", *SMALL, "hydra.run.dir=r"],
        cwd=work, env=env, capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert (work / "r" / "log.h5").is_file()
    check = subprocess.run(
        [sys.executable, "-c", "import msev_cli.conf as c; print(c.__file__)"],
        cwd=work, env=env, capture_output=True, text=True,
    )  # fmt: skip
    assert Path(check.stdout.strip()).is_relative_to(target)


def test_sweep_and_print_config_together_is_one_line(tmp_path, msev):
    proc = msev("run", "-m", "--cfg", "job", "plant=armax", "seed=1,2", cwd=tmp_path)
    assert proc.returncode == 2
    assert proc.stderr.strip() == (
        "msev: -m cannot be combined with --cfg: Hydra runs one mode at a time"
    )


def test_run_help_lists_every_group_and_key_in_under_60_lines(msev):
    from msev_cli.cli.help import GROUPS, KEYS

    proc = msev("run", "--help")
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.rstrip("\n").split("\n")
    assert len(lines) <= 60 and max(len(line) for line in lines) <= 100
    for group, meaning in GROUPS.items():
        assert any(line.strip().startswith(group) and meaning in line for line in lines), group
    assert "aerosonde* armax armax_nmp" in proc.stdout  # the options, the default marked
    for key in KEYS:
        assert any(line.strip().startswith(key + " ") for line in lines), key
    assert "cases" in proc.stdout and "[adaptive, fixed, open_loop]" in proc.stdout


def test_docs_config_shows_the_help_text_from_its_one_home(repo_root):
    from msev_cli.cli.help import markdown

    page = (repo_root / "docs" / "config.md").read_text(encoding="utf-8")
    assert markdown() in page


def test_a_run_ends_with_a_table_of_its_cases_and_a_sweep_with_its_jobs(tmp_path, msev):
    proc = msev("run", *SMALL, "cases=[adaptive,fixed,pid]", "hydra.run.dir=one", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.strip().split("\n")
    assert lines[0].split() == ["case", "status", "RMS", "e", "max", "|e|", "RMS", "Δu", "Δu",
                                "rate", "limited", "bias", "J"]  # fmt: skip
    assert lines[1].split() == ["[-]"] * 4 + ["[%]", "[-]", "[-]"]  # units: the ARMAX plant's
    log = read_log(tmp_path / "one" / "log.h5")
    table, health = lines[2 : 2 + len(log.cases)], lines[2 + len(log.cases) :]
    for line, case in zip(table, log.cases, strict=True):
        rms = float(log[f"metrics/{case}/rms_tracking_error"])
        clips = log.group_attrs[f"cases/{case}"]["events_du_clips"]
        assert line.split()[:3] == [case, "complete", f"{rms:.4g}"]
        assert line.split()[6] == f"{100 * clips / 50:.4g}"  # limited: % of the 50 steps
    # then the health of the model-based cases' loops (issue 22 §5); the PID has none
    assert health[0].split() == ["health", "of", "the", "loop", "unstable", "NMP", "Θ", "error",
                                 "h", "error"]  # fmt: skip
    assert health[1].split() == ["[%]", "[%]", "[-]", "[-]"]
    assert [line.split()[0] for line in health[2:]] == ["adaptive", "fixed"]
    unstable = float(log["metrics/fixed/unstable_fraction"])
    # the true model; 50 steps leave none after the transient: no parameter or model error
    assert health[3].split()[1:] == [f"{100 * unstable:.4g}", "0", "-", "-"]
    assert max(len(line) for line in lines) <= 100
    sweep = msev("run", "-m", *SMALL, "seed=1,2", "hydra.sweep.dir=sw", cwd=tmp_path)
    assert sweep.returncode == 0, sweep.stderr
    out = sweep.stdout.split("\n")
    head = next(line for line in out if line.startswith("job "))
    assert head.split()[1:] == ["adaptive", "fixed", "open_loop"]
    jobs = [line.split() for line in out if line.startswith("seed=")]
    assert len(jobs) == 2
    for cells in jobs:
        log = read_log(tmp_path / "sw" / cells[0] / "log.h5", data="metrics")
        assert cells[1:] == [f"{float(log[f'metrics/{c}/rms_tracking_error']):.4g}"
                             for c in ("adaptive", "fixed", "open_loop")]  # fmt: skip


def test_the_sweep_summary_never_cuts_a_number_nor_drops_a_case():
    """Issue 23 §8: with every law and long job labels the table continues in another block
    instead of cutting its lines at 100 columns, and a long error is shortened at a word."""
    import re

    from msev_cli.cli.summary import JobRow, format_sweep

    cases = ["adaptive", "fixed", "open_loop", "lqg", "lqg_fixed", "gmv", "gmv_fixed", "mv", "pid"]
    error = "adaptive: step 12: " + "the airspeed 11.234 m/s is below the minimum 12.5 m/s " * 3
    rows = [JobRow(f"+experiment=compare,seed={100 + i}", i != 2, error,
                   {c: ("complete", 4.123456789 + 10 * i + j) for j, c in enumerate(cases)})
            for i in range(4)]  # fmt: skip
    text = format_sweep(rows)
    lines = text.split("\n")
    assert max(map(len, lines)) <= 100
    heads = [line.split()[1:] for line in lines if line.startswith("job ")]
    assert [c for head in heads for c in head] == cases  # every case, in order, once
    numbers = re.findall(r"(?<![\w.])\d+\.\d+", text)
    for i in range(4):
        for j in range(len(cases)):
            assert f"{4.123456789 + 10 * i + j:.4g}" in numbers
    failed = [line for line in lines if ": failed: " in line]
    assert len(failed) == 1 and failed[0].endswith(" …") and "m/s" in failed[0]


def test_a_run_too_big_for_the_memory_stops_at_once_naming_samples(tmp_path, msev):
    import time

    start = time.perf_counter()
    proc = msev("run", "samples=100000000", "hydra.run.dir=big", cwd=tmp_path)
    assert proc.returncode == 2 and time.perf_counter() - start < 30
    line = proc.stderr.strip()
    assert "\n" not in line and line.startswith("msev: invalid config: samples=100000000")
    assert "GB of memory" in line and not (tmp_path / "big").exists()


def test_the_memory_estimate_is_the_size_of_the_arrays_held(compose):
    from msev_cli.memory import estimate
    from msev_cli.simulate import run

    cfg = compose("plant=armax", "model.order=3", "samples=500", "cases=[adaptive,pid]")
    held = sum(a.nbytes for c in run(cfg).case_results for a in c.arrays.values())
    assert 0.8 * held <= estimate(cfg) <= 1.5 * held


def test_the_memory_estimate_takes_what_the_plant_kind_keeps_per_sample():
    from msev_cli.memory import sample_floats

    # per case: the aircraft's state, inputs and more (the elevator actuator's four arrays among
    # them); per run: its nominal control and more; the Aerosonde's model error besides (per case
    # its series, per run its truth's 20 Markov parameters), which JSBSim has not
    assert sample_floats("jsbsim") == (29, 20)
    assert sample_floats("aircraft") == (29 + 1, 20 + 20)
    assert sample_floats("armax") == (4 + 2, 0)  # y, the random streams, the two errors


def test_ctrl_c_stops_a_long_run_within_a_second(tmp_path, interruptible, interrupt):
    import sys
    import time

    args = [sys.executable, "-m", "msev_cli", "run", "plant=armax", "samples=1000000",
            "progress=false", "hydra.run.dir=long"]  # fmt: skip
    proc = interruptible(args, cwd=tmp_path)
    time.sleep(8)  # imports, then well into the loop
    assert proc.poll() is None, "the run ended before the interrupt"
    start = time.perf_counter()
    err = interrupt(proc, 30)
    assert time.perf_counter() - start < 1.0
    assert proc.returncode == 130 and err.strip().endswith("msev: interrupted")


def test_turbulence_notes_are_one_line_each_and_in_the_log(tmp_path, msev):
    high = ["disturbance=dryden", "trajectory.waypoints=[[0,320],[2000,320]]",
            "trajectory.altitude0=320", "trajectory.samples=40"]  # above 1000 ft  # fmt: skip
    proc = msev("run", *high, "hydra.run.dir=hi", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    notes = [line for line in proc.stderr.splitlines() if line.startswith("msev: note:")]
    assert len(notes) == 1 and "1000 ft" in notes[0]
    assert "Warning" not in proc.stderr and ".py:" not in proc.stderr  # no source lines
    with h5py.File(tmp_path / "hi" / "log.h5") as f:
        assert [n.decode() if isinstance(n, bytes) else n for n in f["disturbance"].attrs["notes"]] \
            == [notes[0].removeprefix("msev: note: ")]  # fmt: skip
