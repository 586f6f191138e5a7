"""`make setup` (issue 23 §10): it says what it is doing in a few lines, Ray is an extra that only
EXTRAS=dev,ray installs, and CI installs it. Read with `make -n`, which runs nothing."""

import shutil
import subprocess

import pytest

pytestmark = pytest.mark.skipif(shutil.which("make") is None, reason="needs make")


def _recipe(repo_root, *args):
    out = subprocess.run(["make", "-n", "setup", *args], cwd=repo_root, capture_output=True,
                         text=True, check=True)  # fmt: skip
    return out.stdout


def test_setup_shows_its_steps_and_installs_ray_only_when_asked(repo_root):
    plain = _recipe(repo_root)
    steps = [line for line in plain.splitlines() if line.startswith('echo "setup: ')]
    assert [s.split()[2] for s in steps] == ["1/3", "2/3", "3/3"]
    assert "-e '.[dev]'" in plain and "ray" not in plain
    assert "pip.log" in plain  # pip's whole output is kept, and shown when it fails
    assert "-e '.[dev,ray]'" in _recipe(repo_root, "EXTRAS=dev,ray")


def test_ci_installs_the_ray_extra_and_checks_it(repo_root):
    ci = (repo_root / ".ci" / "run").read_text()
    assert "make setup EXTRAS=dev,ray" in ci and 'python -c "import ray"' in ci
