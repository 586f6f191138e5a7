"""The Python API: msev.run from overrides or a config, results as DataFrames, logs read back."""

import numpy as np
import pandas as pd
import pytest

import msev_cli as msev
from msev_cli.errors import ConfigError

SMALL = ["plant=armax", "model.order=2", "samples=150"]


def test_run_from_overrides_matches_the_cli_run(tmp_path, msev):  # noqa: F811
    import msev_cli

    result = msev_cli.run(SMALL)
    assert result.cases == ["adaptive", "fixed", "open_loop"] and result.path is None
    proc = msev("run", *SMALL, "hydra.run.dir=cli", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    log = msev_cli.read_log(tmp_path / "cli" / "log.h5")
    for case in result.cases:
        np.testing.assert_array_equal(result.case(case).arrays["tracking_error"],
                                      log.case(case)["tracking_error"])  # fmt: skip


def test_run_from_a_config_dict_and_with_a_log(tmp_path):
    cfg = msev.compose(SMALL)
    cfg["seed"] = 4
    result = msev.run(config=cfg, log=tmp_path / "one")
    assert result.path == tmp_path / "one" / "log.h5" and result.path.is_file()
    log = msev.read_log(result.path)
    assert log.config["seed"] == 4 and log.complete
    pd_result, pd_log = result.frame("fixed"), log.frame("fixed")
    assert pd_result.sort_index(axis=1).equals(pd_log.sort_index(axis=1))  # the same numbers
    pd.testing.assert_frame_equal(result.metrics, log.metrics)  # one table, in memory or on disk
    with pytest.raises(ConfigError, match="seed"):
        msev.run(config={**cfg, "seed": -1})
    with pytest.raises(ValueError):
        msev.run(SMALL, config=cfg)


def test_a_case_frame_names_the_two_dimensional_datasets(tmp_path):
    result = msev.run(["trajectory=short", "samples=20", "cases=[adaptive]", "progress=false"])
    frame = result.frame("adaptive")
    arrays = result.case("adaptive").arrays
    assert frame.index.name == "t" and len(frame) == 20
    np.testing.assert_array_equal(frame.index, np.arange(20) * 0.5)
    # theta -> a1..a4, b1..b4, d1..d4 in the order of eq. (10)
    np.testing.assert_array_equal(frame["b2"], arrays["theta"][:, 5])
    # x -> the state names of eq. (29), at the start of each sample
    np.testing.assert_array_equal(frame["theta"], arrays["x"][:20, 8])
    np.testing.assert_array_equal(frame["Z"], arrays["x"][:20, 11])
    np.testing.assert_array_equal(frame["delta_E"], arrays["u"][:, 1])
    assert {"gain1", "xhat4", "tracking_error", "time_constant"} <= set(frame)
    assert result.metrics.loc["adaptive", "status"] == "complete"
    with pytest.raises(KeyError, match="no case"):
        result.frame("magic")


def test_one_result_type_per_layer():
    from msev_cli import log, simulate

    types = {name for name in msev.__all__ if isinstance(getattr(msev, name), type)}
    assert types == {"RunResult", "RunLog"}
    assert msev.RunResult is simulate.RunResult and msev.RunLog is log.RunLog
    assert not hasattr(msev, "Result")


def test_import_is_cheap_and_the_api_lazy():
    import subprocess
    import sys

    code = "import sys, msev_cli; print(sorted(m for m in ('numba', 'scipy', 'h5py', 'hydra') " \
           "if m in sys.modules)); print(msev_cli.run.__module__)"  # fmt: skip
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split("\n")[:2] == ["[]", "msev_cli.api"]
