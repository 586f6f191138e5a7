"""A scenario's events on a JSBSim truth (msev_cli.plant.jsbsim.scenario), each checked against
JSBSim's own properties:

- ``mass_scale``: ``inertia/mass-slugs`` and the inertia tensor times the scale, the CG kept;
- ``cg_shift``: ``inertia/cg-*-in`` moved by the shift, the mass and the inertia kept;
- ``elevator_effectiveness``: the pitching moment of a deflection times the effectiveness, the
  surface's deflection (the FCS and its actuator) unchanged;
- ``thrust_scale``: the propulsive force times the scale, acting at the thruster;
- the run bitwise the calm one before the first event, the model (nominal, prior) never seeing
  it; a shipped scenario end to end, with its log; one-line refusals.
"""

from __future__ import annotations

import numpy as np
import pytest

from msev_cli import state as st
from msev_cli.errors import ConfigError

jsbsim = pytest.importorskip("jsbsim")

INCH = 0.0254


def _truth(compose, quantities, aircraft="c172x"):
    """A trimmed truth whose copy has the edits of ``quantities``, with a mismatch's point mass
    (after the scenario's in the mass balance), its fuel frozen, one sample flown."""
    from msev_cli.plant.jsbsim.fdm import Flight
    from msev_cli.trajectory import Trajectory

    cfg = compose("plant=jsbsim", f"plant.aircraft={aircraft}", "samples=40")
    trajectory = Trajectory.from_config(cfg["trajectory"])
    flight = Flight(cfg["plant"], cfg["T"], quantities)
    flight.set_point_mass(11.4, [0.3, 0.1, 0.0])
    flight.trim(trajectory.airspeed, trajectory.altitude0)
    flight.freeze_fuel(True)
    flight.advance(1)
    return flight


def _mass_properties(fdm):
    """JSBSim's mass [slug], CG (structural frame, in) and inertias (``inertia/ixx-slugs_ft2``
    to ``iyz``) [slug ft²]."""
    cg = np.array([fdm[f"inertia/cg-{a}-in"] for a in "xyz"])
    inertia = np.array(
        [fdm[f"inertia/i{a}-slugs_ft2"] for a in ("xx", "yy", "zz", "xy", "xz", "yz")]
    )
    return fdm["inertia/mass-slugs"], cg, inertia


def _act(flight, events, steps=2):
    """The events acted on the truth, then ``steps`` JSBSim steps (a moved CG takes two: JSBSim
    takes the tanks' inertia about the CG of the step before, FGPropulsion::CalculateTankInertias)."""
    from msev_cli.plant.jsbsim.scenario import TruthEvents

    events_of = getattr(flight, "_events", None) or TruthEvents(flight)
    flight._events = events_of
    events_of.act(events)
    for _ in range(steps):
        flight.fdm.run()
    return _mass_properties(flight.fdm)


def test_a_mass_scale_event_scales_jsbsims_mass_and_inertia_about_the_same_cg(compose):
    flight = _truth(compose, ["mass_scale"])
    mass, cg, inertia = _mass_properties(flight.fdm)
    assert flight.fdm[f"inertia/pointmass-weight-lbs[{flight.point_mass_index}]"] > 0  # mismatch
    new_mass, new_cg, new_inertia = _act(flight, [{"t": 1.0, "mass_scale": 0.95}])
    assert new_mass == pytest.approx(0.95 * mass, rel=1e-12)
    np.testing.assert_allclose(new_inertia, 0.95 * inertia, rtol=1e-10, atol=1e-9)
    np.testing.assert_allclose(new_cg, cg, atol=1e-9)
    # relative to the truth as the run started, not to the value before: 1.0 undoes the drop
    back_mass, back_cg, back_inertia = _act(flight, [{"t": 2.0, "mass_scale": 1.0}])
    assert back_mass == pytest.approx(mass, rel=1e-12)
    np.testing.assert_allclose(back_inertia, inertia, rtol=1e-10, atol=1e-9)
    np.testing.assert_allclose(back_cg, cg, atol=1e-9)


def test_a_cg_shift_moves_jsbsims_cg_and_keeps_the_mass_and_the_inertia_about_it(compose):
    flight = _truth(compose, ["mass_scale", "cg_shift"])
    mass, cg, inertia = _mass_properties(flight.fdm)
    shift = [-0.005, 0.002, 0.001]  # m, body axes: aft, right, down
    new_mass, new_cg, new_inertia = _act(flight, [{"t": 1.0, "cg_shift": shift}])
    # the structural frame: x aft, y right, z up, in inches
    np.testing.assert_allclose(new_cg - cg, np.array([0.005, 0.002, -0.001]) / INCH, atol=1e-9)
    assert new_mass == pytest.approx(mass, rel=1e-12)
    np.testing.assert_allclose(new_inertia, inertia, rtol=1e-10, atol=1e-9)
    # a later drop keeps the shift, and both act together
    both = _act(flight, [{"t": 2.0, "mass_scale": 0.9}])
    assert both[0] == pytest.approx(0.9 * mass, rel=1e-12)
    np.testing.assert_allclose(both[1], new_cg, atol=1e-9)
    np.testing.assert_allclose(both[2], 0.9 * inertia, rtol=1e-10, atol=1e-9)


def test_elevator_effectiveness_scales_the_pitching_moment_of_a_deflection(compose):
    flight = _truth(compose, ["elevator_effectiveness"])
    fdm = flight.fdm
    x, de = flight.state(), fdm["fcs/elevator-cmd-norm"]
    position = (fdm["position/lat-geod-rad"], fdm["position/long-gc-rad"])
    moment, surface = {}, {}
    for eta in (1.0, 0.5, 0.0):
        fdm["msev/elevator-effectiveness"] = eta
        for d in (de, de + 0.1):  # the same state, two commands, settled (Flight.restart)
            assert flight.restart(x, d, position) is not None
            moment[eta, d], surface[eta, d] = (
                fdm["moments/m-aero-lbsft"],
                fdm["fcs/elevator-pos-rad"],
            )
    increment = {eta: moment[eta, de + 0.1] - moment[eta, de] for eta in (1.0, 0.5, 0.0)}
    assert abs(increment[1.0]) > 500.0  # lbs ft: the deflection does pitch the c172x
    assert increment[0.5] == pytest.approx(0.5 * increment[1.0], rel=1e-9)
    assert increment[0.0] == pytest.approx(0.0, abs=1e-9 * abs(increment[1.0]))
    # the FCS and its actuator unchanged: the same surface deflection
    assert surface[0.5, de + 0.1] == surface[1.0, de + 0.1] > surface[1.0, de]


@pytest.mark.parametrize("aircraft", ["c172x", "f16", "737"])  # a propeller, a jet, two jets
def test_thrust_scale_gives_the_thrust_times_the_scale_at_the_thruster(compose, aircraft):
    flight = _truth(compose, ["thrust_scale"], aircraft)
    fdm = flight.fdm
    external = [fdm[f"forces/fb{a}-external-lbs"] for a in "xyz"]
    assert external == [0.0, 0.0, 0.0]  # neutral before the event
    _act(flight, [{"t": 1.0, "thrust_scale": 1.2}], steps=1)
    prop = np.array([fdm[f"forces/fb{a}-prop-lbs"] for a in "xyz"])
    external = np.array([fdm[f"forces/fb{a}-external-lbs"] for a in "xyz"])
    thrust = sum(fdm[f"propulsion/engine[{i}]/thrust-lbs"] for i in range(flight.engines))
    assert prop[0] == pytest.approx(thrust, rel=1e-12) and thrust > 100.0
    np.testing.assert_allclose(prop + external, 1.2 * prop, rtol=1e-12, atol=1e-9)
    # the extra force's moment is its arm's from the thruster's acting location (P-factor
    # included) to the CG, body axes: r x F
    moment = np.array([fdm[f"moments/{a}-external-lbsft"] for a in "lmn"])
    arm = np.zeros(3)
    for i in range(flight.engines):
        at = np.array([fdm[f"propulsion/engine[{i}]/{a}-position"] for a in "xyz"])
        cg = np.array([fdm[f"inertia/cg-{a}-in"] for a in "xyz"])
        arm += np.array([cg[0] - at[0], at[1] - cg[1], cg[2] - at[2]]) / 12.0
    expected = np.cross(arm / flight.engines, external)
    np.testing.assert_allclose(moment, expected, rtol=1e-4, atol=1e-6 * np.abs(expected).max())


@pytest.fixture(scope="module")
def short_runs(compose, cache):
    """A 40-sample c172x run with every quantity's event at t = 10 s (k_e = 20) and the calm
    one, each case of both on the same noise."""
    from msev_cli.simulate import run

    common = ("plant=jsbsim", "samples=40", "progress=false", f"cache_dir={cache}",
              "cases=[adaptive,open_loop]")  # fmt: skip
    event = ("{t:10.0,mass_scale:0.95,cg_shift:[-0.005,0.0,0.001],elevator_effectiveness:0.8,"
             "thrust_scale:1.2}")  # fmt: skip
    return run(compose(*common, f"scenario.events=[{event}]")), run(compose(*common)), 20


def _group(result, key):
    """A run-level dataset of a run (the log's group ``key``), without its units."""
    value = result.groups[key]
    return np.asarray(value[0] if isinstance(value, tuple) else value)


def test_before_the_first_event_the_run_is_bitwise_the_calm_one(short_runs):
    with_events, calm, k_e = short_runs
    assert with_events.status == calm.status == "complete"
    # the model never sees the events: its nominal control and prior are the calm run's
    for key in ("nominal/u", "nominal/x", "prior/theta"):
        np.testing.assert_array_equal(_group(with_events, key), _group(calm, key), err_msg=key)
    for a, b in zip(with_events.case_results, calm.case_results, strict=True):
        for key, value in a.arrays.items():
            x, y = np.asarray(value, dtype=float), np.asarray(b.arrays[key], dtype=float)
            if x.ndim and x.shape[0] > k_e:
                # each sample before k_e (u, throttle, delta_applied: read after it is flown)
                np.testing.assert_array_equal(x[:k_e].view(np.int64), y[:k_e].view(np.int64),
                                              err_msg=f"{a.name}/{key}")  # fmt: skip
        for key in ("y", "x", "tracking_error", "mass"):  # and the outputs at k_e itself
            x, y = a.arrays[key], b.arrays[key]
            assert np.asarray(x[k_e]).tobytes() == np.asarray(y[k_e]).tobytes(), key
        mass_a, mass_b = a.arrays["mass"], b.arrays["mass"]
        assert mass_a[k_e + 1] == pytest.approx(0.95 * mass_b[k_e + 1], rel=1e-5)
        assert not np.array_equal(a.arrays["tracking_error"][k_e + 1 :],
                                  b.arrays["tracking_error"][k_e + 1 :]), a.name  # fmt: skip


def test_the_log_has_the_events_and_the_recovery_measures(short_runs, tmp_path):
    from msev_cli import metrics
    from msev_cli.log import read_log
    from msev_cli.simulate import write_run_log

    with_events, _, k_e = short_runs
    write_run_log(with_events, tmp_path / "log.h5")
    log = read_log(tmp_path / "log.h5")
    columns = list(log.group_attrs["scenario"]["columns"])
    units = list(log.group_attrs["scenario"]["units"])
    assert columns == ["t", "sample", "mass_scale", "cg_shift_x", "cg_shift_y", "cg_shift_z",
                       "elevator_effectiveness", "thrust_scale"]  # fmt: skip
    assert units == ["s", "1", "1", "m", "m", "m", "1", "1"]
    np.testing.assert_array_equal(log.data["scenario/events"],
                                  [[10.0, k_e, 0.95, -0.005, 0.0, 0.001, 0.8, 1.2]])  # fmt: skip
    e = log.case("adaptive")["tracking_error"]
    attrs = log.group_attrs["cases/adaptive"]
    assert attrs["peak_error_after_event"] == np.max(np.abs(e[k_e:]))
    assert attrs["recovery_time"] == metrics.recovery_time(e, [k_e], 0.5, 200)


@pytest.mark.slow
def test_a_shipped_scenario_runs_end_to_end_on_jsbsim(compose, cache, tmp_path):
    from msev_cli.log import read_log
    from msev_cli.simulate import execute

    # its event at t = 300 s: T = 1 s (302 samples, k_e = 300) halves the nominal's forked
    # predictions of the preset's T = 0.5 s, most of the time
    cfg = compose("plant=jsbsim", "scenario=elevator_loss", "samples=302", "T=1.0",
                  "progress=false", f"cache_dir={cache}", "cases=[adaptive]",
                  "plant.linearization.stride=300")  # fmt: skip
    path, status, error = execute(cfg, tmp_path / "run")
    assert status == "complete", error
    log = read_log(path)
    assert log.attrs["scenario"] == "elevator_loss"
    row = log.data["scenario/events"][0]
    assert list(row[:2]) == [300.0, 300.0] and row[6] == 0.8
    attrs = log.group_attrs["cases/adaptive"]
    assert np.isfinite(attrs["peak_error_after_event"]) and attrs["peak_error_after_event"] > 0
    u = log.case("adaptive")["u"]
    assert np.isfinite(u[:, st.DE]).all()


@pytest.mark.parametrize(
    "event, key, rule",
    [
        ("{t:30.0,b:[0.8]}", "scenario.events[0].b",
         "unknown quantity (plant kind jsbsim has cg_shift, elevator_effectiveness, mass_scale, "
         "thrust_scale)"),
        ("{t:30.0,cg_shift:[0.01]}", "scenario.events[0].cg_shift", "list of 3"),
        ("{t:30.0,mass_scale:0.0}", "scenario.events[0].mass_scale", "> 0"),
        ("{t:30.0,thrust_scale:-1}", "scenario.events[0].thrust_scale", ">= 0"),
    ],
)  # fmt: skip
def test_a_bad_event_is_refused_in_one_line(compose, event, key, rule):
    with pytest.raises(ConfigError) as info:
        compose("plant=jsbsim", f"scenario.events=[{event}]")
    assert info.value.key == key and rule in info.value.rule
    assert "\n" not in str(info.value)


def test_an_elevator_event_on_an_aircraft_whose_aerodynamics_reads_no_elevator_is_refused(
    compose, tmp_path
):
    own = tmp_path / "glider"
    own.mkdir()
    (own / "glider.xml").write_text("<fdm_config><aerodynamics/><propulsion/></fdm_config>")
    plant = ("plant=jsbsim", "plant.aircraft=glider", f"plant.aircraft_dir={tmp_path}",
             "plant.preset=c172x")  # fmt: skip
    assert compose(*plant, "scenario.events=[{t:30.0,mass_scale:0.9}]")  # mass: any aircraft
    for quantity, rule in (("elevator_effectiveness", "read no elevator position"),
                           ("thrust_scale", "has no engine")):  # fmt: skip
        with pytest.raises(ConfigError) as info:
            compose(*plant, f"scenario.events=[{{t:30.0,{quantity}:0.5}}]")
        assert info.value.key == f"scenario.events[0].{quantity}" and rule in info.value.rule
        assert "\n" not in str(info.value)
