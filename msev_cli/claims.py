"""The paper's claims (§4 of the paper, issue 5 §9), measured over many seeds.

``python -m msev_cli.claims`` (``make check-claims``) runs the default experiment for
``--seeds`` seeds without and with the paper's turbulence and checks:

1. the adaptive RMS tracking error is below the fixed one in at least :data:`MOST` of the seeds,
   and on average by at least :data:`MARGIN` (relative);
2. both are below the open loop's in every seed;
3. the ARMAX time constant follows the linearised one: the median over samples (after the first
   :data:`msev_cli.metrics.BURN_IN` of the run) of |ln(τ_ARMAX / τ_lin)| is below ln 2 (within a factor of 2);
4. with ``disturbance=paper`` every adaptive case completes, and its mean RMS error is at most
   :data:`TURBULENCE_FACTOR` times the mean without turbulence.

Everything goes through :func:`msev_cli.simulate.run` with plain configurations; nothing here
touches Hydra beyond composing the configuration.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

MOST = 0.8
MARGIN = 0.10
TC_LOG_RATIO = float(np.log(2.0))
TURBULENCE_FACTOR = 2.0
__all__ = ["check", "measure"]


def measure(seeds, overrides=(), progress=False):
    """RMS tracking errors of every case of the runs, per seed, and the adaptive case's
    time-constant agreement, as a dict of arrays (the cases are those the runs logged)."""
    from .cli.compose import compose_config
    from .schema import validate
    from .simulate import run

    rms = {}
    agreement = []
    status = {}
    for seed in seeds:
        cfg = validate(compose_config([*overrides, f"seed={seed}", "progress=false"]))
        result = run(cfg, progress=progress)
        for case in result.cases:
            rms.setdefault(case.name, []).append(case.metrics["rms_tracking_error"])
            status.setdefault(case.name, []).append(case.status)
            if case.name == "adaptive":
                agreement.append(case.metrics.get("time_constant_agreement", np.nan))
    out = {k: np.array(v) for k, v in rms.items()}
    out["agreement"] = np.array(agreement)
    out["status"] = status
    return out


def check(seeds=range(10), progress=False, stream=sys.stdout):
    """Measure and check the four claims; print a report and return True when all hold."""
    calm = measure(seeds, progress=progress)
    gusty = measure(seeds, ["disturbance=paper", "cases=[adaptive]"], progress=progress)
    a, f, o = calm["adaptive"], calm["fixed"], calm["open_loop"]
    results = []
    frac = float(np.mean(a < f))
    gain = float(1 - np.mean(a) / np.mean(f))
    results.append(
        (
            "adaptive < fixed",
            frac >= MOST and gain >= MARGIN,
            f"in {frac:.0%} of seeds (need {MOST:.0%}); mean {np.mean(a):.2f} vs "
            f"{np.mean(f):.2f} m, {gain:.0%} lower (need {MARGIN:.0%})",
        )
    )
    both = bool(np.all(a < o) and np.all(f < o))
    results.append(
        ("both < open loop", both, f"open loop mean {np.nanmean(o):.1f} m, in every seed: {both}")
    )
    med = float(np.nanmedian(calm["agreement"]))
    results.append(
        (
            "time constants agree",
            med < TC_LOG_RATIO,
            f"median |ln(tau_ARMAX/tau_lin)| = {med:.3f} (need < ln 2 = {TC_LOG_RATIO:.3f}); "
            f"seeds: {np.round(calm['agreement'], 3).tolist()}",
        )
    )
    ga = gusty["adaptive"]
    bounded = all(s == "complete" for s in gusty["status"]["adaptive"])
    factor = float(np.mean(ga) / np.mean(a))
    results.append(
        (
            "bounded in turbulence",
            bounded and factor <= TURBULENCE_FACTOR,
            f"all complete: {bounded}; mean {np.mean(ga):.2f} m = {factor:.2f}x calm "
            f"(need <= {TURBULENCE_FACTOR})",
        )
    )
    for name, ok, text in results:
        print(f"{'PASS' if ok else 'FAIL'}  {name}: {text}", file=stream)
    return all(ok for _, ok, _ in results)


def main(argv=None):
    parser = argparse.ArgumentParser(
        prog="python -m msev_cli.claims", description="Measure the paper's claims over seeds."
    )
    parser.add_argument("--seeds", type=int, default=10, help="number of seeds (default 10)")
    opts = parser.parse_args(argv)
    return 0 if check(range(opts.seeds), progress=sys.stderr.isatty()) else 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
