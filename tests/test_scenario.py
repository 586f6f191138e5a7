"""Scenarios (the ``scenario`` section, msev_cli.plant.scenario): events on the true plant, in
both loops, bitwise the run without events before the first; what each quantity does to the
equations; the one-line refusal of a bad event; the log and the recovery measures."""

import numpy as np
import pytest

from msev_cli import metrics
from msev_cli.errors import ConfigError
from msev_cli.log import read_log
from msev_cli.plant import load
from msev_cli.plant.aircraft import integrate, numpy_model
from msev_cli.plant.aircraft import params as layout
from msev_cli.plant.aircraft.scenario import INITIAL, event_params
from msev_cli.simulate import run, stream, write_run_log
from tests.test_compiled_loop import assert_same_cases, bits

#: A short aircraft run (150 samples, 75 s) and the sample of its events.
SHORT = ["samples=150", "progress=false"]
EVENT_T, EVENT_K = 40.0, 80


def early_bits_equal(with_events, without, k_event):
    """Every case's per-step datasets bitwise equal up to the event's sample (its output y(k_e)
    included, the state x up to x(k_e)), and the tracking error different after it."""
    for a, b in zip(with_events.case_results, without.case_results, strict=True):
        for key, value in a.arrays.items():
            x, y = np.asarray(value, dtype=float), np.asarray(b.arrays[key], dtype=float)
            if x.ndim and x.shape[0] > k_event:
                np.testing.assert_array_equal(bits(x[: k_event + 1]), bits(y[: k_event + 1]),
                                              err_msg=f"{a.name}/{key}")  # fmt: skip
        e_a, e_b = a.arrays["tracking_error"], b.arrays["tracking_error"]
        assert not np.array_equal(e_a[k_event + 1 :], e_b[k_event + 1 :]), a.name


@pytest.mark.parametrize(
    "plant, extra, event",
    [
        (["plant=aerosonde"], ["cases=[adaptive,open_loop,pid]"],
         "{t:40.0,mass_scale:0.95,elevator_effectiveness:0.9}"),
        (["plant=aerosonde"], ["cases=[lqg]", "disturbance=dryden"],
         "{t:40.0,cg_shift:[-0.004,0.0,0.001]},{t:60.0,thrust_scale:0.8}"),
        (["plant=armax"], ["cases=[adaptive,fixed,gmv]"], "{t:40.0,b:[0.8,0.3],a:[-1.4,0.6]}"),
    ],
)  # fmt: skip
def test_before_the_first_event_the_run_is_bitwise_the_calm_one_in_both_loops(
    compose, plant, extra, event
):
    cfg = compose(*SHORT, *plant, *extra, f"scenario.events=[{event}]")
    calm = compose(*SHORT, *plant, *extra)
    python, compiled = run(cfg), run(cfg, compiled=True)
    assert python.status == "complete"
    assert all(np.isnan(c.step_seconds) for c in compiled.case_results)  # it did run compiled
    assert_same_cases(python, compiled)
    early_bits_equal(python, run(calm, compiled=True), EVENT_K)


def test_an_armax_b_jump_follows_the_new_difference_equation(compose):
    # the true plant: A = 1 - 1.5q^-1 + 0.7q^-2, B = q^-1 + 0.5q^-2, D = 1 - 0.2q^-1 + 0.1q^-2
    cfg = compose("plant=armax", "samples=400", "progress=false", "cases=[adaptive,open_loop]",
                  "scenario.events=[{t:100.0,b:[0.8,0.3]}]")  # fmt: skip
    result = run(cfg, compiled=True)
    k_e = 200
    e = cfg["plant"]["noise_std"] * stream(cfg["seed"], "plant").standard_normal(400)
    a, d = cfg["plant"]["a"], cfg["plant"]["d"]
    for case in result.case_results:
        y, u = case.arrays["tracking_error"], case.arrays["u"]  # y: the true output (no noise)
        direct = np.zeros(400)
        for k in range(400):
            b = [1.0, 0.5] if k <= k_e else [0.8, 0.3]
            total = e[k]
            for i in (1, 2):
                if k - i >= 0:
                    total += -a[i - 1] * direct[k - i] + b[i - 1] * u[k - i] + d[i - 1] * e[k - i]
            direct[k] = total
        np.testing.assert_allclose(y, direct, rtol=1e-9, atol=1e-9, err_msg=case.name)
        # and it did change: the old equation misses the outputs after the event
        old = direct.copy()
        for k in range(k_e + 1, 400):
            old[k] = e[k] + sum(-a[i - 1] * old[k - i] + [1.0, 0.5][i - 1] * u[k - i]
                                + d[i - 1] * e[k - i] for i in (1, 2))  # fmt: skip
        assert np.max(np.abs(y[k_e + 1 :] - old[k_e + 1 :])) > 0.1


def _specific(aircraft, t, x, u, throttle, params):
    """(Fx/m from u', M/Jy from q') of the bare airframe at a state with p = q = r = 0, v = 0."""
    out = np.empty(12)
    integrate.airframe_derivatives(t, x, u, params, throttle, np.zeros(3), out)
    g, theta = params[layout.G], x[8]
    return out[0] + g * np.sin(theta), out[4]


def test_mass_scale_changes_the_acceleration_as_f_over_m_predicts():
    aircraft = load("aerosonde", mass_rate=-0.001)
    tr = aircraft.trim(25.0, 100.0)
    x, u, throttle = tr.x.copy(), tr.u.copy(), tr.throttle
    x[1] = 0.0  # no sideslip velocity: u' = -g sin(theta) + Fx/m exactly (p = q = r = 0)
    base = aircraft.params
    t_e, s = 300.0, 0.8
    dropped = event_params(base, {**INITIAL, "mass_scale": (s, t_e)})
    m_te = base[layout.MASS] + base[layout.MASS_RATE] * t_e
    for t, mass in ((t_e, s * m_te), (400.0, base[layout.MASS] - 0.4 - (1 - s) * m_te)):
        old = _specific(aircraft, t, x, u, throttle, base)
        new = _specific(aircraft, t, x, u, throttle, dropped)
        m_old = base[layout.MASS] + base[layout.MASS_RATE] * t
        fx = aircraft.forces_moments(t, x, u, throttle, gravity=False).force[0]
        np.testing.assert_allclose(new[0], fx / mass, rtol=1e-12)
        np.testing.assert_allclose(new[0] / old[0], m_old / mass, rtol=1e-12)
        # inertia proportional to the mass: the pitch acceleration by the same factor
        np.testing.assert_allclose(new[1] / old[1], m_old / mass, rtol=1e-12)
    # the initial values leave the vector bitwise as it was
    np.testing.assert_array_equal(bits(event_params(base, INITIAL)), bits(base))


def test_cg_shift_takes_the_moments_about_the_new_cg_as_the_numpy_model_does():
    aircraft = load("aerosonde")
    tr = aircraft.trim(25.0, 100.0)
    x = tr.x.copy()
    x[4], x[1] = 0.1, 0.3  # some pitch rate and sideslip: every force component non-zero
    shift = (-0.02, 0.01, 0.03)
    moved = event_params(aircraft.params, {**INITIAL, "cg_shift": shift})
    f0, m0 = numpy_model.airframe_forces(x, tr.u, aircraft.params, tr.throttle, np.zeros(3))
    f1, m1 = numpy_model.airframe_forces(x, tr.u, moved, tr.throttle, np.zeros(3))
    np.testing.assert_allclose(m1, m0 - np.cross(shift, f0), rtol=1e-12)
    np.testing.assert_array_equal(f1, f0)
    from msev_cli.plant.aircraft import aerosonde

    out = aerosonde.forces_moments(x, tr.u[0], tr.u[1], tr.u[2], moved, tr.throttle, np.zeros(3))
    np.testing.assert_allclose(out[3:6], m1, rtol=1e-11)
    # lift ahead of an aft CG pitches the nose up
    assert m1[1] > m0[1]


def test_elevator_effectiveness_and_thrust_scale_scale_their_terms():
    aircraft = load("aerosonde")
    tr = aircraft.trim(25.0, 100.0)
    from msev_cli.plant.aircraft import aerosonde

    def pitch_and_thrust(params, de):
        out = aerosonde.forces_moments(tr.x, 0.0, de, 0.0, params, tr.throttle, np.zeros(3))
        return out[4], out[6]

    weak = event_params(aircraft.params, {**INITIAL, "elevator_effectiveness": 0.6,
                                          "thrust_scale": 0.5})  # fmt: skip
    (m_full, t_full), (m_zero, _) = (
        pitch_and_thrust(aircraft.params, -0.1),
        pitch_and_thrust(aircraft.params, 0.0),
    )
    (m_weak, t_weak), (m_weak0, _) = pitch_and_thrust(weak, -0.1), pitch_and_thrust(weak, 0.0)
    np.testing.assert_allclose(m_weak - m_weak0, 0.6 * (m_full - m_zero), rtol=1e-12)
    np.testing.assert_allclose(m_weak0, m_zero, rtol=1e-12)
    np.testing.assert_allclose(t_weak, 0.5 * t_full, rtol=1e-12)


@pytest.mark.parametrize(
    "overrides, key, rule",
    [
        (["scenario.events=[{t:30.0,b:[0.8,0.3]}]"], "scenario.events[0].b", "unknown quantity"),
        (["plant=armax", "scenario.events=[{t:30.0,mass_scale:0.9}]"],
         "scenario.events[0].mass_scale", "unknown quantity"),
        (["scenario.events=[{t:75.0,mass_scale:0.9}]"], "scenario.events[0].t",
         "must be a time in the run"),
        (["scenario.events=[{t:0.0,mass_scale:0.9}]"], "scenario.events[0].t",
         "must be a time in the run"),
        (["scenario.events=[{t:-1.0,thrust_scale:0.9}]"], "scenario.events[0].t",
         "must be a time in the run"),
        (["scenario.events=[{t:30.0,mass_scale:-0.9}]"], "scenario.events[0].mass_scale",
         "> 0"),
        (["scenario.events=[{t:30.0,elevator_effectiveness:-0.1}]"],
         "scenario.events[0].elevator_effectiveness", ">= 0"),
        (["plant=armax", "scenario.events=[{t:30.0,b:[0.8,0.3,0.1]}]"], "scenario.events[0].b",
         "list of 2"),
        (["plant=armax_nmp", "scenario.events=[{t:30.0,d:[0.1,0.2]}]"], "scenario.events[0].d",
         "list of 1"),
        (["scenario.events=[{t:30.0,cg_shift:[0.01]}]"], "scenario.events[0].cg_shift",
         "list of 3"),
        (["scenario.events=[{t:30.0}]"], "scenario.events[0]", "sets no quantity"),
        (["plant=jsbsim", "scenario.events=[{t:30.0,b:[0.8]}]"], "scenario.events[0].b",
         "unknown quantity"),
    ],
)  # fmt: skip
def test_a_bad_event_is_refused_before_any_work_in_one_line(compose, overrides, key, rule):
    with pytest.raises(ConfigError) as info:
        compose(*overrides, "samples=150", "progress=false")
    assert info.value.key == key
    assert rule in info.value.rule
    assert "\n" not in str(info.value)


def test_the_command_line_form_of_an_armax_jump_composes(compose):
    cfg = compose("plant=armax", "scenario.events=[{t:600.0,b:[0.8,0.3]}]")
    assert cfg["scenario"] == {"name": "calm", "events": [{"t": 600.0, "b": [0.8, 0.3]}]}


@pytest.mark.parametrize("name", ["payload_drop", "elevator_loss", "cg_shift"])
def test_every_shipped_scenario_composes_and_runs(compose, name):
    cfg = compose(f"scenario={name}", "progress=false", "samples=604", "cases=[adaptive]")
    assert cfg["scenario"]["name"] == name and cfg["scenario"]["events"]
    default = compose()
    assert all(0 < e["t"] <= (default["samples"] - 1) * default["T"]
               for e in cfg["scenario"]["events"])  # inside the default run  # fmt: skip
    result = run(cfg, compiled=True)
    calm = run(compose("progress=false", "samples=604", "cases=[adaptive]"), compiled=True)
    assert result.status == "complete"
    early_bits_equal(result, calm, 600)


def test_the_log_has_the_scenario_its_events_and_the_recovery_measures(compose, tmp_path):
    cfg = compose(*SHORT, "cases=[adaptive,pid]", "scenario.name=drop",
                  "scenario.events=[{t:60.0,thrust_scale:0.9},{t:40.0,mass_scale:0.95}]")  # fmt: skip
    write_run_log(run(cfg, compiled=True), tmp_path / "log.h5")
    log = read_log(tmp_path / "log.h5")
    assert log.attrs["scenario"] == "drop"
    columns = list(log.group_attrs["scenario"]["columns"])
    assert columns[:3] == ["t", "sample", "mass_scale"] and "cg_shift_z" in columns
    table = log.data["scenario/events"]
    assert table.shape == (2, len(columns))
    np.testing.assert_array_equal(table[:, :2], [[40.0, 80.0], [60.0, 120.0]])  # sorted by time
    assert table[0, columns.index("mass_scale")] == 0.95
    assert np.isnan(table[0, columns.index("thrust_scale")])
    for case in ("adaptive", "pid"):
        attrs = log.group_attrs[f"cases/{case}"]
        e = log.case(case)["tracking_error"]
        assert attrs["peak_error_after_event"] == np.max(np.abs(e[80:]))
        assert attrs["recovery_time"] == metrics.recovery_time(e, [80, 120], 0.5, 200)
    from msev_cli.report.tables import case_table

    assert {"recovery_time", "peak_error_after_event"} <= set(case_table(log).columns)
    # a calm run: an empty table, NaN measures, and no such columns
    write_run_log(run(compose(*SHORT, "cases=[pid]"), compiled=True), tmp_path / "calm.h5")
    calm = read_log(tmp_path / "calm.h5")
    assert calm.attrs["scenario"] == "calm" and calm.data["scenario/events"].shape == (0, 8)
    assert np.isnan(calm.group_attrs["cases/pid"]["recovery_time"])
    assert "recovery_time" not in case_table(calm).columns


def test_the_report_marks_the_events_on_its_time_plots(compose, tmp_path):
    from msev_cli.report.figure_style import EVENT_STYLE, EVENTS_NOTE, caption
    from msev_cli.report.figures import fig09

    cfg = compose(*SHORT, "cases=[adaptive]", "scenario.events=[{t:40.0,mass_scale:0.95}]")
    write_run_log(run(cfg, compiled=True), tmp_path / "log.h5")
    fig = fig09(read_log(tmp_path / "log.h5"))
    lines = [ln for ln in fig.axes[0].lines if ln.get_linestyle() == EVENT_STYLE["ls"]
             and list(ln.get_xdata()) == [EVENT_K, EVENT_K]]  # fmt: skip
    assert len(lines) == 1 and EVENTS_NOTE in caption(fig)


def test_recovery_time_on_a_synthetic_error():
    T, k_e = 0.5, 200
    e = np.tile([1.0, -1.0], 200)  # RMS 1 before the event: the band is 2
    # 30 s off; the 40-sample moving RMS is back in the band once one sample of 10 is left in
    # its window, from k = 298 on: sqrt((100 + 39) / 40) = 1.86, against 2.44 with two
    e[200:260] = 10.0
    assert metrics.recovery_band(e, k_e, T, transient=0) == 2.0
    assert metrics.recovery_time(e, [k_e], T, transient=0) == (298 - k_e) * T
    assert metrics.peak_error_after_event(e, [k_e]) == 10.0
    assert metrics.recovery_time(e, [], T) != metrics.recovery_time(e, [], T)  # NaN: no event
    assert np.isnan(metrics.peak_error_after_event(e, []))
    calm = np.tile([1.0, -1.0], 200)
    assert metrics.recovery_time(calm, [k_e], T, transient=0) == 0.0  # never left the band
    never = calm.copy()
    never[-1] = 100.0
    assert metrics.recovery_time(never, [k_e], T, transient=0) == np.inf
    failed = calm.copy()
    failed[300:] = np.nan
    assert metrics.recovery_time(failed, [k_e], T, transient=0) == np.inf
    # the last event counts: measured from k = 250, the same recovery is 24 s
    assert metrics.recovery_time(e, [k_e, 250], T, transient=0) == (298 - 250) * T
