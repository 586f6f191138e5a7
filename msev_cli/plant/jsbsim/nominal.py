"""The nominal control of eq. (31) on a JSBSim aircraft, its prediction by forked copies.

At each sample k the model aircraft (trimmed by JSBSim, fuel frozen by default) is at the
nominal state x(kT). A candidate elevator command δE, held over the N samples k … k+N−1, is
flown in a forked copy of the process (:meth:`~msev_cli.plant.jsbsim.fdm.Flight.predict`), which
sends back X and Z at (k+N)T: the deflection is Z − Z_nom. The search over δE is
:func:`msev_cli.nominal.search.cost_search` (the same methods, tolerances and infeasibility rule
as on msev's own aircraft; ``secant`` by default here, since every evaluation is a flight of N
samples). The chosen δE is then flown for one sample by the model itself, and the search goes on
from there.

The prediction is exact: a forked copy carries the whole of JSBSim's state (engine, actuators,
filters, integrator history), and flies the same bits as the model would
(``tests/test_jsbsim.py`` checks the predicted X and Z against an uninterrupted flight).

Results are cached as on the aircraft (:func:`msev_cli.nominal.store.load_or_compute`) under a
key of everything they depend on (:func:`cache_key`).
"""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np

from ... import state as st
from ...failures import domain_reason
from ...nominal.result import check_feasibility, domain_left, finished_result
from ...nominal.search import cost_search, receding_horizon
from ...nominal.store import load_or_compute, plain, search_key
from .fdm import DOMAIN_REASONS, Flight

__all__ = ["cache_key", "load_or_compute_nominal", "model_flight", "run_search"]


def model_flight(section, trajectory, T):
    """The model aircraft of ``section`` trimmed at the trajectory's airspeed and initial
    altitude, at its first waypoint, with its fuel frozen if ``fuel_freeze``."""
    flight = Flight(section, T)
    flight.x_origin = trajectory.x0
    flight.trim(trajectory.airspeed, trajectory.altitude0)
    flight.freeze_fuel(section["fuel_freeze"])
    return flight


def run_search(section, trajectory, T, samples, horizon, cfg, progress=False):
    """Eq. (31) over K samples on the JSBSim model of ``section`` (validated arguments, trusted).

    Returns
    -------
    NominalResult
        As :func:`msev_cli.nominal.search.run_search` returns it; ``u`` holds the commands
        ``[δA, δE, δR]`` (``fcs/*-cmd-norm``), δA = δR = 0 (msev's lateral loop adds its own).
    """
    from ...trajectory.path import z_nom_eval

    K, N = samples, horizon
    flight = model_flight(section, trajectory, T)
    table, mode = trajectory.table(), trajectory.mode
    lo, hi = cfg["bounds"]
    guess = min(max(flight.trim_inputs["elevator"], lo), hi)
    step = [0]

    def deflection(de):
        x, z = flight.predict(de, N)
        return z - z_nom_eval(table, mode, x, (step[0] + N) * T)

    sample_search = cost_search(cfg, deflection)

    def search(k, x, guess, slope):  # the deflection predicts from the flight's own state
        step[0] = k
        return sample_search(guess, slope)

    def advance(k, x, de):
        flight.set_elevator(de)
        code = flight.advance(1)
        return code, (None if code else flight.state())

    code0 = flight.domain_error()
    xs, de, evals, limited, fail_k, code = receding_horizon(
        K, flight.state(), guess, code0, search, advance, progress,
        f"nominal N={N} ({section['aircraft']})",
    )  # fmt: skip
    us = np.zeros((K, st.N_INPUTS))
    us[:, st.DE] = de
    failure = None
    if fail_k >= 0:
        reason = domain_reason(DOMAIN_REASONS, code)
        if code0:
            failure = domain_left(f"the trimmed {section['aircraft']}", "plant.domain", reason)
        else:
            failure = domain_left(f"the nominal {section['aircraft']}", "plant.domain", reason,
                                  fail_k, T, f"{us[fail_k, st.DE]:+.4f}")  # fmt: skip
    return finished_result(xs, us, evals, limited, trajectory, T, N, cfg["method"], (lo, hi),
                           fail_k, bool(code0), failure)  # fmt: skip


def _aircraft_files_hash(section):
    """SHA-256 of the aircraft's directory (every file, by name and content)."""
    from .config import aircraft_file

    folder = aircraft_file(section["aircraft"], section["aircraft_dir"]).parent
    h = hashlib.sha256()
    for path in sorted(p for p in folder.rglob("*") if p.is_file()):
        h.update(path.relative_to(folder).as_posix().encode())
        h.update(path.read_bytes())
    return h.hexdigest()


def plant_identity(section):
    """What of a JSBSim plant a cached result depends on: the validated section, the aircraft's
    files, the jsbsim version and the code of msev's JSBSim modules."""
    from importlib.metadata import version

    from ...cache import code_fingerprint

    here = Path(__file__).resolve().parent
    code = code_fingerprint(sorted(here.glob("*.py")))
    return {"section": plain(section), "files": _aircraft_files_hash(section),
            "jsbsim": version("jsbsim"), "code": code}  # fmt: skip


def cache_key(section, trajectory, T, samples, horizon, nominal):
    """SHA-256 key of the nominal solution on a JSBSim aircraft: :data:`CACHE_FORMAT`, the plant
    (:func:`plant_identity`), the trajectory, T, N, K and the optimiser settings."""
    return search_key(plant_identity(section), trajectory, T, samples, horizon, nominal,
                      kind="jsbsim")  # fmt: skip


def load_or_compute_nominal(section, trajectory, T, samples, horizon, nominal, cache_dir,
                            progress=False):  # fmt: skip
    """The nominal solution from the cache under ``cache_dir`` or computed and stored there, the
    infeasibility rule applied; ``(result, cache_hit, key)``."""
    key = cache_key(section, trajectory, T, samples, horizon, nominal)

    def compute():
        return run_search(section, trajectory, T, samples, horizon, nominal, progress)

    if cache_dir is None:
        result, hit = compute(), False
    else:
        result, hit = load_or_compute(key, compute, cache_dir)
    return check_feasibility(result, nominal["infeasible_run"], nominal["on_infeasible"]), hit, key
