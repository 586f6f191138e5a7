"""The model error on JSBSim (msev_cli.plant.jsbsim.reference): the truth's Markov parameters,
linearised in the loop, against an impulse response flown by JSBSim itself; the fixed case's
prior near them; an elevator_effectiveness event scaling them."""

from __future__ import annotations

import pickle

import numpy as np
import pytest

from msev_cli import state as st

jsbsim = pytest.importorskip("jsbsim")

COMMON = ("plant=jsbsim", "samples=64", "plant.linearization.stride=60", "progress=false",
          "cases=[fixed]")  # fmt: skip


@pytest.fixture(scope="module")
def fixed_case(compose, cache):
    """The fixed case of a 64-sample c172x run (linearised at samples 0 and 60)."""
    from msev_cli.simulate import run

    return run(compose(*COMMON, f"cache_dir={cache}")).case_results[0]


def _truth_markov(compose, cache, *overrides, samples=61):
    """The truth's Markov parameters of the loop plant flying the nominal commands (Δu = 0) for
    ``samples`` samples."""
    from msev_cli.model_error import MARKOV_SAMPLES
    from msev_cli.plant.jsbsim.loop import build

    plant = build(compose(*COMMON, f"cache_dir={cache}", *overrides))
    plant.start(samples, lambda purpose: np.random.default_rng(0))
    for k in range(samples):
        plant.apply(k, 0.0)
    markov = plant.true_markov(samples, MARKOV_SAMPLES)
    plant.finish_run([])
    return markov


def test_the_fixed_cases_model_error_is_finite_and_well_below_one(fixed_case):
    error = np.asarray(fixed_case.arrays["model_error"])
    assert fixed_case.status == "complete" and np.all(np.isfinite(error))
    # the prior's B/A near the truth's, with its sign and units: far from 1 (ĥ = 0 or −h: 1, 2)
    assert 0.05 <= error.min() and error.max() <= 0.9


def test_the_truths_markov_parameters_match_jsbsims_impulse_response(compose, cache):
    """The first point's (sample 0) against the Z difference of the truth flown in forked copies
    with an elevator pulse of ±ε over the first sample, along the nominal commands."""
    from msev_cli.model_error import MARKOV_SAMPLES as M
    from msev_cli.plant.jsbsim.fork import fork_finish, fork_start
    from msev_cli.plant.jsbsim.loop import build
    from msev_cli.plant.jsbsim.reference import TruthLinearizations

    config = compose(*COMMON, f"cache_dir={cache}")
    plant = build(config)
    flight, de = plant._truth(), plant.nominal.u[: M + 1, st.DE]
    points = TruthLinearizations([0])
    points.start(0, flight, float(de[0]))
    h = points.markov(1, plant.T, M)[0]

    def flown(pulse):
        def work():
            z = []
            for k in range(M + 1):
                flight.set_elevator(float(de[k]) + (pulse if k == 0 else 0.0))
                assert flight.advance(1) == 0
                z.append(flight.state()[st.Z])
            return pickle.dumps(np.array(z))

        return pickle.loads(fork_finish(fork_start(work)))

    eps = 0.005
    impulse = (flown(eps) - flown(-eps))[:M] / (2.0 * eps)
    assert np.linalg.norm(h - impulse) / np.linalg.norm(impulse) < 0.1
    assert np.sign(h[M - 1]) == np.sign(impulse[M - 1]) == 1.0  # down elevator: Z grows (descends)


def test_an_elevator_effectiveness_event_scales_the_truths_response(compose, cache):
    """Halved at sample 59: the truth linearised at sample 60 (the next point) against the calm
    truth's there, the elevator's aerodynamics (its b) halved."""
    calm = _truth_markov(compose, cache)
    event = _truth_markov(compose, cache, "scenario.events=[{t:29.5,elevator_effectiveness:0.5}]")
    assert np.array_equal(calm[:60], event[:60])  # the points before it: the calm truth's
    ratio = event[60] / calm[60]
    assert ratio[0] == pytest.approx(0.5, rel=0.05)  # h(1): b halved (measured 0.49)
    # the later ones a little less (measured 0.40 at j = 20): A is not quite the calm one's
    assert np.all((ratio > 0.35) & (ratio < 0.55))


def test_a_model_free_case_starts_no_linearisation_of_the_truth(compose, cache, monkeypatch):
    # the truth is linearised only for a case whose model is measured against it: the PID's
    # flight forks no copy, the fixed case's one per point (samples 0 and 60)
    from msev_cli.plant.jsbsim.fdm import Flight
    from msev_cli.simulate import run

    started = []
    original = Flight.linearize_start

    def counted(self, de=None):
        if de is not None:  # the truth's (the model's for Fig. 14, when not cached, give none)
            started.append(de)
        return original(self, de)

    monkeypatch.setattr(Flight, "linearize_start", counted)
    cfg = compose(*COMMON[:-1], "cases=[pid,fixed]", f"cache_dir={cache}")
    pid, fixed = run(cfg).case_results
    assert pid.status == fixed.status == "complete"
    assert "model_error" not in pid.arrays and np.isfinite(fixed.arrays["model_error"]).all()
    assert len(started) == 2
