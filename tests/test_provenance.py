"""Every log says where it came from (issue 23 §11): the root attribute ``git_commit`` (the
checkout's commit, ``-dirty`` with changes, ``unknown`` outside a checkout) and the group
``/provenance`` (Python, the platform, the command line, the libraries' versions), failed logs
too; computed once per process; and ``msev report`` shows them in ``index.html``."""

from __future__ import annotations

import html
import importlib.metadata
import platform
import re
import subprocess
import sys
from pathlib import Path

import h5py
import pytest

from msev_cli import log as runlog
from msev_cli.log import PROVENANCE_PACKAGES, git_commit, read_log, write_failed_log, write_log
from msev_cli.report import report

from .synthetic_logs import armax_log, raised_log

PACKAGE = Path(runlog.__file__).resolve().parent
#: A short run of the known linear plant, through the command line.
ARMAX = ["plant=armax", "model.order=2", "samples=60", "progress=false"]


def _git(cwd, *args):
    return subprocess.run(["git", "-C", str(cwd), *args], capture_output=True, text=True,
                          check=True).stdout  # fmt: skip


def _expected_commit():
    """The package checkout's commit, as git says it, with ``-dirty`` for any change."""
    head = _git(PACKAGE, "rev-parse", "HEAD").strip()
    return head + ("-dirty" if _git(PACKAGE, "status", "--porcelain").strip() else "")


def _versions():
    out = {}
    for name in PROVENANCE_PACKAGES:
        try:
            out[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            out[name] = "not installed"
    return out


@pytest.fixture
def fresh(monkeypatch):
    """No provenance remembered from earlier in this process."""
    monkeypatch.setattr(runlog, "_PROCESS", {})


@pytest.fixture(scope="module")
def cli_run(tmp_path_factory):
    """``msev run`` of the short ARMAX plant in a directory outside any checkout: (log, args)."""
    where = tmp_path_factory.mktemp("cli")
    args = ["run", *ARMAX, "hydra.run.dir=out"]
    proc = subprocess.run([sys.executable, "-m", "msev_cli", *args], cwd=where,
                          capture_output=True, text=True, timeout=300)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    return read_log(where / "out" / "log.h5"), args


def test_a_run_log_records_the_commit_the_versions_the_platform_and_the_command_line(cli_run):
    log, args = cli_run
    # run from a directory outside the checkout: the commit is the package's, not the cwd's
    assert log.attrs["git_commit"] == _expected_commit()
    assert re.fullmatch(r"[0-9a-f]{40}(-dirty)?", log.attrs["git_commit"])
    prov = log.group_attrs["provenance"]
    assert prov["python"] == f"{platform.python_implementation()} {platform.python_version()}"
    assert prov["platform"] == platform.platform()
    # the command as msev run hands it to Hydra, and the interpreter's own command line
    assert prov["argv"] == ["msev run", *args[1:]]
    assert prov["orig_argv"] == [sys.executable, "-m", "msev_cli", *args]
    for name, version in _versions().items():
        assert prov[name] == version, name
    assert set(prov) == {"python", "platform", "argv", "orig_argv", *PROVENANCE_PACKAGES}
    assert log.provenance == {"git_commit": log.attrs["git_commit"], **prov}
    # the documented attributes are these (docs/log-format.md)
    doc = (PACKAGE.parent / "docs" / "log-format.md").read_text(encoding="utf-8")
    for key in ("git_commit", *prov):
        assert f"`{key}`" in doc, key


def test_failed_logs_record_their_provenance_too(tmp_path, monkeypatch):
    # a run that raised (written by msev_cli.simulate.execute) and a job that failed before it ran
    from msev_cli.simulate import execute

    def boom(*args, **kwargs):
        raise RuntimeError("trim did not converge")

    monkeypatch.setattr("msev_cli.simulate.run", boom)
    path, status, _ = execute({"plant": {"kind": "armax"}}, tmp_path / "raised")
    written = write_failed_log(tmp_path / "early" / "log.h5", {"plant": {"kind": "armax"}},
                               "invalid config", overrides=["model.order=0"])  # fmt: skip
    for p in (path, written):
        log = read_log(p)
        assert log.status == "failed"
        assert log.attrs["git_commit"] == git_commit() == _expected_commit()
        assert log.group_attrs["provenance"]["argv"] == sys.argv
        assert log.group_attrs["provenance"]["orig_argv"] == sys.orig_argv
        assert {k: log.group_attrs["provenance"][k] for k in PROVENANCE_PACKAGES} == _versions()


def test_git_commit_is_the_sha_dirty_with_changes_and_unknown_outside_a_checkout(
    tmp_path, fresh, monkeypatch
):
    repo = tmp_path / "repo"
    repo.mkdir()
    for args in (["init", "-q"], ["config", "user.email", "t@example.org"],
                 ["config", "user.name", "t"]):  # fmt: skip
        _git(repo, *args)
    (repo / "__init__.py").write_text("")
    _git(repo, "add", "__init__.py")
    _git(repo, "commit", "-q", "-m", "one")
    sha = _git(repo, "rev-parse", "HEAD").strip()
    assert git_commit(repo) == sha
    monkeypatch.setattr(runlog, "_PROCESS", {})
    (repo / "__init__.py").write_text("x = 1\n")  # a change
    assert git_commit(repo) == f"{sha}-dirty"
    monkeypatch.setattr(runlog, "_PROCESS", {})
    _git(repo, "checkout", "-q", "--", "__init__.py")
    (repo / "new.py").write_text("")  # an untracked file is a change too
    assert git_commit(repo) == f"{sha}-dirty"
    # a directory outside any checkout, and one whose package file the checkout does not track
    # (an installed package inside some other repository)
    outside = tmp_path / "outside"
    outside.mkdir()
    assert git_commit(outside) == "unknown"
    (repo / "site").mkdir()
    (repo / ".gitignore").write_text("site/\n")
    (repo / "site" / "__init__.py").write_text("")
    assert git_commit(repo / "site") == "unknown"
    # git missing (or slower than GIT_TIMEOUT): unknown, no error
    monkeypatch.setattr(runlog, "_PROCESS", {})
    monkeypatch.setenv("PATH", str(outside))
    assert git_commit(repo) == "unknown"


def test_the_commit_is_found_from_the_package_not_from_the_working_directory(
    tmp_path, fresh, monkeypatch
):
    expected = _expected_commit()
    monkeypatch.chdir(tmp_path)  # no checkout here
    monkeypatch.setenv("GIT_DIR", str(tmp_path / "nowhere"))  # and a caller's GIT_DIR is ignored
    assert git_commit() == expected != "unknown"


def test_provenance_is_computed_once_per_process_and_costs_little_per_log(tmp_path, fresh,
                                                                          monkeypatch):  # fmt: skip
    calls = []
    real = subprocess.run

    def counting(*args, **kwargs):
        calls.append(args[0])
        return real(*args, **kwargs)

    monkeypatch.setattr(runlog.subprocess, "run", counting)
    looked_up = []
    real_version = runlog._distribution_version
    monkeypatch.setattr(runlog, "_distribution_version",
                        lambda name: looked_up.append(name) or real_version(name))  # fmt: skip
    for i in range(20):
        armax_log(tmp_path / f"seed={i}", seed=i, K=20)
    assert len(calls) == 3 and all(c[0] == "git" for c in calls)  # rev-parse, ls-files, status
    assert looked_up == list(PROVENANCE_PACKAGES)
    assert all(read_log(tmp_path / f"seed={i}" / "log.h5").attrs["git_commit"] for i in range(20))


def test_a_missing_distribution_is_not_installed(fresh, monkeypatch):
    monkeypatch.setattr(runlog, "PROVENANCE_PACKAGES", ("numpy", "msev-no-such-distribution"))
    prov = runlog.process_provenance()
    assert prov["msev-no-such-distribution"] == "not installed"
    assert prov["numpy"] == importlib.metadata.version("numpy")


def test_every_seed_of_a_monte_carlo_study_records_it(tmp_path, compose):
    from msev_cli.montecarlo import run_seeds

    cfg = compose(*ARMAX, "montecarlo.seeds=3", "montecarlo.jobs=2")
    done = run_seeds(cfg, tmp_path, overrides=ARMAX, jobs=2)
    assert [status for _, _, status, _, _ in done] == ["complete"] * 3
    for _, path, *_ in done:
        log = read_log(path)
        assert log.attrs["git_commit"] == _expected_commit()
        assert log.group_attrs["provenance"]["argv"] == sys.argv  # the forked workers' own


def _text(part):
    """The text of a part of the page: no tags, no entities."""
    return html.unescape(re.sub(r"<[^>]+>", "", part))


def _section(page, key):
    start = page.index(f'id="{key}"')
    return page[start : page.index("<h2", start + 1)]


def test_the_report_shows_each_runs_provenance_and_a_sweeps_distinct_values(tmp_path):
    root = tmp_path / "sweep"
    for seed in range(3):
        armax_log(root / f"seed={seed}", seed=seed, K=40, overrides=[f"seed={seed}"])
    raised_log(root / "seed=3", overrides=["seed=3"])
    with h5py.File(root / "seed=2" / "log.h5", "a") as f:  # a log of another commit
        f.attrs["git_commit"] = "0123abc-dirty"
    with h5py.File(root / "seed=1" / "log.h5", "a") as f:  # a log of before: no provenance
        del f.attrs["git_commit"]
        del f["provenance"]
    assert report(root, out=tmp_path / "rep", formats=("png",)) == 0
    page = (tmp_path / "rep" / "index.html").read_text(encoding="utf-8")
    section = _text(_section(page, "s-provenance"))
    here = git_commit()
    assert f"{here} (2 of 4 logs)" in section  # seeds 0 and 3 (failed: it has it too)
    assert "0123abc-dirty (1 of 4 logs)" in section and "not recorded (1 of 4 logs)" in section
    versions = _versions()
    for name in PROVENANCE_PACKAGES:
        assert f"{versions[name]} (3 of 4 logs)" in section, name
    assert f"{platform.platform()} (3 of 4 logs)" in section
    assert " ".join(sys.argv) in section
    assert '<a href="#s-provenance">' in page
    # each run's own, in its entry under Runs
    runs = page[page.index('id="s-runs"') :]
    seed2 = _text(runs[runs.index('id="run-seed=2"') : runs.index('id="run-seed=3"')])
    assert "git_commit 0123abc-dirty" in seed2 and f"numpy {versions['numpy']}" in seed2
    seed1 = _text(runs[runs.index('id="run-seed=1"') : runs.index('id="run-seed=2"')])
    assert "Provenance: not recorded" in seed1


def test_the_report_of_one_run_lists_its_values_without_counts(tmp_path, cli_run):
    log, args = cli_run
    assert report(log.path.parent, out=tmp_path / "rep", formats=("png",)) == 0
    page = (tmp_path / "rep" / "index.html").read_text(encoding="utf-8")
    section = _section(page, "s-provenance")
    assert log.attrs["git_commit"] in section and "of 1 logs" not in section
    assert " ".join(log.group_attrs["provenance"]["argv"]) in _text(section)
    version = html.escape(_versions()["hydra-core"])
    assert re.search(rf"<th>hydra-core</th><td[^>]*><code>{re.escape(version)}</code></td>",
                     section)  # fmt: skip


def test_a_log_written_without_provenance_has_none(tmp_path):
    path = write_log(tmp_path / "log.h5", config_yaml="a: 1\n", status="complete", datasets={},
                     provenance=False)  # fmt: skip
    log = read_log(path)
    assert "git_commit" not in log.attrs and log.provenance == {}
