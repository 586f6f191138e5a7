"""The paper's claims, measured over held-out seeds against thresholds written down beforehand.

``python -m msev_cli.claims`` (``make check-claims``) runs the default experiment with every
controller's tuned weights on the held-out seeds :data:`HELD_OUT` (tuning uses seeds 0–4), and
the non-minimum-phase test plant ``plant=armax_nmp``, and checks:

1. **Adaptive against fixed, both tuned** (§4 of the paper, Figs. 9–12): the adaptive RMS tracking
   error is below the fixed one in at least :data:`MOST` of the seeds, and on average lower by at
   least :data:`MARGIN` (relative). **At matched effort** (issue 21 §8), the same on the
   evaluation cost J (``evaluation``: J = E{e²} + ρ_u E{Δu²} + ρ_r E{(Δu(k) − Δu(k−1))²}, which
   prices the correction, so that a law cannot buy tracking with effort): the paired differences
   J_fixed − J_adaptive over the seeds have their whole bootstrap 95 % CI
   (:func:`msev_cli.report.paired.bootstrap_ci`) above 0, adaptive wins in at least :data:`MOST` of
   the seeds, and its mean J is lower by at least :data:`MARGIN`; a failed seed is a loss.
2. Both are below the open loop's in every seed.
3. **Time constants** (Fig. 14): the ARMAX time constant follows the linearised one: the median
   over samples (after the first :data:`msev_cli.metrics.BURN_IN` of the run) of
   |ln(τ_ARMAX / τ_lin)| is below ln 2 (within a factor of 2).
4. **Turbulence** (Figs. 15–17): with ``disturbance=paper`` every adaptive case completes, and its
   mean RMS error is at most :data:`TURBULENCE_FACTOR` times the mean without turbulence.
5. **Cost** (the introduction: MSEV is LQG's analogue "at a much lower computational cost"): the
   LQG/MSEV ratio of a law's compiled step (the estimator of eq. (12), the model, the gain and
   the predictor: :func:`law_costs`, replayed on the adaptive cases' recorded outputs and
   inputs of the first seed) is at least :data:`COST_RATIO` for the LQG a self-tuner normally
   runs, one Riccati step a sample (``controller.lqg.riccati=iterate``); the ratio for the DARE
   solved whenever the model changes (``full``) is reported beside it. (Both laws are compiled:
   their wall time per step in the Python loop, ``step_seconds``, is mostly Python's calls.)
6. **"Some performance loss"** against LQG, measured two ways. *Both tuned, at matched effort*:
   MSEV's loss, the relative excess of the adaptive case's J over the ``lqg`` case's, seed by
   seed, is positive with its whole 95 % confidence interval (Student t over the seeds) above 0,
   and its mean is below :data:`LOSS_LIMIT` ("some", not "much"). *With the same weights*, as the
   paper means it (both laws minimising the stage cost (2b) with the adaptive case's W, S, U: MSEV
   one step ahead, LQG over an infinite horizon): the same test on the RMS tracking error, the
   ``lqg`` case flying the adaptive case's weights.
7. **Non-minimum phase** (the introduction: GMV self-tuners need a stable inverse), on
   ``plant=armax_nmp`` over the same seeds: MV diverges in every seed, and so does GMV with
   λ = :data:`NMP_SMALL_LAMBDA` (below the known-parameter stability limit λ = 0.0265 of this
   plant); MSEV with W = diag(1, 0.1) (not HᵀH), U = 0.1 completes in every seed with a bounded
   input (RMS input over the second half of the run at most :data:`NMP_INPUT_RMS`, in units of
   the innovation's standard deviation); LQG with the same weights completes in every seed. GMV
   with the prototype's λ = 0.1, which is above that limit, is reported as measured.
8. **Adaptive beats fixed after the plant changes** (issue 22 §7), on each shipped scenario
   (:data:`SCENARIOS`: a change of the true aircraft halfway through the run, conf/scenario/),
   against the paper's fixed-parameter MSEV (``fixed``) and against the best fixed-gain law of the
   comparison (``pid``): the evaluation cost J over the samples from the first event on is lower
   for the adaptive case in at least :data:`MOST` of the seeds, lower on average by at least
   :data:`MARGIN`, and the paired differences' bootstrap 95 % CI lies above 0 (a failed seed is
   a loss). Written down before the measurement. **On JSBSim** (``--aircraft c172x,f16``;
   :func:`aircraft_results`): the same claim with the same thresholds, on each named JSBSim
   aircraft (``plant=jsbsim``) flying its matched-effort preset (``controller=jsbsim_<aircraft>``,
   tuned as docs/tuning.md says), written down before those presets were tuned.

Everything goes through :func:`msev_cli.simulate.run` with plain configurations; nothing here
touches Hydra beyond composing the configuration.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

MOST = 0.8
#: The thresholds below were written down before the measurement (docs/model.md).
MARGIN = 0.10
TC_LOG_RATIO = float(np.log(2.0))
TURBULENCE_FACTOR = 2.0
COST_RATIO = 2.0
LOSS_LIMIT = 0.5
NMP_SMALL_LAMBDA = 0.01
NMP_INPUT_RMS = 10.0
HELD_OUT = range(100, 110)
#: The shipped scenarios of the claim "adaptive beats fixed after the plant changes".
SCENARIOS = ("payload_drop", "elevator_loss", "cg_shift")

#: The experiment on the non-minimum-phase plant: Example A with the reference prototype's weights.
NMP = ["plant=armax_nmp", "controller.du_max=null", "controller.W=[1,0.1]", "controller.S=0",
       "controller.U=0.1", "controller.case_overrides={}"]  # fmt: skip

__all__ = ["aircraft_results", "check", "law_costs", "measure"]


def measure(seeds, overrides=(), progress=False):
    """Every case's results per seed: ``{case: {"rms": array, "cost": array, "status": list,
    "agreement": array, "step_seconds": array, "rms_input_late": array}}`` (the cases are those
    the runs logged; ``cost`` is the evaluation cost J, ``cost_after`` J from the first event of
    the scenario on, inf for a failed case)."""
    from .cli.compose import compose_config
    from .schema import validate
    from .simulate import run

    out = {}
    for seed in seeds:
        cfg = validate(compose_config([*overrides, f"seed={seed}", "progress=false"]))
        for case in run(cfg, progress=progress).case_results:
            row = out.setdefault(case.name, {k: [] for k in
                                             ("rms", "cost", "cost_after", "status", "agreement",
                                              "step_seconds", "rms_input_late")})  # fmt: skip
            row["rms"].append(case.metrics["rms_tracking_error"])
            complete = case.status == "complete"
            row["cost"].append(case.metrics["evaluation_cost"] if complete else np.inf)
            row["cost_after"].append(_cost_after(cfg, case) if complete else np.inf)
            row["status"].append(case.status)
            row["agreement"].append(case.metrics.get("time_constant_agreement", np.nan))
            row["step_seconds"].append(case.step_seconds)
            u = case.arrays["u_dev"]
            row["rms_input_late"].append(float(np.sqrt(np.mean(u[len(u) // 2 :] ** 2))))
    return {name: {k: (v if k == "status" else np.array(v, dtype=float)) for k, v in row.items()}
            for name, row in out.items()}  # fmt: skip


def _cost_after(cfg, case):
    """J of ``case`` over the samples from the first event of the run's scenario on (the whole
    run without events)."""
    from .metrics import case_metrics
    from .plant.scenario import event_sample

    events = (cfg.get("scenario") or {}).get("events") or []
    k = min((event_sample(e["t"], cfg["T"]) for e in events), default=0)
    e, du = (np.asarray(case.arrays[name], dtype=float)[k:] for name in ("tracking_error", "du"))
    return float(case_metrics(e, du, evaluation=cfg["evaluation"])["evaluation_cost"])


def law_costs(seed, overrides=("cases=[adaptive,lqg]",), repeat=5):
    """Seconds per step of the compiled step of the adaptive MSEV law and of LQG, ``full`` and
    ``iterate``: each law replayed (:func:`msev_cli.controllers.kernels.replay`) on the outputs
    and inputs its case recorded in a run of ``seed``, the best of ``repeat`` replays from the
    case's initial state. Returns ``{"adaptive": s, "lqg full": s, "lqg iterate": s}``."""
    import time

    from . import controllers
    from .cli.compose import compose_config
    from .controllers import kernels
    from .plant import kind_module
    from .schema import validate
    from .simulate import run

    cfg = validate(compose_config([*overrides, f"seed={seed}", "progress=false"]))
    recorded = run(cfg)
    plant = kind_module(cfg["plant"]["kind"]).build(cfg)  # prepared once: the same prior
    out = {}
    for label, name, riccati in (("adaptive", "adaptive", None), ("lqg full", "lqg", "full"),
                                 ("lqg iterate", "lqg", "iterate")):  # fmt: skip
        config = cfg if riccati is None else {
            **cfg, "controller": {**cfg["controller"], "lqg": {"riccati": riccati}}}  # fmt: skip
        arrays = recorded.case(name).arrays
        y, u = np.ascontiguousarray(arrays["y"]), np.ascontiguousarray(arrays["u_dev"])
        best = float("inf")
        for _ in range(repeat + 1):  # the first compiles or loads the kernel
            law = controllers.make_controller(
                name, config, plant.prior(cfg["model"]["order"], True)
            )
            start = time.perf_counter()
            kernels.replay(law.compiled_args(), y, u)
            best = min(best, (time.perf_counter() - start) / y.size)
        out[label] = best
    return out


def _paired_below(law, other):
    """``law`` below ``other`` seed by seed (a failed seed, inf, is a loss): the share of seeds
    where it is, the relative reduction of the mean over the seeds where both completed, and the
    bootstrap 95 % CI of the paired differences ``other − law`` there."""
    from .report.paired import bootstrap_ci

    both = np.isfinite(law) & np.isfinite(other)
    wins = float(np.mean(law < other))
    gain = float(1 - np.mean(law[both]) / np.mean(other[both])) if both.any() else np.nan
    return wins, gain, bootstrap_ci(other[both] - law[both]), int(np.sum(~both))


def _loss(law, reference):
    """MSEV's relative loss ``law/reference − 1`` seed by seed: mean and Student-t CI half-width."""
    from .report.sweep_aggregation import ci95

    paired = law / reference - 1.0
    return float(np.mean(paired)), ci95(paired)


def _changed(scenarios):
    """The claim "adaptive beats fixed after the plant changes", per scenario and fixed law."""
    for scenario, found in scenarios.items():
        ja = found["adaptive"]["cost_after"]
        for other in ("fixed", "pid"):
            jo = found[other]["cost_after"]
            wins, gain, (low, high), failed = _paired_below(ja, jo)
            finite = np.isfinite(ja) & np.isfinite(jo)
            yield (f"adaptive < {other} after {scenario}",
                   bool(wins >= MOST and gain >= MARGIN and low > 0.0),
                   f"J after the event lower in {wins:.0%} of seeds (need {MOST:.0%}); mean J "
                   f"{np.mean(ja[finite]):.3g} vs {np.mean(jo[finite]):.3g} m², {gain:.0%} lower "
                   f"(need {MARGIN:.0%}); J_{other} − J_adaptive bootstrap 95 % CI "
                   f"[{low:.3g}, {high:.3g}] (need above 0); {failed} seed(s) with a failure")  # fmt: skip


def _claims(calm, gusty, nmp, nmp_prototype, costs, same):
    a, f, o = (calm[c]["rms"] for c in ("adaptive", "fixed", "open_loop"))
    frac, gain = float(np.mean(a < f)), float(1 - np.mean(a) / np.mean(f))
    yield ("adaptive < fixed, both tuned", frac >= MOST and gain >= MARGIN,
           f"in {frac:.0%} of seeds (need {MOST:.0%}); mean {np.mean(a):.3g} vs {np.mean(f):.3g} m, "
           f"{gain:.0%} lower (need {MARGIN:.0%})")  # fmt: skip
    ja, jf = calm["adaptive"]["cost"], calm["fixed"]["cost"]
    wins, gain, (low, high), failed_pairs = _paired_below(ja, jf)
    yield ("adaptive < fixed at matched effort (J)",
           wins >= MOST and gain >= MARGIN and low > 0.0,
           f"J lower in {wins:.0%} of seeds (need {MOST:.0%}); mean J {np.mean(ja[np.isfinite(ja)]):.3g}"
           f" vs {np.mean(jf[np.isfinite(jf)]):.3g} m², {gain:.0%} lower (need {MARGIN:.0%}); "
           f"J_fixed − J_adaptive {np.mean(jf - ja) if not failed_pairs else np.nan:.3g} m², "
           f"bootstrap 95 % CI [{low:.3g}, {high:.3g}] (need above 0); "
           f"{failed_pairs} seed(s) with a failure")  # fmt: skip
    both = bool(np.all(a < o) and np.all(f < o))
    yield "both < open loop", both, f"open loop mean {np.nanmean(o):.1f} m, in every seed: {both}"
    med = float(np.nanmedian(calm["adaptive"]["agreement"]))
    yield (
        "time constants agree",
        med < TC_LOG_RATIO,
        f"median |ln(tau_ARMAX/tau_lin)| = {med:.3f} (need < ln 2 = {TC_LOG_RATIO:.3f})",
    )
    ga = gusty["adaptive"]["rms"]
    bounded = all(s == "complete" for s in gusty["adaptive"]["status"])
    factor = float(np.mean(ga) / np.mean(a))
    yield ("bounded in turbulence", bounded and factor <= TURBULENCE_FACTOR,
           f"all complete: {bounded}; mean {np.mean(ga):.3g} m = {factor:.2f}x calm "
           f"(need <= {TURBULENCE_FACTOR})")  # fmt: skip
    iterate, full = (costs[f"lqg {mode}"] / costs["adaptive"] for mode in ("iterate", "full"))
    yield ("MSEV is cheaper than LQG", iterate >= COST_RATIO,
           f"LQG/MSEV compiled law step {iterate:.1f}x with one Riccati step a sample (need >= "
           f"{COST_RATIO:g}), {full:.1f}x with the DARE solved whenever the model changes; MSEV "
           f"{costs['adaptive'] * 1e6:.2f} us, LQG {costs['lqg iterate'] * 1e6:.2f} us and "
           f"{costs['lqg full'] * 1e6:.2f} us")  # fmt: skip
    for name, law, lq, unit, what in (
        ("some performance loss against LQG, both tuned (J)", ja, calm["lqg"]["cost"], "m²",
         "J"),
        ("some performance loss against LQG, same weights", same["adaptive"]["rms"],
         same["lqg"]["rms"], "m", "RMS e"),
    ):  # fmt: skip
        loss, half = _loss(law, lq)
        failed = sum(s != "complete" for s in (calm if what == "J" else same)["lqg"]["status"])
        yield (name, bool(loss - half > 0.0 and loss < LOSS_LIMIT),
               f"MSEV mean {what} {np.mean(law):.3g} {unit} against LQG {np.mean(lq):.3g} {unit}: "
               f"MSEV's loss {loss:+.1%} ± {half:.1%} (95 % CI over the seeds; need the whole CI "
               f"above 0 and the loss below {LOSS_LIMIT:.0%}); LQG lower in "
               f"{np.mean(lq < law):.0%} of the seeds, failed in {failed}")  # fmt: skip

    def failed(row):
        return sum(s != "complete" for s in row["status"])

    n = len(nmp["mv"]["status"])
    yield ("NMP: MV diverges", failed(nmp["mv"]) == n, f"failed in {failed(nmp['mv'])}/{n} seeds")
    yield (f"NMP: GMV with lambda = {NMP_SMALL_LAMBDA} diverges", failed(nmp["gmv"]) == n,
           f"failed in {failed(nmp['gmv'])}/{n} seeds")  # fmt: skip
    late = nmp["adaptive"]["rms_input_late"]
    ok = failed(nmp["adaptive"]) == 0 and bool(np.all(late <= NMP_INPUT_RMS))
    yield ("NMP: MSEV (W not H'H) completes with a bounded input", ok,
           f"failed in {failed(nmp['adaptive'])}/{n} seeds; RMS input over the second half "
           f"at most {np.nanmax(late):.3g} (need <= {NMP_INPUT_RMS:g})")  # fmt: skip
    yield (
        "NMP: LQG completes",
        failed(nmp["lqg"]) == 0,
        f"failed in {failed(nmp['lqg'])}/{n} seeds",
    )
    proto = failed(nmp_prototype["gmv"])
    yield (
        "NMP: GMV with the prototype's lambda = 0.1 diverges",
        proto == n,
        f"failed in {proto}/{n} seeds (lambda = 0.1 is above this plant's limit 0.0265)",
    )


def results(seeds=HELD_OUT, progress=False):
    """Measure every claim: a list of ``(name, holds, text)``."""
    calm = measure(seeds, ["cases=[adaptive,fixed,open_loop,lqg]"], progress)
    same = measure(seeds, ["cases=[adaptive,lqg]", same_weights()], progress)
    gusty = measure(seeds, ["disturbance=paper", "cases=[adaptive]"], progress)
    nmp = measure(seeds, [*NMP, f"controller.gmv.lam={NMP_SMALL_LAMBDA}",
                          "cases=[mv,gmv,adaptive,lqg]"], progress)  # fmt: skip
    prototype = measure(seeds, [*NMP, "controller.gmv.lam=0.1", "cases=[gmv]"], progress)
    scenarios = {s: measure(seeds, [f"scenario={s}", "cases=[adaptive,fixed,pid]"], progress)
                 for s in SCENARIOS}  # fmt: skip
    return [*_claims(calm, gusty, nmp, prototype, law_costs(seeds[0]), same),
            *_changed(scenarios)]  # fmt: skip


def aircraft_overrides(aircraft):
    """The overrides of a JSBSim ``aircraft`` flying its matched-effort preset."""
    return ["plant=jsbsim", f"plant.aircraft={aircraft}", f"controller=jsbsim_{aircraft}"]


def aircraft_results(aircraft, seeds=HELD_OUT, progress=False):
    """Claim 8, "adaptive beats fixed after the plant changes", on each JSBSim aircraft of
    ``aircraft``: a list of ``(name, holds, text)``, the names ending with the aircraft."""
    out = []
    for name in aircraft:
        scenarios = {s: measure(seeds, [*aircraft_overrides(name), f"scenario={s}",
                                        "cases=[adaptive,fixed,pid]"], progress)
                     for s in SCENARIOS}  # fmt: skip
        out += [(f"{claim} on {name}", ok, text) for claim, ok, text in _changed(scenarios)]
    return out


def same_weights(overrides=()):
    """The override that gives the ``lqg`` case the adaptive case's weights W, S, U (its
    ``controller.case_overrides.lqg`` entry replaced), for the default experiment with
    ``overrides``."""
    from .cli.compose import compose_config
    from .controllers import settings
    from .schema import validate

    ctrl = settings("adaptive", validate(compose_config(list(overrides))))
    W, S = (",".join(repr(float(v)) for v in ctrl[k]) for k in ("W", "S"))
    return f"controller.case_overrides.lqg={{W:[{W}],S:[{S}],U:{float(ctrl['U'])!r}}}"


def check(seeds=HELD_OUT, progress=False, stream=sys.stdout, aircraft=()):
    """Measure the claims, print one line each; return True when all hold. With JSBSim
    ``aircraft``, only claim 8 on each of them (:func:`aircraft_results`)."""
    found = aircraft_results(aircraft, seeds, progress) if aircraft else results(seeds, progress)
    for name, ok, text in found:
        print(f"{'PASS' if ok else 'FAIL'}  {name}: {text}", file=stream)
    return all(ok for _, ok, _ in found)


def main(argv=None):
    parser = argparse.ArgumentParser(
        prog="python -m msev_cli.claims",
        description="Measure the paper's claims over held-out seeds (100, 101, ...).",
    )
    parser.add_argument("--seeds", type=int, default=10, help="number of seeds (default 10)")
    parser.add_argument(
        "--aircraft", default="", metavar="NAME[,NAME...]",
        help="JSBSim aircraft (c172x,f16): only the claim 'adaptive beats fixed after the plant "
        "changes', on each, with its preset controller=jsbsim_NAME (about 10 min an aircraft)",
    )  # fmt: skip
    opts = parser.parse_args(argv)
    if opts.seeds < 2:
        parser.error(f"--seeds {opts.seeds}: must be at least 2 (paired statistics)")
    seeds = range(HELD_OUT.start, HELD_OUT.start + opts.seeds)
    aircraft = tuple(a for a in opts.aircraft.split(",") if a)
    from .cli.compose import group_options

    for name in aircraft:
        if f"jsbsim_{name}" not in group_options("controller"):
            parser.error(f"--aircraft {name}: no matched-effort preset conf/controller/"
                         f"jsbsim_{name}.yaml (msev tune ... --preset jsbsim_{name}, docs/tuning.md)")  # fmt: skip
    return 0 if check(seeds, progress=sys.stderr.isatty(), aircraft=aircraft) else 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
