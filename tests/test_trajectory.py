"""Tests of msev_cli.trajectory: waypoints to Z_nom, validation, the shipped profiles."""

import numpy as np
import pytest
from scipy.interpolate import CubicHermiteSpline, PchipInterpolator

from msev_cli import trajectory as tr
from msev_cli.errors import ConfigError
from msev_cli.trajectory import path


def section(**over):
    base = {
        "name": "t",
        "kind": "waypoints",
        "along": "x",
        "waypoints": [[0.0, 100.0], [500.0, 100.0], [1500.0, 150.0], [3000.0, 150.0]],
        "airspeed": 25.0,
        "altitude0": 100.0,
        "samples": 100,
    }
    base.update(over)
    return base


def build(**over):
    """A trajectory from :func:`section`, validated first (``from_config`` trusts its section)."""
    return tr.Trajectory.from_config(tr.validate(section(**over)))


def max_slope(traj):
    """Steepest |dh/dX| of the path (dimensionless), from SciPy's Hermite spline through the
    waypoints with the trajectory's slopes."""
    xs = np.linspace(traj.x_points[0], traj.x_points[-1], 20001)
    slopes = path.pchip_slopes(traj.x_points, traj.altitude_points)
    h = CubicHermiteSpline(traj.x_points, traj.altitude_points, slopes)(xs)
    return float(np.max(np.abs(np.gradient(h, xs))))


def test_z_is_minus_altitude_at_waypoints_and_held_outside():
    t = build()
    assert np.allclose(t.z_nom([0.0, 500.0, 1500.0, 3000.0]), [-100, -100, -150, -150])
    assert t.z_nom(-50.0) == -100.0
    assert t.z_nom(1e6) == -150.0
    assert isinstance(t.z_nom(10.0), float)
    assert t.z_nom(np.zeros((2, 3))).shape == (2, 3)


def test_interior_slopes_match_scipy_pchip():
    x = np.array([0.0, 1.0, 2.5, 4.0, 4.5, 7.0])
    y = np.array([0.0, 1.0, 1.5, 0.5, 0.7, 3.0])
    m = path.pchip_slopes(x, y)
    ref = PchipInterpolator(x, y).derivative()(x)
    assert np.allclose(m[1:-1], ref[1:-1], rtol=1e-12, atol=1e-12)
    assert m[0] == 0.0 and m[-1] == 0.0


def test_compiled_evaluation_matches_scipy_hermite():
    t = build()
    tab = t.table()
    ref = CubicHermiteSpline(tab[0], tab[1], tab[2])
    s = np.linspace(0.0, 3000.0, 777)
    assert np.allclose(t.z_nom(s), ref(s), rtol=0, atol=1e-10)
    # the scalar kernel used inside the objective of eq. (31)
    assert path.z_nom_eval(tab, path.ALONG_X, 1000.0, 123.0) == pytest.approx(
        ref(1000.0), abs=1e-10
    )


def test_profile_is_c1_monotone_on_ramps_and_level_ended():
    t = build()
    s = np.linspace(-100.0, 3100.0, 32001)
    z = t.z_nom(s)
    dz = np.diff(z) / np.diff(s)
    # no overshoot: stays between the extreme waypoints, monotone on the climb
    assert z.max() <= -100.0 + 1e-9 and z.min() >= -150.0 - 1e-9
    ramp = (s[:-1] > 500) & (s[1:] < 1500)
    assert np.all(dz[ramp] <= 1e-12)
    # C1: no jump in the slope anywhere (the step is tiny, the slopes are ~0.05)
    assert np.max(np.abs(np.diff(dz))) < 1e-3
    # an S-ramp between level segments peaks at 1.5x the mean slope
    assert max_slope(t) == pytest.approx(1.5 * 50.0 / 1000.0, rel=1e-3)


def test_along_time_runs_the_path_at_the_airspeed():
    tx = build()
    tt = build(along="time")
    times = np.linspace(0.0, 120.0, 50)
    assert np.allclose(tt.z_nom(times), tx.z_nom(0.0 + 25.0 * times), atol=1e-9)
    tab = tt.table()
    assert path.z_nom_eval(tab, tt.mode, 0.0, 40.0) == pytest.approx(tx.z_nom(1000.0), abs=1e-9)


def test_z_nom_state_picks_x_or_t():
    tx = build()
    tt = build(along="time")
    states = np.zeros((3, 12))
    states[:, 9] = [0.0, 1000.0, 2000.0]
    times = np.array([0.0, 20.0, 40.0])
    assert np.allclose(tx.z_nom_state(states, times), tx.z_nom([0.0, 1000.0, 2000.0]))
    assert np.allclose(tt.z_nom_state(states, times), tx.z_nom([0.0, 500.0, 1000.0]))


class _Trim:
    def __init__(self):
        self.x = np.arange(12, dtype=float)
        self.u = np.zeros(3)
        self.throttle = 0.5


class _FakeAircraft:
    def __init__(self):
        self.calls = []

    def trim(self, airspeed, altitude, gamma=0.0):
        self.calls.append((airspeed, altitude, gamma))
        return _Trim()


def test_initial_state_is_trimmed_level_flight_at_the_first_waypoint():
    t = build(waypoints=[[200.0, 80.0], [900.0, 90.0]], altitude0=80.0)
    ac = _FakeAircraft()
    x, trim = t.initial_trim(ac)
    assert ac.calls == [(25.0, 80.0, 0.0)] and isinstance(trim, _Trim)
    assert x[9] == 200.0 and x[10] == 0.0 and x[11] == -80.0
    assert np.array_equal(x[:9], np.arange(9.0))


@pytest.mark.parametrize(
    ("over", "key", "fragment"),
    [
        ({"kind": "spline"}, "trajectory.kind", "waypoints"),
        ({"along": "y"}, "trajectory.along", "one of"),
        ({"waypoints": [[0.0, 100.0]]}, "trajectory.waypoints", "at least two"),
        ({"waypoints": [[0.0, 100.0], [0.0, 120.0]]}, "trajectory.waypoints", "increasing"),
        ({"waypoints": [[0.0, 100.0], [10.0, float("nan")]]}, "trajectory.waypoints", "finite"),
        ({"waypoints": [[0.0, 100.0, 1.0], [10.0, 1.0]]}, "trajectory.waypoints", "pairs"),
        ({"waypoints": "0,100"}, "trajectory.waypoints", "pairs"),
        ({"airspeed": 0.0}, "trajectory.airspeed", "> 0"),
        ({"airspeed": "fast"}, "trajectory.airspeed", "finite"),
        ({"samples": 0}, "trajectory.samples", ">= 1"),
        ({"samples": True}, "trajectory.samples", "integer"),
        ({"name": ""}, "trajectory.name", "non-empty"),
        ({"colour": "red"}, "trajectory.colour", "unknown"),
    ],
)
def test_validation_errors(over, key, fragment):
    with pytest.raises(ConfigError) as err:
        tr.validate(section(**over))
    assert err.value.key == key
    assert fragment in err.value.rule


def test_missing_key_is_named():
    bad = section()
    del bad["airspeed"]
    with pytest.raises(ConfigError) as err:
        tr.validate(bad)
    assert err.value.key == "trajectory.airspeed"


def test_along_defaults_to_x():
    bad = section()
    del bad["along"]
    assert tr.validate(bad)["along"] == "x"


def test_load_validates_the_shipped_config_with_overrides():
    t = tr.load("short", along="time")
    assert t.along == "time" and t.config == tr.validate(tr.load_config("short", along="time"))
    assert t.config["airspeed"] == 25.0 and isinstance(t.config["samples"], int)
    with pytest.raises(ConfigError) as err:
        tr.load("short", airspeed=-1.0)
    assert err.value.key == "trajectory.airspeed"
    with pytest.raises(ConfigError, match="available: .*paper.*short"):
        tr.load("no_such_profile")


def test_paper_profile_has_the_regimes_of_fig3():
    t = tr.load("paper")
    assert t.name == "paper" and t.samples == 1200 and t.airspeed == 25.0
    # about 10 minutes at T = 0.5 s, and the path covers the distance flown plus margin
    assert 1100 <= t.samples <= 1300
    assert t.x_points[-1] - t.x_points[0] >= 1.02 * t.airspeed * t.samples * 0.5
    # level, climb, level, descent, level: the sign pattern of the slope between waypoints
    dh = np.sign(np.diff(t.altitude_points))
    assert list(dh) == [0, 1, 0, -1, 0]
    assert t.altitude0 == t.altitude_points[0]
    assert max_slope(t) < 0.2  # steepest flight-path angle below about 11 degrees


def test_paper_profile_steepest_climb_trims_within_the_throttle_range(aerosonde):
    t = tr.load("paper")
    climb = aerosonde.trim(
        t.airspeed, float(t.altitude_points.max()), gamma=float(np.arctan(max_slope(t)))
    )
    assert 0.0 < climb.throttle < 0.9  # margin below the autothrottle's limit of 1
    assert abs(climb.u[1]) < 0.25


def test_short_profile_for_tests():
    t = tr.load("short")
    assert t.name == "short" and 100 <= t.samples <= 200
    assert t.x_points[-1] - t.x_points[0] >= 1.02 * t.airspeed * t.samples * 0.5
    assert t.altitude_points.max() > t.altitude_points.min()
