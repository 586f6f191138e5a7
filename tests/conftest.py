"""Shared fixtures: composing configurations the way the CLI does, and running the CLI."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from msev_cli.cli import compose_config
from msev_cli.schema import validate

REPO = Path(__file__).resolve().parents[1]
MSEV = [sys.executable, "-m", "msev_cli"]


def config(*overrides):
    """A composed and validated configuration (plain dict) for ``overrides``."""
    return validate(compose_config(list(overrides)))


def run_cli(*args, cwd=None, timeout=300, env=None):
    """Run ``msev ARGS`` in a subprocess; return the CompletedProcess (text mode)."""
    full_env = {**os.environ, "HYDRA_FULL_ERROR": "0", **(env or {})}
    return subprocess.run(
        [*MSEV, *args], cwd=cwd, capture_output=True, text=True, timeout=timeout, env=full_env
    )


@pytest.fixture
def cfg_factory():
    return config


@pytest.fixture(scope="session")
def aerosonde():
    """The default aircraft model, ``msev_cli.plant.load("aerosonde")``, built once per session
    (per worker): tests must not change it."""
    from msev_cli.plant import load

    return load("aerosonde")
