"""Re-tune the MSEV weights W, S, U on the Aerosonde by simulation, as the paper did (§4).

Runs the default experiment (adaptive and fixed cases) over a grid of weights and seeds and prints
a pandas table of the mean RMS tracking error, sorted. The defaults of ``controller=aerosonde``
come from this sweep (results in docs/model.md). Usage::

    .venv/bin/python bench/tune_weights.py [--seeds 4] [--jobs 2]
"""

from __future__ import annotations

import argparse
import itertools
from multiprocessing import Pool

import pandas as pd

GRID = {"U": [1.0, 3.0, 10.0, 30.0, 100.0, 1000.0], "W": [0.01, 0.1], "S": [0.0, 0.02]}


def one(job):
    from msev_cli.cli.compose import compose_config
    from msev_cli.schema import validate
    from msev_cli.simulate import run

    (U, W, S), seed = job
    overrides = [f"controller.U={U}", f"controller.W={W}", f"controller.S={S}", f"seed={seed}"]
    cfg = validate(compose_config([*overrides, "cases=[adaptive,fixed]", "progress=false"]))
    rows = []
    for case in run(cfg).case_results:
        rms = case.metrics["rms_tracking_error"] if case.status == "complete" else float("inf")
        rows.append({"U": U, "W": W, "S": S, "seed": seed, "case": case.name, "rms": rms})
    return rows


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=4)
    parser.add_argument("--jobs", type=int, default=2)
    opts = parser.parse_args()
    one(((10.0, 0.01, 0.02), 0))  # warm the nominal cache before the pool starts
    jobs = list(itertools.product(itertools.product(*GRID.values()), range(opts.seeds)))
    with Pool(opts.jobs) as pool:
        rows = [r for rs in pool.map(one, jobs) for r in rs]
    table = pd.DataFrame(rows).pivot_table(
        index=["U", "W", "S"], columns="case", values="rms", aggfunc="mean"
    )
    table["ratio"] = table["adaptive"] / table["fixed"]
    print(table.sort_values("adaptive").to_string(float_format=lambda v: f"{v:.2f}"))


if __name__ == "__main__":
    main()
