"""The closed loop on the known linear plant: common random numbers, variance, determinism."""

import numpy as np

from msev_cli.log import read_log
from msev_cli.simulate import execute, run, stream

from .conftest import config

# Weights with a real effect on the unit-gain test plant (the paper's U = 1000 barely acts on it).
ACTIVE = ["plant=armax", "controller.W=1.0", "controller.S=0.0", "controller.U=0.5"]


def test_adaptive_output_variance_at_most_open_loop_on_the_same_noise():
    cfg = config(*ACTIVE, "model.order=2", "samples=3000", "plant.excitation_std=0.1", "seed=5")
    result = run(cfg)
    by_name = {c.name: c for c in result.cases}
    var = {k: np.var(c.arrays["tracking_error"][500:]) for k, c in by_name.items()}
    assert var["adaptive"] <= var["open_loop"]
    # the true-parameter (fixed) MSEV loop also beats the open loop
    assert var["fixed"] <= var["open_loop"]
    # and the adaptive loop ends close to the fixed one, having learnt the plant
    assert var["adaptive"] <= 1.1 * var["fixed"]


def test_cases_share_the_noise_realisation():
    cfg = config(*ACTIVE, "model.order=2", "samples=200")
    adaptive, fixed, open_loop = run(cfg).cases
    # before any correction acts (du = 0 at k = 0), all cases see the same measured output
    assert adaptive.arrays["y"][0] == fixed.arrays["y"][0] == open_loop.arrays["y"][0]
    # the cases differ only by their corrections: y - (response to du) is common to all
    first_du = np.flatnonzero(adaptive.arrays["du"] != 0)[0]
    np.testing.assert_array_equal(
        adaptive.arrays["y"][: first_du + 1], open_loop.arrays["y"][: first_du + 1]
    )


def test_adding_a_random_stream_changes_no_other_stream():
    # turbulence adds the "turbulence" stream; the measurement noise of every case, which comes
    # from its own stream, must stay the same number for number
    base = ["trajectory=short", "samples=40", "cases=[open_loop,adaptive]", "seed=3"]
    calm = run(config(*base))
    gusty = run(config(*base, "disturbance=dryden"))
    for c, g in zip(calm.cases, gusty.cases, strict=True):
        noise_calm = c.arrays["y"] - c.arrays["tracking_error"]
        noise_gusty = g.arrays["y"] - g.arrays["tracking_error"]
        np.testing.assert_allclose(noise_gusty, noise_calm, rtol=0, atol=1e-12)
        # the turbulence did change the flight, so the comparison means something
        assert np.max(np.abs(g.arrays["tracking_error"] - c.arrays["tracking_error"])) > 1e-3
    # and the noise is the measurement stream's, scaled by its standard deviation
    expected = np.sqrt(50.0) * stream(3, "measurement").standard_normal(40)
    np.testing.assert_allclose(noise_calm, expected, rtol=0, atol=1e-12)


def test_open_loop_output_is_the_plant_response_to_noise_and_excitation():
    cfg = config("plant=armax", "model.order=2", "samples=400", "cases=[open_loop, fixed]")
    result = run(cfg)
    open_loop, fixed = result.cases
    np.testing.assert_array_equal(open_loop.arrays["du"], 0.0)
    # the fixed case uses the true plant parameters
    np.testing.assert_allclose(fixed.arrays["theta"][-1], [-1.5, 0.7, 1.0, 0.5, -0.2, 0.1])


def test_same_config_and_seed_give_bitwise_identical_logs(tmp_path):
    cfg = config(*ACTIVE, "model.order=3", "samples=300", "seed=11")
    p1, s1, _ = execute(cfg, tmp_path / "one")
    p2, s2, _ = execute(cfg, tmp_path / "two")
    assert s1 == s2 == "complete"
    l1, l2 = read_log(p1), read_log(p2)
    assert l1.data.keys() == l2.data.keys()
    for key in l1.data:
        np.testing.assert_array_equal(l1.data[key], l2.data[key], err_msg=key)


def test_a_diverging_case_is_recorded_not_raised(tmp_path):
    # an unstable plant in open loop grows without bound: the case must fail with a step and
    # a reason, and the other cases and the log must survive
    cfg = config("plant=armax", "plant.a=[-2.2,1.3]", "model.order=2", "samples=5000")
    path, status, error = execute(cfg, tmp_path)
    log = read_log(path)
    assert status == "failed" and log.status == "failed"
    attrs = log.group_attrs["cases/open_loop"]
    assert attrs["status"] == "failed" and attrs["failed_step"] > 0 and attrs["reason"]
    assert "open_loop" in error
