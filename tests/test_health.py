"""The health of the adaptive loop (issue 22 §5, docs/model.md): the frozen-time closed loop's
spectral radius ρ(Φ̂ + Ψ̂M) at every step, the zeros of B̂, and the parameter and model errors
against the truth in force at each step, against independent references and on the known ARMAX
plants (the model error's measure itself, and on the aircraft: tests/test_model_error.py)."""

import numpy as np
import pytest
import scipy.linalg

from msev_cli.innovations import b_zero_radius, closed_loop_radius
from msev_cli.metrics import health_metrics, health_series, parameter_errors
from msev_cli.model_error import armax_markov, model_errors
from msev_cli.simulate import run, true_theta

#: Every model-based case of the registry, with the PID and the open loop.
ALL = "cases=[adaptive,fixed,open_loop,lqg,lqg_fixed,gmv,gmv_fixed,mv,pid]"
#: The cases that fly a gain: each logs the radius (the open loop and the PID do not).
FLOWN = ("adaptive", "fixed", "lqg", "lqg_fixed", "gmv", "gmv_fixed", "mv")


def hand_built_closed_loop(a1, a2, b1, b2, m1, m2, current=False):
    """Eq. (4)-(5) for n = 2 written out: x(k+1) = Φx + Ψu with Φ = [[−a₁, 1], [−a₂, 0]],
    Ψ = [b₁, b₂]ᵀ, and u = M·x (or u = M·Φx on z(k), whose loop has the spectrum of Φ + ΨMΦ)."""
    phi = np.array([[-a1, 1.0], [-a2, 0.0]])
    psi = np.array([[b1], [b2]])
    m = np.array([[m1, m2]])
    return phi + psi @ (m @ phi if current else m)


@pytest.mark.parametrize("current", [False, True])
def test_the_radius_is_that_of_the_closed_loop_written_out_by_hand(current):
    rng = np.random.default_rng(7)
    rows = rng.normal(scale=0.8, size=(25, 6))  # a1 a2 b1 b2 m1 m2
    rows[0] = [-1.5, 0.7, 1.0, 0.5, 0.0, 0.0]  # no feedback: the plant's poles 0.75 ± 0.37j
    theta = np.column_stack([rows[:, 0], rows[:, 1], rows[:, 2], rows[:, 3], rng.normal(size=25),
                             rng.normal(size=25)])  # fmt: skip
    gain = rows[:, 4:6].copy()
    theta[5, 2], gain[9, 1] = np.nan, np.nan  # steps that did not run
    radius = closed_loop_radius(theta, gain, current=current)
    for k, row in enumerate(rows):
        if k in (5, 9):
            assert np.isnan(radius[k])
            continue
        reference = np.abs(scipy.linalg.eigvals(hand_built_closed_loop(*row, current))).max()
        assert radius[k] == pytest.approx(reference, rel=1e-12, abs=1e-14), k
    assert radius[0] == pytest.approx(np.abs(np.roots([1.0, -1.5, 0.7])).max())


def test_the_zeros_of_b_are_the_roots_of_its_polynomial():
    rng = np.random.default_rng(3)
    theta = rng.normal(size=(12, 9))  # n = 3: b = theta[:, 3:6]
    theta[4, 3] = 0.0  # b₁ = 0: one more delay, the zero of b₂z + b₃ alone
    theta[7, 3:6] = 0.0  # no B at all
    theta[8, 3:6] = [1.0, 0.5, 1.2]  # b₃/b₁ > 1: non-minimum-phase
    theta[10, 0] = np.nan  # a step that did not run
    got = b_zero_radius(theta)
    for k in range(12):
        if k in (7, 10):
            assert np.isnan(got[k]), k
            continue
        assert got[k] == pytest.approx(np.abs(np.roots(theta[k, 3:6])).max(), rel=1e-12), k
    assert got[4] == pytest.approx(abs(theta[4, 5] / theta[4, 4]))
    assert got[8] > 1.0
    # n = 1: B̂ = b₁ has no zero
    np.testing.assert_array_equal(b_zero_radius([[0.3, 2.0, 0.1]]), [0.0])


def test_the_metrics_count_the_steps_run():
    radius = np.array([0.5, 1.0, 1.2, np.nan])
    zeros = np.array([1.0, 1.5, 0.2, np.nan])  # a zero on the unit circle is not outside it
    theta = np.array([[2.0, 0.0], [1.0, 0.0], [1.0, 1.0], [np.nan, np.nan]])
    m = health_metrics(radius, zeros, health_series(theta, [1.0, 0.0]), transient=1)
    assert m["unstable_fraction"] == pytest.approx(2 / 3)
    assert m["nmp_fraction"] == pytest.approx(1 / 3)
    np.testing.assert_allclose(parameter_errors(theta, [1.0, 0.0]), [1.0, 0.0, 1.0, np.nan])
    assert m["parameter_error"] == pytest.approx(0.5)  # steps 1 and 2, after the transient
    unknown = health_metrics(errors=health_series(theta))  # the truth unknown
    assert np.isnan(unknown["parameter_error"]) and np.isnan(unknown["model_error"])
    assert set(health_metrics(b_zeros=zeros)) == {"nmp_fraction"}  # the open loop's


@pytest.fixture(scope="module")
def armax(compose):
    return run(compose("plant=armax", "samples=2000", "model.order=2", ALL))


@pytest.fixture(scope="module")
def nmp(compose):
    # MV on the true model (gmv_fixed with λ = 0) and on the estimate, bounded by du_max = 0.1
    return run(compose("plant=armax_nmp", "samples=600", ALL, "controller.gmv.lam=0"))


def test_the_fixed_loop_on_the_true_armax_plant_is_stable_at_every_step(armax):
    assert armax.status == "complete"
    for name in ("fixed", "lqg_fixed", "gmv_fixed"):
        case = armax.case(name)
        radius = case.arrays["closed_loop_radius"]
        assert np.all(radius < 1.0), name
        assert case.metrics["unstable_fraction"] == 0.0 and case.metrics["nmp_fraction"] == 0.0
        # it holds the true parameters: both errors are 0 at every step
        assert case.metrics["parameter_error"] == 0.0 and case.metrics["model_error"] == 0.0
        assert not case.arrays["parameter_error"].any() and not case.arrays["model_error"].any()
    # B = q⁻¹ + 0.5q⁻²: its one zero at −0.5
    np.testing.assert_allclose(armax.case("fixed").arrays["b_zero_radius"], 0.5, rtol=1e-12)


def test_only_the_cases_that_fly_a_gain_log_its_radius(armax):
    for case in armax.case_results:
        assert ("closed_loop_radius" in case.arrays) == (case.name in FLOWN), case.name
        assert ("unstable_fraction" in case.metrics) == (case.name in FLOWN), case.name
        assert ("b_zero_radius" in case.arrays) == (case.name != "pid"), case.name
    assert "parameter_error" not in armax.case("pid").metrics
    assert "model_error" not in armax.case("pid").metrics
    assert "parameter_error" not in armax.case("pid").arrays


def test_the_estimate_converges_to_the_known_plant(armax):
    truth = np.array([-1.5, 0.7, 1.0, 0.5, -0.2, 0.1])
    for name in ("adaptive", "lqg", "gmv", "open_loop"):
        case = armax.case(name)
        errors = parameter_errors(case.arrays["theta"], truth)
        assert case.metrics["parameter_error"] < 0.08, name
        assert errors[-1] < 0.05 and errors[-1] < 0.2 * errors[20], name
        assert np.mean(errors[1000:]) < np.mean(errors[200:600]), name  # still converging


def test_after_a_b_jump_the_errors_are_measured_against_the_new_plant(compose):
    # the jump of B at t = 600 s (sample 1200) with forgetting: the estimate moves to the new
    # plant, so its errors against the truth in force fall towards 0 while against the plant of
    # the start they would stay at the jump's size
    result = run(compose("plant=armax", "model.order=2", "cases=[adaptive,fixed]",
                         "scenario.events=[{t:600.0,b:[0.6,0.3]}]",
                         "+controller.case_overrides.adaptive.estimator.forgetting=0.99"))  # fmt: skip
    old = np.array([-1.5, 0.7, 1.0, 0.5, -0.2, 0.1])
    new = np.array([-1.5, 0.7, 0.6, 0.3, -0.2, 0.1])
    case = result.case("adaptive")
    theta, errors = case.arrays["theta"], case.arrays["parameter_error"]
    # y(1200) is still the old plant's, y(1201) the first of the new one
    np.testing.assert_array_equal(errors[:1201], parameter_errors(theta[:1201], old))
    np.testing.assert_array_equal(errors[1201:], parameter_errors(theta[1201:], new))
    late, early = slice(1700, 2000), slice(1201, 1251)
    against_old = parameter_errors(theta, old)
    settled = np.median(errors[late])
    assert settled < 0.15 and settled < 0.6 * np.median(errors[early])
    assert settled < 0.5 * np.median(against_old[late])
    assert case.metrics["parameter_error"] == pytest.approx(np.mean(errors[200:]), rel=1e-12)
    # the model error too: B̂/Â against the new B/A
    model = case.arrays["model_error"]
    np.testing.assert_array_equal(model[1201:], model_errors(theta[1201:], 2, armax_markov(new, 2)))
    against_old = model_errors(theta, 2, armax_markov(old, 2))
    assert np.median(model[late]) < 0.5 * np.median(against_old[late])
    # the fixed case holds the plant of the start: no error before the jump, the jump's after it
    fixed = result.case("fixed").arrays["parameter_error"]
    assert not fixed[:1201].any()
    np.testing.assert_allclose(fixed[1201:], np.linalg.norm(new - old) / np.linalg.norm(new))


def test_mv_on_the_non_minimum_phase_plant_is_unstable_at_every_step(nmp):
    mv_true = nmp.case("gmv_fixed")  # MV with the true parameters
    radius = mv_true.arrays["closed_loop_radius"]
    # MV cancels B′ = 0.9 + q⁻¹: its pole at the zero −1/0.9, the reference's 1.111
    np.testing.assert_allclose(radius, 1 / 0.9, rtol=1e-12)
    assert mv_true.metrics["unstable_fraction"] == 1.0
    for name in ("fixed", "gmv_fixed", "lqg_fixed"):
        assert nmp.case(name).metrics["nmp_fraction"] == 1.0, name
    # LQG on the same model stays stable: the NMP zero is not cancelled
    assert np.all(nmp.case("lqg_fixed").arrays["closed_loop_radius"] < 1.0)


@pytest.mark.parametrize("estimate", ["predicted", "current"])
def test_mv_places_the_closed_loop_poles_on_the_zeros_of_b(compose, estimate):
    # an independent check of the loop as flown, on either state: MV makes ŷ(k+1) = 0, so the
    # closed loop's characteristic polynomial is z·B̂(z)/b₁ at every step
    result = run(compose("plant=armax_nmp", "samples=400", "cases=[mv]",
                         f"controller.state_estimate={estimate}"))  # fmt: skip
    case = result.case("mv")
    radius, zeros = case.arrays["closed_loop_radius"], case.arrays["b_zero_radius"]
    ran = np.isfinite(radius)
    assert ran[:50].all()
    np.testing.assert_allclose(radius[ran][1:], zeros[ran][1:], rtol=1e-9)
    assert case.metrics["unstable_fraction"] > 0.5


def test_a_failed_case_has_no_radius_after_its_step(compose):
    # MV keeps the output bounded (its input diverges): a tight max_error stops the cases
    result = run(compose("plant=armax_nmp", "samples=400", "cases=[gmv_fixed,fixed]",
                         "controller.gmv.lam=0", "max_error=4"))  # fmt: skip
    for case in result.case_results:
        assert case.status == "failed", case.name
        k = case.failed_step
        assert 10 < k < 400
        for key in ("closed_loop_radius", "b_zero_radius"):
            values = case.arrays[key]
            assert np.all(np.isnan(values[k:])) and np.all(np.isfinite(values[:k])), key
    mv = result.case("gmv_fixed")
    assert np.all(mv.arrays["closed_loop_radius"][: mv.failed_step] >= 1.0)
    assert mv.metrics["unstable_fraction"] == 1.0  # over the steps run
    assert mv.metrics["nmp_fraction"] == 1.0


def test_the_python_and_the_compiled_loop_log_the_same_health(compose):
    def bits(a):
        return np.ascontiguousarray(a, dtype=np.float64).view(np.int64)

    cfg = compose("plant=armax_nmp", "samples=300", ALL, "controller.gmv.lam=0",
                  "controller.state_estimate=current")  # fmt: skip
    python, compiled = run(cfg), run(cfg, compiled=True)
    assert all(np.isnan(c.step_seconds) for c in compiled.case_results)  # it did run compiled
    for p, c in zip(python.case_results, compiled.case_results, strict=True):
        for key in ("closed_loop_radius", "b_zero_radius"):
            assert (key in p.arrays) == (key in c.arrays), (p.name, key)
            if key in p.arrays:
                # from the first update on (before it, the adaptive cases' B̂ = 0 has no zeros)
                assert np.isfinite(p.arrays[key][1:]).all(), (p.name, key)
                np.testing.assert_array_equal(bits(p.arrays[key]), bits(c.arrays[key]))
        for key in ("parameter_error", "model_error"):
            assert (key in p.arrays) == (key in c.arrays), (p.name, key)
            if key in p.arrays:
                np.testing.assert_array_equal(bits(p.arrays[key]), bits(c.arrays[key]))
        for key in ("unstable_fraction", "nmp_fraction", "parameter_error", "model_error"):
            assert (key in p.metrics) == (key in c.metrics)
            np.testing.assert_array_equal(p.metrics.get(key), c.metrics.get(key))


def test_the_true_parameters_are_known_only_for_the_armax_plant():
    from msev_cli.plant.armax.loop import ArmaxPlant

    plant = ArmaxPlant([-1.5, 0.7], [1.0, 0.5], [-0.2])
    np.testing.assert_array_equal(true_theta(plant, 3, 4),
                                  [[-1.5, 0.7, 0, 1, 0.5, 0, -0.2, 0, 0]] * 4)  # fmt: skip
    assert true_theta(plant, 1, 4) is None  # the model cannot hold the plant: no error to measure
    assert true_theta(object(), 4, 4) is None  # an aircraft


def test_the_log_keeps_the_health_and_a_light_log_its_metrics(compose, tmp_path, h5):
    import msev_cli as msev

    common = ["plant=armax", "samples=300", "model.order=2", "cases=[adaptive,pid]"]
    full = msev.run(common, log=tmp_path / "full").path
    light = msev.run([*common, "log=light"], log=tmp_path / "light").path
    import h5py

    with h5py.File(full) as f:
        assert f["cases/adaptive/closed_loop_radius"].shape == (300,)
        assert f["cases/adaptive/closed_loop_radius"].attrs["units"] == "1"
        assert f["cases/adaptive/b_zero_radius"].attrs["units"] == "1"
        for key in ("parameter_error", "model_error"):  # the truth is known: per step
            assert f[f"cases/adaptive/{key}"].shape == (300,)
            assert f[f"cases/adaptive/{key}"].attrs["units"] == "1"
        assert "closed_loop_radius" not in f["cases/pid"] and "unstable_fraction" not in f[
            "metrics/pid"]  # fmt: skip
    with h5py.File(light) as f:
        assert "closed_loop_radius" not in f["cases/adaptive"]
        assert "parameter_error" not in f["cases/adaptive"]  # its metric is kept
    for name in ("unstable_fraction", "nmp_fraction", "parameter_error", "model_error"):
        value = h5(light, f"metrics/adaptive/{name}")
        assert np.isfinite(value) and value == h5(full, f"metrics/adaptive/{name}"), name


def test_the_tables_give_the_health_of_each_case(compose, tmp_path):
    import msev_cli as msev
    from msev_cli.log import read_log
    from msev_cli.report.comparison import comparison_table
    from msev_cli.report.tables import case_table

    path = msev.run(["plant=armax_nmp", "samples=300", "cases=[fixed,gmv_fixed,open_loop,pid]",
                     "controller.gmv.lam=0"], log=tmp_path).path  # fmt: skip
    log = read_log(path)
    table = case_table(log)
    assert table.loc["gmv_fixed", "unstable_pct"] == 100.0
    assert table.loc["fixed", "unstable_pct"] == 0.0
    assert np.isnan(table.loc["open_loop", "unstable_pct"])  # it flies no gain
    assert (table.loc[["fixed", "gmv_fixed"], "nmp_pct"] == 100.0).all()  # the true B
    assert 0.0 < table.loc["open_loop", "nmp_pct"] < 100.0  # its estimate starts from zeros
    assert np.isnan(table.loc["pid", ["unstable_pct", "nmp_pct", "parameter_error"]]).all()
    stored = float(log["metrics/open_loop/parameter_error"])
    assert table.loc["open_loop", "parameter_error"] == stored and 0.0 < stored < 1.0
    numeric, display = comparison_table([log])
    assert numeric.loc["gmv_fixed", "unstable_pct.mean"] == 100.0
    assert numeric.loc["fixed", "parameter_error.mean"] == 0.0
    assert {"unstable_pct", "nmp_pct", "parameter_error"} <= set(display.columns)
