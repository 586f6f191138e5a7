"""Tests of msev_cli.nominal: eq. (31), its optimisers, the cache and the paper's observations."""

import io
import json
import os
import subprocess
import sys
import textwrap
import warnings
from pathlib import Path

import numpy as np
import pytest
import yaml
from scipy import optimize

from msev_cli import nominal as nm
from msev_cli import state as st
from msev_cli import trajectory
from msev_cli.errors import ConfigError, SimulationFailure
from msev_cli.nominal import store
from msev_cli.plant import load
from msev_cli.plant.aircraft import integrate
from msev_cli.plant.aircraft import nominal as an
from msev_cli.plant.aircraft import nominal_kernels as kernels

ROOT = Path(__file__).resolve().parents[1]
T = 0.5


def default_nominal_section():
    return yaml.safe_load((ROOT / "conf" / "nominal" / "default.yaml").read_text())


@pytest.fixture(scope="module")
def short():
    return trajectory.load("short")


@pytest.fixture(scope="module")
def paper():
    return trajectory.load("paper")


@pytest.fixture(scope="module")
def short_run(aerosonde, short):
    return an.compute_nominal(aerosonde, short, T, short.samples, 4)


# -- configuration ----------------------------------------------------------------------------------


def test_default_yaml_is_the_code_default():
    cfg = default_nominal_section()
    assert nm.validate(cfg) == nm.validate(None)
    assert cfg["method"] == "bounded" and cfg["bounds"] == [-0.25, 0.25]


@pytest.mark.parametrize("horizon", [0, -3, 2.5, "4", True])
def test_horizon_below_one_or_not_integer_is_refused(aerosonde, short, horizon):
    with pytest.raises(ConfigError) as err:
        an.compute_nominal(aerosonde, short, T, 10, horizon)
    assert err.value.key == "horizon"
    assert "integer >= 1" in err.value.rule


def test_inverted_bounds_are_refused(aerosonde, short):
    with pytest.raises(ConfigError) as err:
        an.compute_nominal(aerosonde, short, T, 10, 4, bounds=(0.2, -0.2))
    assert err.value.key == "nominal.bounds"
    assert err.value.rule == "lower bound must be below upper bound"
    assert str(err.value) == (
        "invalid config: nominal.bounds=[0.2, -0.2]: lower bound must be below upper bound"
    )


@pytest.mark.parametrize(
    ("over", "key"),
    [
        ({"method": "powell"}, "nominal.method"),
        ({"bounds": [0.1, 0.1]}, "nominal.bounds"),
        ({"bounds": [0.1]}, "nominal.bounds"),
        ({"bounds": "wide"}, "nominal.bounds"),
        ({"xatol": 0.0}, "nominal.xatol"),
        ({"window": -1.0}, "nominal.window"),
        ({"maxiter": 0}, "nominal.maxiter"),
        ({"n_sub": 0}, "nominal.n_sub"),
        ({"infeasible_run": 0}, "nominal.infeasible_run"),
        ({"on_infeasible": "ignore"}, "nominal.on_infeasible"),
        ({"tolerance": 1.0}, "nominal.tolerance"),
    ],
)
def test_nominal_section_validation(over, key):
    with pytest.raises(ConfigError) as err:
        nm.validate({**default_nominal_section(), **over})
    assert err.value.key == key


def test_bad_T_and_samples(aerosonde, short):
    with pytest.raises(ConfigError) as err:
        an.compute_nominal(aerosonde, short, 0.0, 10, 4)
    assert err.value.key == "T"
    with pytest.raises(ConfigError) as err:
        an.compute_nominal(aerosonde, short, T, 0, 4)
    assert err.value.key == "samples"


# -- the result ---------------------------------------------------------------------------------------


def test_result_arrays_and_attributes(short_run, short):
    r = short_run
    K = short.samples
    assert r.x.shape == (K + 1, 12) and r.u.shape == (K, 3)
    assert r.z_desired.shape == (K + 1,) and r.deflection.shape == (K + 1,)
    assert r.evaluations.shape == (K,) and r.evaluations.min() >= 1
    assert np.all(np.isfinite(r.x))
    assert np.all(r.u[:, st.DA] == 0.0) and np.all(r.u[:, st.DR] == 0.0)
    assert np.all(np.abs(r.delta_e) <= 0.25)
    assert np.allclose(r.z_desired, short.z_nom(r.x[:, st.X]))
    assert np.array_equal(r.deflection, r.x[:, st.Z] - r.z_desired)
    assert r.status == "ok" and r.warnings == []
    attrs = r.attrs()
    assert attrs["horizon"] == 4 and attrs["method"] == "bounded"


def test_nominal_state_follows_the_plant(short_run, aerosonde):
    r = short_run
    n_sub = aerosonde.n_substeps(T)
    for k in (0, 37, len(r.u) - 1):
        x1 = integrate.step(k * T, r.x[k], r.u[k], aerosonde.params, np.zeros(3), T, n_sub)
        assert np.array_equal(x1, r.x[k + 1])


def test_starts_trimmed_at_the_first_waypoint(short_run, short):
    x0 = short_run.x[0]
    assert x0[st.X] == short.x0 and x0[st.Z] == -short.altitude0
    assert short_run.deflection[0] == 0.0


@pytest.fixture(scope="module")
def predictor(aerosonde):
    """The airframe whose public ``step`` integrates a sample exactly as the prediction of
    eq. (31) does: the plant's own steps (nominal.n_sub = null, the default)."""
    assert nm.DEFAULTS["n_sub"] is None
    plant = load("aerosonde")
    assert plant.n_substeps(T) == aerosonde.n_substeps(T)
    assert np.array_equal(plant.params, aerosonde.params)
    return plant


def eq31_cost(plant, traj, k, x, horizon, de):
    """Eq. (31), computed here, not by msev_cli.nominal: from x(kT), hold δE = ``de`` and
    δA = δR = 0 over the samples k … k+N−1 with the public ``Aircraft.step``, and take
    [Z((k+N)T) − Z_nom((k+N)T)]² with the trajectory's own Z_nom. Leaving the domain costs inf."""
    u = np.zeros(3)
    u[st.DE] = de
    try:
        for j in range(horizon):
            x = plant.step(k * T + j * T, x, u, T=T)
    except SimulationFailure:
        return np.inf
    return float((x[st.Z] - traj.z_nom_state(x, (k + horizon) * T)) ** 2)


@pytest.mark.parametrize("method", ["bounded", "secant", "nelder-mead"])
def test_the_chosen_elevator_minimises_eq31_on_a_grid(aerosonde, predictor, short, method):
    K, N = 120, 4
    r = an.compute_nominal(aerosonde, short, T, K, N, method=method)
    grid = np.linspace(-0.25, 0.25, 501)
    for k in (0, 25, 60, 110):
        x = r.x[k]
        de = r.delta_e[k]

        def cost(g, x=x, k=k):
            return eq31_cost(predictor, short, k, x, N, g)

        f_star = cost(de)
        coarse = np.array([cost(g) for g in grid])
        assert f_star <= coarse.min() + 1e-12
        assert abs(de - grid[np.argmin(coarse)]) <= grid[1] - grid[0]
        fine = de + np.linspace(-2e-4, 2e-4, 201)  # step 2e-6 rad
        f_fine = np.array([cost(g) for g in fine])
        best = fine[np.argmin(f_fine)]
        assert abs(de - best) <= 1e-5 + 2e-6  # xatol, plus the fine grid's step
        # no worse than the cost one tolerance away from the grid's best
        assert f_star <= f_fine[np.abs(fine - best) <= 1e-5].max()


def test_bounded_search_matches_scipy_fminbound(aerosonde, short, short_run):
    x, k = short_run.x[50], 50
    args = (k * T, x, aerosonde.params, T, 20, 4, short.table(), short.mode)
    ours = an.fminbound(-0.2, 0.05, 1e-5, 500, an.Prediction(*args))

    def f(de):
        return kernels.deflection_cost(de, *args)

    ref = optimize.minimize_scalar(
        f, bounds=(-0.2, 0.05), method="bounded", options={"xatol": 1e-5}
    )
    assert ours[0] == pytest.approx(ref.x, abs=1e-12)
    assert ours[2] == ref.nfev


def test_methods_agree(aerosonde, short, short_run):
    nelder = an.compute_nominal(aerosonde, short, T, 60, 4, method="nelder-mead")
    secant = an.compute_nominal(aerosonde, short, T, 60, 4, method="secant")
    assert (nelder.method, secant.method) == ("nelder-mead", "secant")
    for r in (nelder, secant):
        assert np.max(np.abs(r.delta_e - short_run.delta_e[:60])) < 5e-5
    assert nelder.evaluations.mean() > short_run.evaluations.mean() > secant.evaluations.mean()


def test_secant_falls_back_to_brent_where_the_domain_limits(short):
    slow = load("aerosonde", domain={"min_airspeed": 22.0})
    with pytest.warns(RuntimeWarning):
        sec = an.compute_nominal(slow, steep(), T, 80, 4, method="secant")
        ref = an.compute_nominal(slow, steep(), T, 80, 4, method="bounded")
    assert sec.domain_limited.sum() >= 20
    assert np.max(np.abs(sec.delta_e - ref.delta_e)) < 5e-5


def test_warm_start_window_does_not_trap_the_search(aerosonde, short):
    narrow = an.compute_nominal(aerosonde, short, T, 60, 4, nominal_section={"window": 1e-4})
    wide = an.compute_nominal(aerosonde, short, T, 60, 4, nominal_section={"window": 0.5})
    assert np.max(np.abs(narrow.delta_e - wide.delta_e)) < 5e-5


def test_prediction_substeps_are_accurate(aerosonde, short_run, short):
    x = short_run.x[40]
    for de in (-0.25, -0.12, 0.1):
        fine = kernels.predict(20.0, x, de, aerosonde.params, T, 200, 4)
        used = kernels.predict(20.0, x, de, aerosonde.params, T, 20, 4)
        assert abs(fine[st.Z] - used[st.Z]) < 1e-5  # m, against dZ/d(δE) of about 50 m/rad


# -- the paper's observations, on the default trajectory --------------------------------------------

#: Thresholds stated in docs/nominal.md.
N4_RMS_LIMIT = 0.02  # m


@pytest.mark.slow
def test_the_paper_observations_on_the_default_trajectory(aerosonde, paper):
    """§5 of the issue, Fig. 4-8: one test, so that the three runs are computed once per session
    (pytest-xdist spreads tests over workers and a module fixture would run on each)."""
    runs = {n: an.compute_nominal(aerosonde, paper, T, paper.samples, n) for n in (2, 4, 20)}
    s = {n: r.summary() for n, r in runs.items()}
    # the default trajectory is flyable for every horizon
    for n, r in runs.items():
        assert r.status == "ok", (n, r.warnings)
        assert np.all(np.isfinite(r.x)), n
    # N = 2 moves the elevator more than N = 20: more total variation, at least as often on a
    # bound, and a faster largest change from one sample to the next
    assert s[2]["total_variation"] > s[20]["total_variation"], s
    assert s[2]["fraction_at_bound"] >= s[20]["fraction_at_bound"], s
    step2, step20 = (np.max(np.abs(np.diff(runs[n].delta_e))) for n in (2, 20))
    assert step2 > 2.0 * step20, (step2, step20)
    # N = 20 deflects further from the nominal trajectory than N = 2 (and N = 4), in RMS
    assert s[20]["rms_deflection"] > s[2]["rms_deflection"], s
    assert s[20]["rms_deflection"] > s[4]["rms_deflection"], s
    # N = 4 tracks the default trajectory
    assert s[4]["rms_deflection"] < N4_RMS_LIMIT, s


# -- infeasible trajectories --------------------------------------------------------------------------


def steep(**over):
    waypoints = [[0.0, 100.0], [100.0, 100.0], [300.0, 250.0], [2400.0, 250.0]]
    return trajectory.load("short", **{"waypoints": waypoints, **over})


@pytest.mark.parametrize("method", ["bounded", "secant"])
def test_optimum_on_a_bound_for_long_is_a_warning(aerosonde, method):
    with pytest.warns(RuntimeWarning, match="lower elevator bound"):
        r = an.compute_nominal(aerosonde, steep(), T, 80, 4, method=method)
    assert r.status == "infeasible"
    assert len(r.warnings) == 1 and "consecutive samples" in r.warnings[0]
    assert r.at_bound().sum() >= 20


def test_optimum_on_a_bound_can_be_an_error(aerosonde):
    with pytest.raises(SimulationFailure, match="lower elevator bound"):
        an.compute_nominal(aerosonde, steep(), T, 80, 4, nominal_section={"on_infeasible": "error"})


def test_a_short_run_on_a_bound_is_tolerated(aerosonde):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        r = an.compute_nominal(aerosonde, steep(), T, 80, 4, nominal_section={"infeasible_run": 60})
    assert r.status == "ok" and r.at_bound().sum() > 0


def test_stall_limited_optimum_is_a_warning():
    slow = load("aerosonde", domain={"min_airspeed": 22.0})
    with pytest.warns(RuntimeWarning, match="domain"):
        r = an.compute_nominal(slow, steep(), T, 80, 4)
    assert r.status == "infeasible"
    assert any("aircraft's domain" in w for w in r.warnings)
    assert r.domain_limited.sum() >= 20


def test_starting_outside_the_domain_is_a_failure(short):
    fast = load("aerosonde", domain={"min_airspeed": 25.5})  # the trim speed is 25 m/s
    with pytest.warns(RuntimeWarning, match="initial .trimmed. state is outside"):
        r = an.compute_nominal(fast, short, T, 20, 4)
    assert r.status == "failed" and r.failure_step == 0
    assert "min_airspeed" in r.failure
    assert np.all(np.isnan(r.x[1:])) and np.all(np.isnan(r.deflection[1:]))
    with pytest.raises(SimulationFailure):
        an.compute_nominal(fast, short, T, 20, 4, nominal_section={"on_infeasible": "error"})


def test_leaving_the_domain_stops_with_a_failure():
    # a short horizon on an impossible climb: the elevator saturates nose-up, the autothrottle
    # cannot hold the speed, and the nominal state falls below a raised minimum airspeed
    slow = load("aerosonde", domain={"min_airspeed": 23.0})
    with pytest.warns(RuntimeWarning, match="left the aircraft's domain during sample"):
        r = an.compute_nominal(slow, steep(), T, 80, 1)
    assert r.status == "failed" and r.failure_step is not None and r.failure_step > 0
    k = r.failure_step
    assert np.all(np.isfinite(r.x[: k + 1])) and np.all(np.isnan(r.x[k + 1 :]))
    assert np.isfinite(r.u[k, st.DE]) and np.all(np.isnan(r.u[k + 1 :]))


# -- the cache --------------------------------------------------------------------------------------


def _run(ac, traj, tmp_path, T_=T, K=8, N=2, section=None):
    return an.load_or_compute_nominal(ac, traj, T_, K, N, nm.validate(section), tmp_path)


def test_cache_roundtrip(aerosonde, short, tmp_path):
    r1, hit1 = _run(aerosonde, short, tmp_path)
    r2, hit2 = _run(aerosonde, short, tmp_path)
    assert (hit1, hit2) == (False, True)
    for name in ("x", "u", "z_desired", "deflection", "evaluations", "domain_limited"):
        assert np.array_equal(getattr(r1, name), getattr(r2, name), equal_nan=True)
    assert (r2.horizon, r2.method, r2.status) == (2, "bounded", "ok")
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        f"nominal-{an.cache_key(aerosonde, short, T, 8, 2, nm.validate(None))}.npz"
    ]


def _variants(aerosonde, short):
    other_waypoints = trajectory.load_config("short")["waypoints"]
    other_waypoints[2][1] += 1.0
    return {
        "plant": dict(ac=load("aerosonde", mass=11.5)),
        "trajectory": dict(traj=trajectory.load("short", waypoints=other_waypoints)),
        "T": dict(T_=0.4),
        "horizon": dict(N=3),
        "samples": dict(K=9),
        "method": dict(section={"method": "nelder-mead"}),
        "bounds": dict(section={"bounds": [-0.25, 0.2]}),
        "xatol": dict(section={"xatol": 2e-5}),
        "n_sub": dict(section={"n_sub": 21}),
        "window": dict(section={"window": 0.02}),
    }


@pytest.mark.parametrize(
    "part",
    [
        "plant",
        "trajectory",
        "T",
        "horizon",
        "samples",
        "method",
        "bounds",
        "xatol",
        "n_sub",
        "window",
    ],
)
def test_changing_any_part_of_the_key_misses(aerosonde, short, tmp_path, part):
    _, hit = _run(aerosonde, short, tmp_path)
    assert not hit
    over = _variants(aerosonde, short)[part]
    ac = over.pop("ac", aerosonde)
    traj = over.pop("traj", short)
    r, hit = _run(ac, traj, tmp_path, **over)
    assert not hit, part
    _, hit_again = _run(ac, traj, tmp_path, **over)
    assert hit_again, part
    assert len(list(tmp_path.glob("nominal-*.npz"))) == 2


def test_reporting_settings_are_not_in_the_key(aerosonde, short, tmp_path):
    _run(aerosonde, short, tmp_path)
    _, hit = _run(
        aerosonde, short, tmp_path, section={"infeasible_run": 3, "on_infeasible": "warn"}
    )
    assert hit


def test_the_cache_format_and_the_code_are_in_the_key(aerosonde, short, monkeypatch):
    defaults = nm.validate(None)
    key = an.cache_key(aerosonde, short, T, 8, 2, defaults)
    assert key == an.cache_key(aerosonde, short, T, 8, 2, nm.validate({"method": "bounded"}))
    monkeypatch.setattr(store, "CACHE_FORMAT", store.CACHE_FORMAT + 1)
    assert an.cache_key(aerosonde, short, T, 8, 2, defaults) != key
    monkeypatch.undo()
    monkeypatch.setattr(an, "code_fingerprint", lambda files: "0" * 64)
    assert an.cache_key(aerosonde, short, T, 8, 2, defaults) != key


def test_feasibility_is_rechecked_on_a_hit(aerosonde, tmp_path):
    traj = steep()
    with pytest.warns(RuntimeWarning):
        r1, _ = an.load_or_compute_nominal(aerosonde, traj, T, 60, 4, nm.validate(None), tmp_path)
    with pytest.warns(RuntimeWarning, match="lower elevator bound"):
        r2, hit = an.load_or_compute_nominal(aerosonde, traj, T, 60, 4, nm.validate(None), tmp_path)
    assert hit and r2.status == "infeasible" and r2.warnings == r1.warnings
    with pytest.raises(SimulationFailure):
        strict = nm.validate({"on_infeasible": "error"})
        an.load_or_compute_nominal(aerosonde, traj, T, 60, 4, strict, tmp_path)


def test_a_corrupt_cache_file_is_recomputed(aerosonde, short, tmp_path):
    r1, _ = _run(aerosonde, short, tmp_path)
    (path,) = tmp_path.glob("nominal-*.npz")
    path.write_bytes(b"not a zip file")
    r2, hit = _run(aerosonde, short, tmp_path)
    assert not hit
    assert np.array_equal(r1.x, r2.x)
    _, hit = _run(aerosonde, short, tmp_path)
    assert hit


def test_a_failed_write_leaves_nothing_behind(aerosonde, short, tmp_path, monkeypatch):
    def boom(src, dst):
        raise OSError("disk full")

    import msev_cli.cache

    monkeypatch.setattr(msev_cli.cache.os, "replace", boom)  # the cache's atomic writer
    with pytest.raises(OSError, match="disk full"):
        _run(aerosonde, short, tmp_path)
    assert list(tmp_path.iterdir()) == []


def test_cache_dir_is_created_and_none_disables_it(aerosonde, short, tmp_path):
    target = tmp_path / "a" / "b"
    _, hit = _run(aerosonde, short, target)
    assert not hit and len(list(target.glob("*.npz"))) == 1
    r, hit = an.load_or_compute_nominal(aerosonde, short, T, 8, 2, nm.validate(None), None)
    assert not hit and r.x.shape == (9, 12)


def test_parallel_jobs_writing_the_same_key_are_safe(aerosonde, short, tmp_path):
    script = textwrap.dedent(
        """
        import json, sys
        from msev_cli import nominal, trajectory
        from msev_cli.plant import load
        from msev_cli.plant.aircraft.nominal import load_or_compute_nominal
        traj = trajectory.load("short")
        ac = load("aerosonde")
        for _ in range(2):
            r, hit = load_or_compute_nominal(
                ac, traj, 0.5, 20, 2, nominal.validate(None), sys.argv[1]
            )
        print(json.dumps(float(r.x[-1, 11])))
        """
    )
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    procs = [
        subprocess.Popen(
            [sys.executable, "-c", script, str(tmp_path)],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            env=env,
            text=True,
        )
        for _ in range(2)
    ]
    outs = [p.communicate(timeout=120) for p in procs]
    assert [p.returncode for p in procs] == [0, 0], [o[1][-2000:] for o in outs]
    z = {json.loads(o[0]) for o in outs}
    assert len(z) == 1
    files = sorted(p.name for p in tmp_path.iterdir())
    assert files == [f"nominal-{an.cache_key(aerosonde, short, T, 20, 2, nm.validate(None))}.npz"]
    r, hit = an.load_or_compute_nominal(aerosonde, short, T, 20, 2, nm.validate(None), tmp_path)
    assert hit and float(r.x[-1, 11]) in z


# -- progress ---------------------------------------------------------------------------------------


class _Tty(io.StringIO):
    def isatty(self):
        return True


def test_progress_bar_only_on_a_terminal(aerosonde, short, monkeypatch, capsys):
    an.compute_nominal(aerosonde, short, T, 30, 2, progress=True)
    assert capsys.readouterr().err == ""  # pytest's stderr is not a terminal
    tty = _Tty()
    monkeypatch.setattr(sys, "stderr", tty)
    an.compute_nominal(aerosonde, short, T, 30, 2, progress=False)
    assert tty.getvalue() == ""
    an.compute_nominal(aerosonde, short, T, 30, 2, progress=True)
    assert "nominal N=2" in tty.getvalue()


# -- validation once ---------------------------------------------------------------------------------


def test_a_run_validates_the_plant_trajectory_and_nominal_sections_once(monkeypatch):
    """The run schema validates each section once; the constructors, the nominal search and its
    cache key trust the result (issue 11, §3)."""
    from msev_cli.cli import compose_config
    from msev_cli.nominal import settings
    from msev_cli.plant.aircraft import config as aircraft_config
    from msev_cli.plant.aircraft import loop as aircraft_loop
    from msev_cli.schema import validate as validate_run
    from msev_cli.trajectory import path
    from msev_cli.trajectory import settings as trajectory_settings

    calls = []

    def counted(module, name, label):
        real = getattr(module, name)

        def wrapper(*args, **kwargs):
            calls.append(label)
            return real(*args, **kwargs)

        monkeypatch.setattr(module, name, wrapper)

    # every name under which a validator is reachable
    for module in (settings, an):
        counted(module, "validate", "nominal")
    for module in (trajectory_settings, path):
        counted(module, "validate", "trajectory")
    for module in (aircraft_config, aircraft_loop):
        counted(module, "validate_aircraft", "plant")
    cfg = validate_run(compose_config(["trajectory=short", "samples=12", "cache_dir=null"]))
    assert sorted(calls) == ["nominal", "plant", "trajectory"]
    ref = aircraft_loop.prepare(cfg)
    assert sorted(calls) == ["nominal", "plant", "trajectory"]
    assert ref["nominal"].x.shape == (13, 12) and ref["trajectory"].config == cfg["trajectory"]
