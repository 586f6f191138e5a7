"""Integral action through one model option, ``model.integral`` (issue 22 §0), the ARMAX plant's
constant load ``plant.load``, and the estimator's tracking options per case (§4)."""

import numpy as np
import pytest

from msev_cli.errors import ConfigError
from msev_cli.simulate import run

#: Every case of the model-based laws (the PID has no model).
MODEL_CASES = ["adaptive", "fixed", "open_loop", "lqg", "lqg_fixed", "gmv", "gmv_fixed", "mv"]

#: What ``plant=armax samples=300`` gave for every model-based case at f703707, before
#: ``model.integral`` existed: (RMS tracking error, Σ of the last Θ̂, Σ of Δu), for either state
#: estimate. Printed with repr; they matched to the last bit on the machine that recorded them.
GOLDEN = {
    "predicted": {
        "adaptive": (4.914206534999234, 0.7457950207765223, 0.5039258050332065),
        "fixed": (4.915548261673477, 0.6, 0.2579350559994631),
        "open_loop": (4.954609409599772, 0.7300864905318738, 0.0),
        "lqg": (4.792518156921615, 0.864866889954746, 1.2898828551423285),
        "lqg_fixed": (4.799620834569031, 0.6, 0.7820908250012757),
        "gmv": (4.644892755801821, 0.9407092522274649, 0.8903787006749309),
        "gmv_fixed": (4.6338960789215, 0.6, 1.8553370819554167),
        "mv": (4.645297538996368, 0.9422078283319173, 0.9650816385175982),
    },
    "current": {
        "adaptive": (4.912426768680579, 0.7553001214916373, 0.3844250127548781),
        "fixed": (4.912259696318502, 0.6, 0.1689069647227266),
        "open_loop": (4.954609409599772, 0.7300864905318738, 0.0),
        "lqg": (4.792603733506445, 0.9225598714839525, 1.0614105308533521),
        "lqg_fixed": (4.788139249069629, 0.6, 0.43665220529207216),
        "gmv": (4.622283618199007, 0.8355844317107216, 2.397217614224999),
        "gmv_fixed": (4.6172295672892325, 0.6, 1.7261558516408622),
        "mv": (4.621895797303896, 0.8354278894555919, 2.3992490960567947),
    },
}


@pytest.mark.parametrize("estimate", ["predicted", "current"])
def test_the_default_model_is_the_paper_armax_as_before(compose, estimate):
    cfg = compose("plant=armax", "samples=300", "progress=false", f"cases=[{','.join(MODEL_CASES)}]",
                  f"controller.state_estimate={estimate}")  # fmt: skip
    assert cfg["model"]["integral"] == "none" and cfg["plant"]["load"] == 0.0
    result = run(cfg, compiled=True)
    for case in result.case_results:
        assert "constant" not in case.arrays and "no_equilibrium" not in case.events
        got = (case.metrics["rms_tracking_error"], float(np.sum(case.arrays["theta"][-1])),
               float(np.sum(case.arrays["du"])))  # fmt: skip
        # the same to round-off on any machine (bit for bit on the one that recorded them)
        np.testing.assert_allclose(got, GOLDEN[estimate][case.name], rtol=1e-12, atol=1e-15,
                                   err_msg=case.name)  # fmt: skip


def batch_mean(e, batches=20):
    """The mean of ``e`` and its standard error by batch means (the error is autocorrelated)."""
    means = e[: len(e) // batches * batches].reshape(batches, -1).mean(axis=1)
    return means.mean(), means.std(ddof=1) / np.sqrt(batches)


#: plant=armax with a constant load L = 10 on its output: u_ss = −A(1)L/B(1) = −1.33 is within
#: the bound; little noise and excitation, so that the standard errors are small beside L.
LOADED = ["plant=armax", "plant.load=10.0", "plant.noise_std=0.3", "plant.excitation_std=0.3",
          "controller.du_max=3.0", "controller.gmv.lam=1.0", "samples=2000", "progress=false",
          "cases=[adaptive,lqg,gmv]"]  # fmt: skip


def test_integral_action_removes_the_offset_of_a_constant_load_that_the_armax_model_keeps(compose):
    offsets = {}
    for integral in ("none", "constant"):
        result = run(compose(*LOADED, f"model.integral={integral}"), compiled=True)
        for case in result.case_results:
            assert case.status == "complete", (integral, case.name)
            offsets[integral, case.name] = batch_mean(case.arrays["tracking_error"][1000:])
    for name in ("adaptive", "lqg", "gmv"):
        mean, se = offsets["constant", name]
        assert abs(mean) < 3 * se, (name, mean, se)  # zero steady-state offset
        off, off_se = offsets["none", name]
        # without it: an offset of at least a tenth of the load, far beyond either error
        assert abs(off) > max(1.0, 10 * se, 5 * off_se), (name, off, off_se, se)


def test_the_constant_is_logged_and_the_fixed_cases_hold_the_loads_true_constant(compose):
    cfg = compose(*LOADED, "model.integral=constant", "samples=200",
                  "cases=[adaptive,fixed,open_loop,lqg_fixed,gmv_fixed,mv,pid]")  # fmt: skip
    result = run(cfg)
    # A(1)·L = (1 − 1.5 + 0.7)·10 = 2: the model A y = B u + D e + c of the loaded plant
    for name in ("fixed", "lqg_fixed", "gmv_fixed"):
        case = result.case(name)
        np.testing.assert_allclose(case.arrays["constant"], 2.0, rtol=1e-12)
        assert case.arrays["theta"].shape == (200, 12) and case.events["no_equilibrium"] == 0
    # from zeros the first model has B̂(1) = 0: no equilibrium, counted, and the loop goes on
    assert result.case("mv").events["no_equilibrium"] >= 1 and result.status == "complete"
    assert result.case("open_loop").arrays["du"].max() == 0.0
    assert "constant" not in result.case("pid").arrays


def test_the_python_loop_of_a_contributors_law_regulates_to_the_same_equilibrium(compose):
    # a law without a compiled step (docs/extending.md) with MSEV's gain in Python: the compiled
    # MSEV's results, the constant load and its equilibrium included
    from msev_cli.controllers.msev import MSEVController, msev_gain
    from msev_cli.controllers.self_tuning import SelfTuningController
    from msev_cli.plant import kind_module
    from msev_cli.simulate import run_case, stream

    W, S, U = [0.01, 0.0], [0.02, 0.02], 10.0

    class PythonMSEV(SelfTuningController):
        def gain(self, phi, psi, gamma):
            return msev_gain(phi, psi, np.diag(W), np.array(S), U)[0], {}

    cfg = compose(*LOADED, "model.integral=constant", "model.order=2", "samples=300")
    streams = lambda purpose: stream(0, purpose)  # noqa: E731
    options = {"p0": 1000.0, "constant": True}
    controllers = (MSEVController("msev", 2, W, S, U, **options),
                   PythonMSEV("python", 2, **options))  # fmt: skip
    compiled, python = (
        run_case(kind_module("armax").build(cfg), controller, 300, streams, 0.0, du_max=3.0,
                 excitation_std=0.3, compiled=True)
        for controller in controllers
    )  # fmt: skip
    assert np.isnan(compiled.step_seconds) and np.isfinite(python.step_seconds)
    assert compiled.status == python.status == "complete"
    assert {k: v for k, v in compiled.events.items() if k != "denominator_guards"} == python.events
    assert python.events["no_equilibrium"] >= 1
    for key in ("tracking_error", "du", "theta", "constant", "xhat", "gain"):
        np.testing.assert_allclose(python.arrays[key], compiled.arrays[key], rtol=1e-9,
                                   atol=1e-9, err_msg=key)  # fmt: skip


@pytest.mark.parametrize(
    "override, key",
    [
        ("model.integral=carima", "model.integral"),
        ("model.integral=null", "model.integral"),
        ("plant.load=heavy", "plant.load"),
        ("controller.estimator.forgetting=0", "controller.estimator.forgetting"),
        ("controller.estimator.max_trace=-1", "controller.estimator.max_trace"),
        ("+controller.estimator.lambda=0.9", "controller.estimator.lambda"),
        ("+controller.case_overrides.pid.estimator.forgetting=0.9",
         "controller.case_overrides.pid.estimator"),
        # with the constant, Θ has 3n + 1 entries
        ("model.theta0=[0,0,1,0,0,0]", "model.theta0"),
    ],
)  # fmt: skip
def test_bad_values_are_refused_in_one_line_naming_the_key(compose, override, key):
    extra = ["model.integral=constant"] if key == "model.theta0" else []
    with pytest.raises(ConfigError) as info:
        compose("plant=armax", "model.order=2", *extra, override)
    assert info.value.key == key
    assert "\n" not in str(info.value)


def test_the_estimators_tracking_options_can_be_set_per_case(compose):
    # controller.case_overrides.<case>.estimator: adaptive forgets, lqg keeps the model's λ = 1
    base = ["plant=armax", "samples=300", "progress=false", "cases=[adaptive,lqg]"]
    per_case = run(compose(*base, "+controller.case_overrides.adaptive.estimator.forgetting=0.98"))
    everywhere = run(compose(*base, "model.forgetting=0.98"))
    default = run(compose(*base))
    theta = {name: r.case("adaptive").arrays["theta"] for name, r in
             (("per_case", per_case), ("everywhere", everywhere), ("default", default))}  # fmt: skip
    np.testing.assert_array_equal(theta["per_case"], theta["everywhere"])
    assert not np.array_equal(theta["per_case"], theta["default"])
    np.testing.assert_array_equal(per_case.case("lqg").arrays["theta"],
                                  default.case("lqg").arrays["theta"])  # fmt: skip
    assert compose(*base)["controller"]["estimator"] == dict.fromkeys(
        ("forgetting", "max_trace", "reset_trace")
    )


def test_the_estimators_tuning_entry_gives_a_valid_case_override(compose):
    from msev_cli.controllers.self_tuning import ESTIMATOR_TUNING

    override = ESTIMATOR_TUNING.overrides({"forgetting_gap": 0.02})
    assert override == {"estimator": {"forgetting": 0.98}}
    cfg = compose("plant=armax", "+controller.case_overrides.adaptive.estimator.forgetting=0.98")
    assert cfg["controller"]["case_overrides"]["adaptive"]["estimator"]["forgetting"] == 0.98
    assert ESTIMATOR_TUNING.defaults(cfg["controller"]) == {  # every option off
        "forgetting_gap": 0.0, "max_trace": float("inf"), "reset_trace": 0.0
    }  # fmt: skip
    assert ESTIMATOR_TUNING.defaults({"estimator": {"forgetting": 0.99}})["forgetting_gap"] == (
        pytest.approx(0.01)
    )
