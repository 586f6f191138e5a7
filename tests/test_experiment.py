"""The paper's experiment on the aircraft: defaults, the log, failures, and the claims of §4."""

import numpy as np
import pytest

from msev_cli import claims
from msev_cli import state as st
from msev_cli.log import read_log
from msev_cli.simulate import execute, run


def test_default_run_is_the_paper_experiment(compose):
    cfg = compose()
    assert cfg["plant"]["name"] == "aerosonde" and cfg["trajectory"]["name"] == "paper"
    assert cfg["horizon"] == 4 and cfg["model"]["order"] == 4 and cfg["noise"]["var"] == 50.0
    assert cfg["cases"] == ["adaptive", "fixed", "open_loop"] and cfg["samples"] == 1200
    # the tuned weights (controller=aerosonde): the preset's own keys are the adaptive case's,
    # and every other case with weights of its own has them (docs/tuning.md; mv has none: λ = 0);
    # the bound du_max is every case's (issue 21 §1)
    assert cfg["controller"]["U"] == 1.0 and cfg["controller"]["du_max"] == 0.025  # U: no scale
    assert set(cfg["controller"]["case_overrides"]) == {
        "fixed", "lqg", "lqg_fixed", "gmv", "gmv_fixed", "pid"
    }  # fmt: skip
    assert not any("du_max" in v for v in cfg["controller"]["case_overrides"].values())
    assert cfg["controller"]["case_overrides"]["fixed"]["U"] == 1.0  # its own, tuned
    assert cfg["controller"]["case_overrides"]["fixed"]["W"] != cfg["controller"]["W"]
    paper = compose("controller=paper")["controller"]
    assert (paper["W"], paper["S"], paper["U"]) == ([0.01, 0, 0, 0], [0.02] * 4, 1000.0)


def test_aircraft_log_has_the_documented_datasets(tmp_path, cache, compose):
    K = 120
    cfg = compose(f"samples={K}", f"cache_dir={cache}", "disturbance=paper")
    path, status, _ = execute(cfg, tmp_path)
    assert status == "complete"
    log = read_log(path)
    for case in log.cases:
        c = log.case(case)
        assert c["x"].shape == (K + 1, 12) and c["u"].shape == (K, 3)
        for key in ("du", "u_dev", "y", "z_meas", "tracking_error", "eps", "time_constant"):
            assert c[key].shape == (K,), key
        assert c["theta"].shape == (K, 12) and c["gain"].shape == (K, 4)
        # z_meas is the true Z plus noise; the tracking error is Z minus the nominal Z
        np.testing.assert_allclose(
            c["tracking_error"], c["x"][:K, st.Z] - log["nominal/x"][:K, st.Z], atol=1e-9
        )
        assert np.all(np.abs(c["u"][:, st.DE]) <= 0.25)
    assert log["nominal/x"].shape == (K + 1, 12) and log["nominal/u"].shape == (K, 3)
    assert log["linearization/time_constant"].shape == (K,)
    assert log["disturbance/gust"].shape == (K, 3)
    assert log.group_attrs["nominal"]["horizon"] == 4
    assert "cache_hit" in log.group_attrs["nominal"]


def test_a_diverging_case_fails_alone_with_step_and_reason(tmp_path, cache, compose):
    cfg = compose("samples=600", "max_error=40", f"cache_dir={cache}")
    path, status, error = execute(cfg, tmp_path)
    log = read_log(path)
    assert status == "failed" and "open_loop" in error
    failed = log.group_attrs["cases/open_loop"]
    assert failed["status"] == "failed" and 0 < failed["failed_step"] < 600
    assert "max_error" in failed["reason"]
    for case in ("adaptive", "fixed"):
        assert log.group_attrs[f"cases/{case}"]["status"] == "complete"
        assert np.all(np.isfinite(log.case(case)["tracking_error"]))


def test_paper_weights_keep_the_ordering_adaptive_fixed_open_loop(cache, compose):
    for seed in (0, 1):
        cases = run(compose("controller=paper", f"seed={seed}", f"cache_dir={cache}")).case_results
        rms = {c.name: c.metrics["rms_tracking_error"] for c in cases}
        assert rms["adaptive"] < rms["fixed"] < rms["open_loop"], rms


#: The claims that do not hold here, measured (docs/model.md) with the presets tuned under the
#: matched-effort protocol (issue 21): GMV with the prototype's lambda = 0.1 is stable on
#: Example A (its known-parameter stability limit is 0.0265), so it does not diverge; tuned MSEV
#: and tuned LQG do equally well, at matched effort (J: MSEV's loss -6 % +- 5 %) and with the same
#: weights (RMS e: +0.8 % +- 7 %); with both laws compiled, the LQG that iterates its Riccati
#: equation once a sample costs 1.3-1.5x MSEV's step (the estimator of eq. 12 dominates both),
#: below the 2x asked; the ARMAX time constant of the adaptive case drifts to 10-20 s in the
#: second half of the run, where its model explains the steady offset by a slow pole (0.875 in
#: median |ln ratio| from the linearised one, beyond ln 2 = 0.693); and after a payload drop or a CG shift the
#: tuned PID, whose integral removes the offset, does better than the adaptive MSEV (after the
#: elevator loss the adaptive MSEV does better).
NOT_HOLDING = {
    "time constants agree",
    "NMP: GMV with the prototype's lambda = 0.1 diverges",
    "some performance loss against LQG, both tuned (J)",
    "some performance loss against LQG, same weights",
    "MSEV is cheaper than LQG",
    "adaptive < pid after payload_drop",
    "adaptive < pid after cg_shift",
}


@pytest.mark.slow
def test_the_paper_claims_over_ten_held_out_seeds():
    # thresholds: msev_cli/claims.py and docs/model.md; the seeds 100-109 are not tuning's 0-4
    found = claims.results(claims.HELD_OUT)
    text = "\n".join(f"{name}: {ok}: {detail}" for name, ok, detail in found)
    assert len(found) == 19, text
    for name, ok, _ in found:
        assert ok == (name not in NOT_HOLDING), text


def test_the_jsbsim_claim_names_its_aircraft_and_refuses_one_without_a_preset(capsys):
    # the claim on JSBSim flies each aircraft's matched-effort preset; a name without one stops
    # before any run, in one line naming the option and the missing file
    assert claims.aircraft_overrides("f16") == ["plant=jsbsim", "plant.aircraft=f16",
                                                "controller=jsbsim_f16"]  # fmt: skip
    with pytest.raises(SystemExit) as stop:
        claims.main(["--aircraft", "c172x,wright_flyer"])
    assert stop.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert "--aircraft wright_flyer" in err and "conf/controller/jsbsim_wright_flyer.yaml" in err
    with pytest.raises(SystemExit):
        claims.main(["--seeds", "1"])
    assert "--seeds 1: must be at least 2" in capsys.readouterr().err
