"""JSBSim's aircraft as the plant (plant=jsbsim): each property checked against JSBSim itself.

- the state of eq. (29) against JSBSim's own independent outputs (NED velocities, airspeed and
  aerodynamic angles, Euler angles in degrees, the integral of the ground speed), trimmed and
  disturbed (gusts, aileron and rudder doublets);
- the forked prediction of eq. (31) against an uninterrupted flight: the same bits;
- the Python secant search against the compiled one on msev's own aircraft: the same bits;
- a good citizen: no socket bound and no file written by loading and flying the 737 and the c172x
  (the 737 declares TCP 5137 and UDP 5139; the c172x and the f16 write CSV files);
- a short closed loop with every log group of the report's figures;
- validation without jsbsim, numba or SciPy, and one-line refusals.
"""

from __future__ import annotations

import math
import os
import subprocess
import sys

import numpy as np
import pytest

from msev_cli import state as st
from msev_cli.errors import ConfigError

jsbsim = pytest.importorskip("jsbsim")

FT = 0.3048


@pytest.fixture(scope="module")
def c172x(compose):
    return compose("plant=jsbsim", "samples=40")


def _flight(cfg, aircraft=None):
    from msev_cli.plant.jsbsim.nominal import model_flight
    from msev_cli.trajectory import Trajectory

    return model_flight(cfg["plant"], Trajectory.from_config(cfg["trajectory"]), cfg["T"])


def own_sockets():
    """The (protocol, local address) of every socket this process holds (Linux /proc)."""
    inodes = set()
    for fd in os.listdir("/proc/self/fd"):
        try:
            link = os.readlink(f"/proc/self/fd/{fd}")
        except OSError:
            continue
        if link.startswith("socket:["):
            inodes.add(link[8:-1])
    found = []
    for proto in ("tcp", "udp", "tcp6", "udp6"):
        with open(f"/proc/net/{proto}") as f:
            for line in f.read().splitlines()[1:]:
                fields = line.split()
                if fields[9] in inodes:
                    found.append((proto, fields[1]))
    return found


def _check_state(flight):
    """The state of eq. (29) against JSBSim's own outputs that msev does not read."""
    from msev_cli.plant.jsbsim.fdm import body_to_ned

    fdm, x = flight.fdm, flight.state()
    ned = body_to_ned(x[st.PHI], x[st.THETA], x[st.PSI]) @ x[: st.P]
    for i, name in enumerate(("north", "east", "down")):
        assert ned[i] == pytest.approx(fdm[f"velocities/v-{name}-fps"] * FT, abs=1e-6)
    for angle, index in (("phi", st.PHI), ("theta", st.THETA)):
        assert math.degrees(x[index]) == pytest.approx(fdm[f"attitude/{angle}-deg"], abs=1e-9)
    psi = math.radians(fdm["attitude/psi-deg"])
    assert math.remainder(x[st.PSI] - psi, 2 * math.pi) == pytest.approx(0.0, abs=1e-9)
    assert x[st.Z] == pytest.approx(-fdm["position/h-sl-ft"] * FT, abs=1e-6)
    assert x[st.P] == fdm["velocities/p-rad_sec"] and x[st.R] == fdm["velocities/r-rad_sec"]
    return x


def test_the_state_is_jsbsims_in_eq29_order_and_si_trimmed_and_disturbed(c172x):
    flight = _flight(c172x)
    x0 = _check_state(flight)  # trimmed
    fdm = flight.fdm
    # no wind: the body velocities are the airspeed along the aerodynamic angles
    vt, alpha, beta = fdm["velocities/vt-fps"] * FT, fdm["aero/alpha-rad"], fdm["aero/beta-rad"]
    assert x0[st.U] == pytest.approx(vt * math.cos(alpha) * math.cos(beta), rel=1e-9)
    assert x0[st.W] == pytest.approx(vt * math.sin(alpha) * math.cos(beta), rel=1e-9)
    assert x0[st.X] == 0.0 and x0[st.Y] == 0.0
    # disturbed: gusts (body axes) and aileron/rudder doublets on top of the inner loops
    gust = np.array([1.5, -2.0, 0.8])
    flight.set_gust(gust)
    north = east = 0.0
    for k in range(40):
        if k == 10:
            flight.section["lateral"]["enabled"] = False
            flight.fdm["msev/enabled"] = 0.0
            fdm["fcs/aileron-cmd-norm"], fdm["fcs/rudder-cmd-norm"] = 0.3, -0.3
        if k == 14:
            fdm["fcs/aileron-cmd-norm"], fdm["fcs/rudder-cmd-norm"] = -0.3, 0.3
        for _ in range(flight.steps):
            fdm.run()
            north += fdm["velocities/v-north-fps"] * FT / 120.0
            east += fdm["velocities/v-east-fps"] * FT / 120.0
        x = _check_state(flight)
    assert abs(math.degrees(x[st.PHI])) > 5.0 and abs(x[st.V]) > 0.1  # really disturbed
    assert x[st.X] == pytest.approx(north, abs=0.5) and x[st.Y] == pytest.approx(east, abs=0.5)
    # the gust enters JSBSim as the air mass's velocity, in NED: body air velocity = x - gust
    from msev_cli.plant.jsbsim.fdm import body_to_ned

    flight.set_gust(gust)
    x = flight.state()
    ned = np.array([fdm[f"atmosphere/gust-{n}-fps"] * FT for n in ("north", "east", "down")])
    assert ned == pytest.approx(body_to_ned(x[st.PHI], x[st.THETA], x[st.PSI]) @ gust, abs=1e-9)
    fdm.run()
    x = flight.state()
    gust_body = body_to_ned(x[st.PHI], x[st.THETA], x[st.PSI]).T @ ned
    aero = np.array([fdm["velocities/u-aero-fps"], fdm["velocities/v-aero-fps"],
                     fdm["velocities/w-aero-fps"]]) * FT  # fmt: skip
    assert aero == pytest.approx(x[:3] - gust_body, abs=1e-6)


def test_a_forked_prediction_is_the_uninterrupted_flight_bit_for_bit(c172x):
    flight = _flight(c172x)
    flight.advance(6)
    de = flight.trim_inputs["elevator"] - 0.05
    predicted = flight.predict(de, 4)
    again = flight.predict(de, 4)
    flight.set_elevator(de)
    flight.advance(4)
    x = flight.state()
    assert predicted == again
    assert predicted == (x[st.X], x[st.Z])  # exact: every bit
    other = flight.predict(de + 0.05, 4)
    assert abs(other[1] - predicted[1]) > 0.1  # and the command does act


def test_the_python_secant_is_the_compiled_one_on_msevs_aircraft():
    from msev_cli.nominal.search import secant_search_cost
    from msev_cli.plant import load
    from msev_cli.plant.aircraft.nominal_kernels import deflection, secant_search, snap_to_bound
    from msev_cli.trajectory import load as load_trajectory

    aircraft, traj = load("aerosonde"), load_trajectory("paper")
    x0, trim = traj.initial_trim(aircraft)
    table, mode = traj.table(), traj.mode
    for t0, guess, slope in ((0.0, float(trim.u[st.DE]), np.nan), (0.0, -0.1, 40.0)):
        args = (t0, x0, aircraft.params, 0.5, 20, 4, table, mode)
        compiled = secant_search(guess, slope, -0.25, 0.25, 1e-5, 200, 1e-3, *args)
        python = secant_search_cost(
            lambda de, a=args: deflection(de, *a), guess, slope, -0.25, 0.25, 1e-5, 200,
            lambda de, f, a=args: snap_to_bound(de, f, -0.25, 0.25, 1e-3, *a),
        )  # fmt: skip
        assert python[:3] == compiled[:3] and python[4] == compiled[4]


def test_loading_and_flying_opens_no_port_and_writes_no_file(compose, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    root = jsbsim.get_default_root_dir()
    before_root = set(os.listdir(root))
    before = own_sockets()
    for aircraft in ("737", "c172x"):
        flight = _flight(compose("plant=jsbsim", f"plant.aircraft={aircraft}", "samples=20"))
        flight.advance(10)
        assert own_sockets() == before, aircraft
        del flight
    assert os.listdir(tmp_path) == []
    assert set(os.listdir(root)) == before_root


@pytest.mark.slow
def test_a_short_closed_loop_logs_every_group_of_the_figures(c172x, tmp_path, monkeypatch, h5):
    from msev_cli import simulate
    from msev_cli.plant.jsbsim import loop as jsbsim_loop

    cfg = {**c172x, "cache_dir": str(tmp_path / "cache"), "disturbance": {"kind": "paper",
           "frequency_unit": "rad/m", "gain": 1.0, "axes": ["u", "v", "w"]}}  # fmt: skip
    cfg["plant"] = {**cfg["plant"], "linearization": {"stride": 30}}
    seen = []
    apply = jsbsim_loop.JSBSimLoopPlant.apply

    def watched(self, k, du):
        if k == 5:
            seen.append(own_sockets())
        return apply(self, k, du)

    monkeypatch.setattr(jsbsim_loop.JSBSimLoopPlant, "apply", watched)
    monkeypatch.chdir(tmp_path)
    path, status, error = simulate.execute(cfg, tmp_path / "run")
    assert status == "complete", error
    assert seen == [[]] * 3  # no socket while the cases fly
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cache", "run"]
    for key in ("nominal/x", "nominal/u", "nominal/z_desired", "nominal/deflection",
                "linearization/time_constant", "prior/theta", "disturbance/gust",
                "cases/adaptive/time_constant", "cases/adaptive/theta"):  # fmt: skip
        assert np.asarray(h5(path, key)).size, key
    assert np.isfinite(h5(path, "cases/adaptive/tracking_error")).all()
    nominal_x = h5(path, "nominal/x")
    assert np.nanmax(np.abs(h5(path, "nominal/deflection"))) < 1.0  # eq. (31) tracks
    assert nominal_x[-1, st.X] > 40 * 0.5 * 40  # flew north at about 45 m/s


def test_a_trim_failure_is_one_line_naming_the_aircraft_and_the_condition(compose):
    from msev_cli.plant.jsbsim.fdm import TrimError

    cfg = compose("plant=jsbsim", "plant.aircraft=737", "samples=20")
    cfg["trajectory"] = {**cfg["trajectory"], "airspeed": 30.0}
    with pytest.raises(TrimError) as info:
        _flight(cfg)
    message = str(info.value)
    assert "\n" not in message and "737" in message and "30 m/s" in message


def test_an_unknown_aircraft_is_refused_listing_the_shipped_presets(compose):
    with pytest.raises(ConfigError) as info:
        compose("plant=jsbsim", "plant.aircraft=wright_brothers")
    assert info.value.key == "plant.aircraft"
    assert "c172x, f16, 737" in str(info.value) and "\n" not in str(info.value)
    # an aircraft of one's own: a directory NAME/NAME.xml, borrowing a preset
    own = compose("plant=jsbsim", "plant.aircraft=c172r", f"plant.aircraft_dir={jsbsim.get_default_root_dir()}/aircraft", "plant.preset=c172x")  # fmt: skip
    assert own["plant"]["aircraft"] == "c172r" and own["trajectory"]["name"] == "c172x"


def test_a_validated_config_validates_to_itself_and_takes_the_presets_guard(compose):
    # msev tune validates every trial's config again: a validated JSBSim config must survive it
    from msev_cli.schema import validate

    guards = {}
    for aircraft in ("c172x", "f16", "737"):
        cfg = compose("plant=jsbsim", f"plant.aircraft={aircraft}")
        assert validate(cfg) == cfg
        guards[aircraft] = cfg["max_error"]
    # the divergence guard is each preset's (the jets' open loops drift by 1.5-2.3 km)
    assert guards == {"c172x": 1000.0, "f16": 5000.0, "737": 3500.0}
    assert compose("plant=jsbsim", "plant.aircraft=f16", "max_error=700")["max_error"] == 700.0


def test_validation_loads_neither_jsbsim_numba_nor_scipy():
    code = ("import sys\nfrom msev_cli.cli import compose_config\n"
            "from msev_cli.schema import validate\n"
            "for a in ('c172x', 'f16', '737'):\n"
            "    validate(compose_config(['plant=jsbsim', f'plant.aircraft={a}']))\n"
            "print(sorted({m.split('.')[0] for m in sys.modules} & {'jsbsim', 'numba', 'scipy'}))")  # fmt: skip
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                         cwd=os.path.dirname(os.path.dirname(__file__)))  # fmt: skip
    assert out.stdout.strip() == "[]"
