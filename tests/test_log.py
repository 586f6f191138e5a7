"""The HDF5 run log: schema, shapes, units, atomic writes and clear errors on bad files."""

import h5py
import numpy as np
import pytest

from msev_cli.errors import LogError
from msev_cli.log import SCHEMA_VERSION, RunLog, read_log, write_log
from msev_cli.simulate import execute


@pytest.fixture(scope="module")
def armax_log(tmp_path_factory, compose):
    cfg = compose("plant=armax", "model.order=3", "samples=250")
    path, status, _ = execute(cfg, tmp_path_factory.mktemp("run"))
    assert status == "complete"
    return path, cfg


def test_round_trip_has_every_documented_dataset_with_its_shape(armax_log):
    path, cfg = armax_log
    K, n = 250, 3
    log = read_log(path)
    assert log.attrs["schema"] == "msev-log"
    assert log.attrs["schema_version"] == SCHEMA_VERSION
    assert log.attrs["status"] == "complete"
    assert isinstance(log.attrs["msev_version"], str)
    assert log.config["model"]["order"] == n
    assert log["time"].shape == (K,) and log.units["time"] == "s"
    assert log.cases == ["adaptive", "fixed", "open_loop"]
    expected = {
        "y": (K,), "u": (K,), "u_dev": (K,), "eps": (K,), "tracking_error": (K,), "du": (K,),
        "theta": (K, 3 * n), "gain": (K, n), "xhat": (K, n),
    }  # fmt: skip
    for case in log.cases:
        data = log.case(case)
        for key, shape in expected.items():
            assert data[key].shape == shape, (case, key)
        assert log.group_attrs[f"cases/{case}"]["status"] == "complete"
        assert set(log.group(f"metrics/{case}")) >= {"rms_tracking_error", "rms_correction"}


def test_header_only_read_has_the_status_and_config_but_no_data(armax_log):
    path, cfg = armax_log
    full, head = read_log(path), read_log(path, data=False)
    assert head.attrs == full.attrs and head.config == full.config
    assert head.complete and head.config["model"]["order"] == 3
    assert head.data == {} and head.group_attrs == {}


def test_a_log_has_the_metrics_and_the_frames_of_its_run(armax_log):
    path, _ = armax_log
    log, light = read_log(path), read_log(path, data="metrics", config=False)
    metrics = log.metrics
    assert list(metrics.index) == log.cases and (metrics["status"] == "complete").all()
    assert list(metrics.columns[:6]) == ["status", "failed_step", "rms_tracking_error",
                                         "max_tracking_error", "rms_correction",
                                         "saturation_fraction"]  # fmt: skip
    assert metrics.columns[-1] == "du_clips" and (metrics["failed_step"] == -1).all()
    with h5py.File(path, "r") as f:
        stored = f["metrics/fixed/rms_tracking_error"][()]
    assert metrics.loc["fixed", "rms_tracking_error"] == stored
    assert light.metrics.equals(metrics)  # data="metrics" reads all that the table needs
    frame = log.frame("adaptive")
    np.testing.assert_array_equal(frame["tracking_error"], log.case("adaptive")["tracking_error"])
    with pytest.raises(KeyError, match=f"no case 'magic' in {path}"):
        log.frame("magic")


def test_a_log_that_cannot_be_read_is_a_run_log_with_its_reason(tmp_path):
    log = RunLog(tmp_path / "seed=3" / "log.h5", read_error="corrupt")
    assert log.label == "seed=3" and not log.readable and not log.complete
    assert (log.status, log.error, log.cases) == ("unreadable", "corrupt", [])
    assert log.metrics.empty and list(log.metrics.columns) == ["status", "failed_step", "du_clips"]
    path = write_log(tmp_path / "x" / "log.h5", config_yaml="a: 1\n", status="failed",
                     datasets={})  # fmt: skip
    failed = read_log(path)
    assert failed.readable and failed.status == "failed"
    assert failed.error == "failed (no error recorded)" and failed.label == "x"


def test_log_is_plain_hdf5_readable_without_msev(armax_log):
    path, _ = armax_log
    with h5py.File(path, "r") as f:
        assert f["cases/adaptive/theta"].dtype == np.float64
        assert "units" in f["time"].attrs
        text = f["config"][()].decode()
    assert "order: 3" in text


def test_atomic_write_leaves_no_temporary_and_keeps_old_file_on_failure(tmp_path):
    path = tmp_path / "log.h5"
    write_log(path, config_yaml="a: 1\n", status="complete", datasets={"time": np.arange(3.0)})
    with pytest.raises(TypeError):
        write_log(path, config_yaml="a: 2\n", status="complete", datasets={"bad": object()})
    assert sorted(p.name for p in tmp_path.iterdir()) == ["log.h5"]
    assert read_log(path).config == {"a": 1}


def test_missing_corrupt_foreign_and_newer_files_raise_log_error(tmp_path):
    with pytest.raises(LogError, match="no such file"):
        read_log(tmp_path / "absent.h5")
    corrupt = tmp_path / "corrupt.h5"
    corrupt.write_bytes(b"\x89HDF\r\n\x1a\n" + b"garbage" * 100)
    with pytest.raises(LogError, match="not a readable HDF5"):
        read_log(corrupt)
    foreign = tmp_path / "foreign.h5"
    with h5py.File(foreign, "w") as f:
        f["x"] = np.arange(3)
    with pytest.raises(LogError, match="not an msev log"):
        read_log(foreign)
    newer = tmp_path / "newer.h5"
    write_log(newer, config_yaml="{}", status="complete", datasets={})
    with h5py.File(newer, "a") as f:
        f.attrs["schema_version"] = SCHEMA_VERSION + 1
    with pytest.raises(LogError, match="newer"):
        read_log(newer)


def test_failed_run_log_keeps_its_traceback_as_text(tmp_path):
    path = write_log(
        tmp_path / "log.h5",
        config_yaml="{}",
        status="failed",
        datasets={"traceback": "Traceback (most recent call last): ..."},
        error="ValueError: boom",
    )
    log = read_log(path)
    assert log.status == "failed" and log.attrs["error"] == "ValueError: boom"
    assert log.data["traceback"].decode().startswith("Traceback")


def test_find_logs_orders_numbers_by_value(tmp_path):
    from msev_cli.log import find_logs

    names = ["seed=10", "seed=2", "seed=1", "U=0.5", "U=10", "U=1.25", "U=1.5"]
    for name in names:
        write_log(tmp_path / name / "log.h5", config_yaml="{}", status="complete", datasets={})
    found = [p.parent.name for p in find_logs(tmp_path)]
    assert found == ["U=0.5", "U=1.25", "U=1.5", "U=10", "seed=1", "seed=2", "seed=10"]


def test_config_yaml_is_that_of_one_dump_and_reads_back(compose):
    import yaml

    from msev_cli.log import config_to_yaml

    for overrides in ([], ["plant=armax", "seed=3"], ["disturbance=dryden", "cases=[lqg,pid]"]):
        cfg = compose(*overrides)
        # twice: the second from the remembered entries
        for _ in range(2):
            text = config_to_yaml(cfg)
            assert text == yaml.safe_dump(dict(cfg), sort_keys=False)
            assert yaml.safe_load(text) == dict(cfg)
    assert yaml.safe_load(config_to_yaml({})) == {}


def test_read_logs_keeps_the_order_and_the_errors_on_every_core(tmp_path):
    from msev_cli import log as runlog

    paths = []
    for i in range(runlog.PARALLEL_READS + 5):  # enough to be read by forked workers
        path = tmp_path / f"job{i}" / "log.h5"
        datasets = {
            "metrics/adaptive/rms_tracking_error": np.float64(i),
            "cases/adaptive/y": np.ones(3),
        }
        write_log(path, config_yaml=f"seed: {i}\n", status="complete", datasets=datasets)
        paths.append(path)
    (tmp_path / "bad.h5").write_bytes(b"not hdf5")
    paths.insert(7, tmp_path / "bad.h5")
    logs = runlog.read_logs(paths, data="metrics")
    assert isinstance(logs[7], LogError) and "bad.h5" in str(logs[7])
    good = [log for log in logs if not isinstance(log, LogError)]
    assert [log.config["seed"] for log in good] == list(range(runlog.PARALLEL_READS + 5))
    assert [float(log["metrics/adaptive/rms_tracking_error"]) for log in good] == list(
        range(runlog.PARALLEL_READS + 5)
    )
    assert all("cases/adaptive/y" not in log for log in good)  # metrics only
    # headers without the configuration: what a sweep's summary reads
    bare = runlog.read_logs(paths[:3], data=False, config=False)
    assert [log.config for log in bare] == [{}, {}, {}] and bare[0].complete


def test_the_temporary_of_a_log_is_found_as_stale_and_nothing_else_is(tmp_path):
    # what a writer killed mid-write leaves (montecarlo removes it after a cancelled Ray run)
    from msev_cli.log import stale_temporaries, temporary_path

    path = tmp_path / "seed=3" / "log.h5"
    path.parent.mkdir()
    tmp = temporary_path(path)
    tmp.write_bytes(b"")
    other = path.parent / ".log.h5.12345.tmp"  # another process's
    other.write_bytes(b"")
    (path.parent / "log.h5").write_bytes(b"")
    (path.parent / ".other.h5.1.tmp").write_bytes(b"")
    assert stale_temporaries(path) == sorted([tmp, other])
