"""The closed loop on the known linear plant: common random numbers, variance, determinism."""

import numpy as np
import pytest

from msev_cli.errors import ConfigError
from msev_cli.log import read_log
from msev_cli.simulate import execute, run, stream

# Weights with a real effect on the unit-gain test plant (the paper's U = 1000 barely acts on it).
ACTIVE = ["plant=armax", "controller.W=1.0", "controller.S=0.0", "controller.U=0.5"]


def test_adaptive_output_variance_at_most_open_loop_on_the_same_noise(compose):
    cfg = compose(*ACTIVE, "model.order=2", "samples=3000", "plant.excitation_std=0.1", "seed=5")
    result = run(cfg)
    by_name = {c.name: c for c in result.case_results}
    var = {k: np.var(c.arrays["tracking_error"][500:]) for k, c in by_name.items()}
    assert var["adaptive"] <= var["open_loop"]
    # the true-parameter (fixed) MSEV loop also beats the open loop
    assert var["fixed"] <= var["open_loop"]
    # and the adaptive loop ends close to the fixed one, having learnt the plant
    assert var["adaptive"] <= 1.1 * var["fixed"]


def test_cases_share_the_noise_realisation(compose):
    cfg = compose(*ACTIVE, "model.order=2", "samples=200")
    adaptive, fixed, open_loop = run(cfg).case_results
    # before any correction acts (du = 0 at k = 0), all cases see the same measured output
    assert adaptive.arrays["y"][0] == fixed.arrays["y"][0] == open_loop.arrays["y"][0]
    # the cases differ only by their corrections: y - (response to du) is common to all
    first_du = np.flatnonzero(adaptive.arrays["du"] != 0)[0]
    np.testing.assert_array_equal(
        adaptive.arrays["y"][: first_du + 1], open_loop.arrays["y"][: first_du + 1]
    )


def test_adding_a_random_stream_changes_no_other_stream(compose):
    # turbulence adds the "turbulence" stream; the measurement noise of every case, which comes
    # from its own stream, must stay the same number for number
    base = ["trajectory=short", "samples=40", "cases=[open_loop,adaptive]", "seed=3"]
    calm = run(compose(*base))
    gusty = run(compose(*base, "disturbance=dryden"))
    for c, g in zip(calm.case_results, gusty.case_results, strict=True):
        noise_calm = c.arrays["y"] - c.arrays["tracking_error"]
        noise_gusty = g.arrays["y"] - g.arrays["tracking_error"]
        np.testing.assert_allclose(noise_gusty, noise_calm, rtol=0, atol=1e-12)
        # the turbulence did change the flight, so the comparison means something
        assert np.max(np.abs(g.arrays["tracking_error"] - c.arrays["tracking_error"])) > 1e-3
    # and the noise is the measurement stream's, scaled by its standard deviation
    expected = np.sqrt(50.0) * stream(3, "measurement").standard_normal(40)
    np.testing.assert_allclose(noise_calm, expected, rtol=0, atol=1e-12)


def test_open_loop_output_is_the_plant_response_to_noise_and_excitation(compose):
    cfg = compose("plant=armax", "model.order=2", "samples=400", "cases=[open_loop, fixed]")
    result = run(cfg)
    open_loop, fixed = result.case_results
    np.testing.assert_array_equal(open_loop.arrays["du"], 0.0)
    # the fixed case uses the true plant parameters
    np.testing.assert_allclose(fixed.arrays["theta"][-1], [-1.5, 0.7, 1.0, 0.5, -0.2, 0.1])


def test_same_config_and_seed_give_bitwise_identical_logs(tmp_path, compose):
    cfg = compose(*ACTIVE, "model.order=3", "samples=300", "seed=11")
    p1, s1, _ = execute(cfg, tmp_path / "one")
    p2, s2, _ = execute(cfg, tmp_path / "two")
    assert s1 == s2 == "complete"
    l1, l2 = read_log(p1), read_log(p2)
    assert l1.data.keys() == l2.data.keys()
    for key in l1.data:
        np.testing.assert_array_equal(l1.data[key], l2.data[key], err_msg=key)


def test_a_diverging_case_is_recorded_not_raised(tmp_path, compose):
    # an unstable plant in open loop grows without bound: the case must fail with a step and
    # a reason, and the other cases and the log must survive
    cfg = compose("plant=armax", "plant.a=[-2.2,1.3]", "model.order=2", "samples=5000")
    path, status, error = execute(cfg, tmp_path)
    log = read_log(path)
    assert status == "failed" and log.status == "failed"
    attrs = log.group_attrs["cases/open_loop"]
    assert attrs["status"] == "failed" and attrs["failed_step"] > 0 and attrs["reason"]
    assert "open_loop" in error


def test_another_plant_named_as_the_truth_is_flown_while_fixed_holds_the_model(compose):
    # the model is plant=armax; the loop flies Example A (plant=armax_nmp's section)
    base = ["plant=armax", "model.order=2", "samples=300", "cases=[fixed, open_loop]"]
    named = run(compose(*base, "truth=armax_nmp"))
    fixed, open_loop = named.case_results
    # the fixed case holds the model's parameters, not the truth's
    np.testing.assert_allclose(fixed.arrays["theta"][-1], [-1.5, 0.7, 1.0, 0.5, -0.2, 0.1])
    # the open loop's output is the truth's response: Example A driven by the same streams
    truth = compose("plant=armax_nmp", "samples=300", "cases=[open_loop]", "model.order=2",
                    "plant.excitation_std=1.0", "noise.var=0")  # fmt: skip
    alone = run(truth).case_results[0]
    np.testing.assert_array_equal(
        open_loop.arrays["tracking_error"], alone.arrays["tracking_error"]
    )
    assert not np.array_equal(open_loop.arrays["tracking_error"],
                              run(compose(*base)).case_results[1].arrays["tracking_error"])  # fmt: skip


def test_the_aircraft_truth_defaults_to_the_model_with_the_mismatch(compose):
    # truth=aerosonde names the model's own configuration: no mass mismatch, no fuel burn
    base = ["trajectory=short", "samples=40", "cases=[open_loop]"]
    named = run(compose(*base, "truth=aerosonde")).case_results[0]
    matched = run(compose(*base, "mismatch.mass_scale=1", "mismatch.mass_rate=0")).case_results[0]
    default = run(compose(*base)).case_results[0]
    np.testing.assert_array_equal(named.arrays["x"], matched.arrays["x"])
    assert not np.array_equal(named.arrays["x"], default.arrays["x"])


def test_a_truth_of_another_kind_or_name_is_refused(compose):
    with pytest.raises(ConfigError, match="same kind"):
        compose("truth=armax")
    with pytest.raises(ConfigError) as info:
        compose("plant=armax", "truth=nosuch")
    assert info.value.key == "truth" and "available" in info.value.rule
