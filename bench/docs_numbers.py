"""Write the tables of results in the README and docs/ from fresh runs (issue 23 §9).

``make docs-numbers`` (``.venv/bin/python bench/docs_numbers.py``) runs the experiments that the
docs quote, with the current code, and rewrites in place what stands between the marker comments

    <!-- numbers:NAME -->
    ...
    <!-- /numbers -->

of each block of :data:`BLOCKS` (a table, or the numbers of a sentence); nothing outside the
markers changes. ``--check`` writes nothing and exits 1 when a block differs from what the fresh
runs give (a timing aside: the claims' cost of a law's step, which no two runs share); ``NAME ...``
limits the command to those blocks. Every block is a pure function of what
its runs logged: the runs write their logs (Monte Carlo mode, ``log=light``; each seed's log is
bitwise that of ``msev run seed=S``) into a temporary directory (``--keep DIR`` keeps them), the
block's table is made from those logs by the report's own comparison table
(:func:`msev_cli.report.comparison.comparison_table`: the mean over the seeds whose case
completed, the 95 % CI, the failures), and :func:`render` turns it into Markdown. The claims'
block is :func:`msev_cli.claims.results`, what ``make check-claims`` prints; the nominal
control's, the measures of :func:`msev_cli.plant.aircraft.nominal.compute_nominal`'s result.

The blocks:

- ``default-run`` (README.md): the default experiment, seeds 0–9, every case's mean RMS tracking
  error;
- ``paper-weights`` (docs/model.md): ``controller=paper``, seed 0;
- ``grid-weights`` (docs/model.md): ``controller=aerosonde_grid``, adaptive against fixed, seeds
  0–9;
- ``claims`` (docs/model.md): the paper's claims on the held-out seeds 100–109;
- ``compare`` (docs/model.md): every controller, tuned, on the held-out seeds of
  ``conf/experiment/compare.yaml`` (100–119);
- ``scenarios`` (docs/model.md): every controller, tuned, on the held-out seeds after each shipped
  plant change (``make compare SCENARIO=<scenario>``): J, the recovery time and the peak error;
- ``compare-c172x``, ``compare-f16`` (docs/tuning.md): the same on those JSBSim aircraft,
  each with its matched-effort preset ``controller=jsbsim_<aircraft>`` (``make compare
  PLANT=jsbsim AIRCRAFT=<aircraft>``; 9 min an aircraft on 2 cores);
- ``claims-jsbsim`` (docs/model.md): the claim "adaptive beats fixed after the plant changes"
  on the c172x and the f16, seeds 100–109 (``make check-claims PLANT=jsbsim
  AIRCRAFT=c172x,f16``; 20 min);
- ``tuning`` (docs/tuning.md): every controller untuned (``controller=aerosonde_grid``) and tuned
  (the default preset) on the training seeds 0–4;
- ``nominal-horizons`` (docs/nominal.md): the nominal control of eq. (31) for N = 1, 2, 4, 20.

All of them took 12 min on the 2-core machine under a load average of 11, the claims 5 min of
it; the README's block about 10 s with a warm cache.

Usage::

    .venv/bin/python bench/docs_numbers.py [NAME ...] [--check] [--jobs 2] [--keep DIR [--reuse]]
"""

from __future__ import annotations

import argparse
import json
import math
import re
import shutil
import sys
import tempfile
import textwrap
from dataclasses import dataclass
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
MARKER = re.compile(r"<!-- numbers:(?P<name>[a-z0-9-]+) -->(?P<body>.*?)<!-- /numbers -->", re.S)

#: The horizons N of docs/nominal.md's table of the nominal control.
HORIZONS = (1, 2, 4, 20)
#: The training seeds of ``msev tune`` (its default ``--seeds 0-4``).
TRAINING = range(0, 5)
#: What each case of the default run does (the README's table).
CASE_TEXT = {
    "adaptive": "MSEV on the ARMAX model identified online",
    "fixed": "MSEV on the prior model, frozen",
    "open_loop": "nominal control only",
}
#: The JSBSim aircraft of the comparison and of the scenario claim on JSBSim (docs/tuning.md).
JSBSIM_AIRCRAFT = ("c172x", "f16")
#: The cases that ``msev tune`` tuned (docs/tuning.md), in the order of its table.
TUNED = ("adaptive", "fixed", "lqg", "lqg_fixed", "gmv", "gmv_fixed", "mv", "pid")
#: Each claim of :func:`msev_cli.claims.results` by its name there: its wording in the docs and
#: its threshold (written down before the measurement; msev_cli/claims.py).
CLAIMS = {
    "adaptive < fixed, both tuned": ("adaptive below fixed, both tuned",
                                     "in ≥ 80 % of seeds, ≥ 10 % lower on average"),
    "adaptive < fixed at matched effort (J)": (
        "adaptive below fixed at matched effort: the evaluation cost J",
        "J lower in ≥ 80 % of seeds, ≥ 10 % lower on average, the paired ΔJ's bootstrap 95 % CI "
        "above 0; a failure is a loss"),
    "both < open loop": ("both below open loop", "every seed"),
    "time constants agree": ("ARMAX τ follows the linearised τ",
                             "median of \\|ln(τ_ARMAX/τ_lin)\\| after the first 10 % below ln 2"),
    "bounded in turbulence": ("bounded in turbulence (`disturbance=paper`)",
                              "every adaptive case completes; mean RMS ≤ 2× calm"),
    "MSEV is cheaper than LQG": ("MSEV is cheaper than LQG",
                                 "LQG/MSEV compiled law step ≥ 2, LQG with one Riccati step a sample"),
    "some performance loss against LQG, both tuned (J)": (
        "\"some performance loss\" against LQG, both tuned, at matched effort (J)",
        "MSEV's loss of J over LQG's, seed by seed, with its whole 95 % CI above 0, and below "
        "50 %"),
    "some performance loss against LQG, same weights": (
        "\"some performance loss\" against LQG with the same weights (the adaptive case's W, S, U)",
        "MSEV's loss of RMS e over LQG's, seed by seed, with its whole 95 % CI above 0, and "
        "below 50 %"),
    "NMP: MV diverges": ("NMP: MV diverges", "every seed"),
    "NMP: GMV with lambda = 0.01 diverges": ("NMP: GMV with λ = 0.01 diverges", "every seed"),
    "NMP: MSEV (W not H'H) completes with a bounded input": (
        "NMP: MSEV with W = diag(1, 0.1) (not HᵀH), U = 0.1 completes with a bounded input",
        "every seed; RMS input over the second half ≤ 10 σ_e"),
    "NMP: LQG completes": ("NMP: LQG completes", "every seed"),
    "NMP: GMV with the prototype's lambda = 0.1 diverges": (
        "NMP: GMV with the prototype's λ = 0.1 diverges", "every seed"),
}  # fmt: skip
for _scenario in ("payload_drop", "elevator_loss", "cg_shift"):  # msev_cli.claims.SCENARIOS
    for _other in ("fixed", "pid"):
        for _on in ("", *JSBSIM_AIRCRAFT):
            CLAIMS[f"adaptive < {_other} after {_scenario}{f' on {_on}' if _on else ''}"] = (
                f"adaptive below `{_other}` after the plant changes: `scenario={_scenario}`"
                f"{f' on the {_on}' if _on else ''}",
                "J from the event on lower in ≥ 80 % of seeds, ≥ 10 % lower on average, the "
                "paired ΔJ's bootstrap 95 % CI above 0; a failure is a loss",
            )


@dataclass(frozen=True)
class Block:
    """A block of numbers in a file of the docs: ``runs`` are the experiments it needs, each
    ``(overrides, seeds)``; :func:`render` makes its text from what they logged. ``--check``
    compares all of the text but what ``volatile`` matches."""

    name: str
    file: str
    runs: tuple = ()
    #: What ``--check`` does not compare (a regular expression): a timing, which no two runs share.
    volatile: str | None = None


def compare_experiment():
    """``(cases, seeds)`` of ``conf/experiment/compare.yaml``: the cases and the seeds that
    ``make compare`` sweeps (``seed: range(a,b)``)."""
    spec = yaml.safe_load((ROOT / "conf" / "experiment" / "compare.yaml").read_text())
    a, b = map(int, re.fullmatch(r"range\((\d+),\s*(\d+)\)", spec["hydra"]["sweeper"]["params"]
                                 ["seed"]).groups())  # fmt: skip
    return list(spec["cases"]), range(a, b)


def _blocks():
    from msev_cli.claims import HELD_OUT, SCENARIOS, aircraft_overrides

    cases, seeds = compare_experiment()
    every = f"cases=[{','.join(TUNED)}]"
    return {b.name: b for b in (
        Block("default-run", "README.md", (((), range(0, 10)),)),
        Block("paper-weights", "docs/model.md", ((("controller=paper",), range(0, 1)),)),
        Block("grid-weights", "docs/model.md",
              ((("controller=aerosonde_grid", "cases=[adaptive,fixed]"), range(0, 10)),)),
        Block("claims", "docs/model.md", (((), HELD_OUT),),
              volatile=r"(?<=LQG/MSEV compiled law step )[^|]*"),
        Block("compare", "docs/model.md", (((f"cases=[{','.join(cases)}]",), seeds),)),
        Block("scenarios", "docs/model.md",
              tuple(((f"scenario={sc}", f"cases=[{','.join(cases)}]"), seeds) for sc in SCENARIOS)),
        *(Block(f"compare-{a}", "docs/tuning.md",
                (((*aircraft_overrides(a), f"cases=[{','.join(cases)}]"), seeds),))
          for a in JSBSIM_AIRCRAFT),
        Block("claims-jsbsim", "docs/model.md", ((JSBSIM_AIRCRAFT, HELD_OUT),)),
        Block("tuning", "docs/tuning.md",
              ((("controller=aerosonde_grid", "controller.du_max=0.025", every), TRAINING),
               ((every,), TRAINING))),
        Block("nominal-horizons", "docs/nominal.md", (((), HORIZONS),)),
    )}  # fmt: skip


BLOCKS = _blocks()


# --------------------------------------------------------------------------------------------
# the runs


def run_logs(overrides, seeds, out_dir, jobs=-1, reuse=False):
    """Run ``seeds`` (a range) of the experiment of ``overrides`` in Monte Carlo mode into
    ``out_dir``; return their logs, read back (:class:`msev_cli.log.RunLog`, seed order).
    ``reuse``: keep the seeds that already have a complete log of the same configuration there
    (``resume=true``)."""
    from msev_cli.api import compose
    from msev_cli.log import LOG_NAME, read_log
    from msev_cli.montecarlo import run_seeds, seed_dir

    base = [*overrides, "log=light", "progress=false", *(["resume=true"] if reuse else [])]
    config = compose([*base, f"seed={seeds.start}", f"montecarlo.seeds={len(seeds)}"])
    run_seeds(config, out_dir, overrides=base, jobs=jobs)
    return [read_log(seed_dir(out_dir, s) / LOG_NAME) for s in seeds]


def measure(block, work_dir, jobs=-1, reuse=False):
    """What ``block`` needs: the claims' results, the nominal control's measures, or one
    comparison table (numeric, indexed by case) per experiment of ``block.runs``. The results
    are kept in ``work_dir``; ``reuse`` takes them from there where they are (a claims.json, the
    seeds' logs)."""
    work_dir = Path(work_dir)
    if block.name in ("claims", "claims-jsbsim"):
        from msev_cli.claims import aircraft_results, results

        stored = work_dir / f"{block.name}.json"
        if reuse and stored.is_file():
            return [tuple(item) for item in json.loads(stored.read_text())]
        what, seeds = block.runs[0]
        found = aircraft_results(what, seeds) if block.name == "claims-jsbsim" else results(seeds)
        work_dir.mkdir(parents=True, exist_ok=True)
        stored.write_text(json.dumps([[n, bool(h), t] for n, h, t in found]))
        return found
    if block.name == "nominal-horizons":
        return nominal_measures(block.runs[0][1])
    from msev_cli.report.comparison import comparison_table

    tables = []
    for i, (overrides, seeds) in enumerate(block.runs):
        logs = run_logs(overrides, seeds, work_dir / f"{block.name}-{i}", jobs, reuse)
        table = comparison_table(logs)[0]
        table.attrs["seeds"] = sorted(int(log.config["seed"]) for log in logs)
        table.attrs["samples"] = int(logs[0].time.size) if logs else 0
        tables.append(table)
    return tables


def nominal_measures(horizons):
    """The §5 measures of the nominal control of eq. (31) on the default trajectory (``paper``,
    K = 1200, T = 0.5 s) and plant with the default optimiser, computed as bench/bench_nominal.py
    and tests/test_nominal.py compute it, for each horizon: a DataFrame indexed by N."""
    import numpy as np

    from msev_cli import trajectory
    from msev_cli.plant import load
    from msev_cli.plant.aircraft.nominal import compute_nominal

    aircraft, traj = load("aerosonde"), trajectory.load("paper")
    rows = []
    for n in horizons:
        result = compute_nominal(aircraft, traj, 0.5, traj.samples, n)
        de = result.delta_e[np.isfinite(result.delta_e)]
        rows.append({"N": n, **result.summary(), "max_step": float(np.max(np.abs(np.diff(de))))})
    return pd_frame(rows, "N")


def pd_frame(rows, index):
    import pandas as pd

    return pd.DataFrame(rows).set_index(index)


# --------------------------------------------------------------------------------------------
# the Markdown: pure functions of what the runs logged


def seed_range(seeds) -> str:
    """``0–9`` for consecutive seeds, else the list."""
    seeds = sorted(seeds)
    if len(seeds) > 1 and seeds == list(range(seeds[0], seeds[-1] + 1)):
        return f"{seeds[0]}–{seeds[-1]}"
    return ", ".join(map(str, seeds))


def metres(value) -> str:
    """A length as the docs write it: two decimals below 100 m, one above."""
    return f"{value:.2f}" if abs(value) < 100 else f"{value:.1f}"


def _failed(table, case) -> str:
    failed = int(table.loc[case, "failed"])
    return f" ({failed} of {int(table.loc[case, 'seeds'])} seeds failed)" if failed else ""


def _cell(text) -> str:
    """Text for a Markdown table cell: ``|`` escaped."""
    return re.sub(r"(?<!\\)\|", r"\\|", str(text))


def _block(table, note) -> str:
    """A block's text: the table, then its note wrapped at 100 columns (never inside `code`)."""
    glued = re.sub(r"`[^`]*`", lambda m: m[0].replace(" ", "\0"), note)
    wrapped = textwrap.fill(glued, 100, break_on_hyphens=False, break_long_words=False)
    return f"\n{table}\n\n{wrapped.replace(chr(0), ' ')}\n"


def markdown_table(header, rows) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(_cell(c) for c in row) + " |" for row in rows]
    return "\n".join(lines)


def _rms(table, case) -> float:
    return float(table.loc[case, "rms_tracking_error.mean"])


def render_default_run(tables) -> str:
    (table,) = tables
    seeds = seed_range(table.attrs["seeds"])
    rows = [(f"`{case}`", CASE_TEXT.get(case, ""), f"{metres(_rms(table, case))} m{_failed(table, case)}")
            for case in table.index]  # fmt: skip
    head = ("case", "what it does", f"RMS tracking error, seeds {seeds}")
    note = (f"The mean over the seeds {seeds} of `msev run seed=S`; `make docs-numbers` writes "
            "this table from fresh runs.")  # fmt: skip
    return _block(markdown_table(head, rows), note)


def render_paper_weights(tables) -> str:
    (table,) = tables
    names = {"adaptive": "adaptive", "fixed": "fixed", "open_loop": "open loop"}
    parts = [
        f"{metres(_rms(table, c))} m ({names.get(c, c)}){_failed(table, c)}" for c in table.index
    ]
    text = ", ".join(parts[:-1]) + f" and {parts[-1]}" if len(parts) > 1 else parts[0]
    return f"{text} for seed {seed_range(table.attrs['seeds'])}"


def render_grid_weights(tables) -> str:
    (table,) = tables
    a, f = _rms(table, "adaptive"), _rms(table, "fixed")
    clips = float(table.loc["fixed", "du_clips.mean"])
    than = f"{100 * (1 - a / f):.0f} % below" if a <= f else f"{100 * (a / f - 1):.0f} % above"
    return (f"the adaptive case's RMS tracking error is {than} the fixed case's ({metres(a)} "
            f"against {metres(f)} m, the mean over seeds {seed_range(table.attrs['seeds'])}"
            f"{_failed(table, 'adaptive')}{_failed(table, 'fixed')}; the fixed case's Δu clipped "
            f"on {clips:.0f} of its {table.attrs['samples']} steps on average)")  # fmt: skip


def _claim_text(text) -> str:
    """A claim's measurement as ``make check-claims`` prints it, for the docs: the thresholds
    (``(need ...)``, the column beside it) left out, the symbols as the docs write them."""
    text = re.sub(r"\s*\(need [^)]*\)|; need [^)]*", "", text)
    text = text.replace(": True", ": yes").replace(": False", ": no")
    text = re.sub(r"(\d)x\b", "\\1×", text)
    for a, b in ((" us", " µs"), ("tau_", "τ_"), ("lambda", "λ"), ("%", " %"), ("  ", " ")):
        text = text.replace(a, b)
    return text


def render_claims(found) -> str:
    from msev_cli.claims import HELD_OUT

    rows = []
    for name, holds, text in found:
        claim, threshold = CLAIMS[name]  # a claim that msev_cli/claims.py renamed stops here
        rows.append((claim, threshold, _claim_text(text), "yes" if holds else "**no**"))
    seeds = seed_range(HELD_OUT)
    head = ("claim", "threshold", f"measured (seeds {seeds})", "holds")
    aircraft = sorted({name.rsplit(" on ", 1)[1] for name, _, _ in found if " on " in name})
    command = (f"`make check-claims PLANT=jsbsim AIRCRAFT={','.join(aircraft)}` (`python -m "
               f"msev_cli.claims --aircraft {','.join(aircraft)}`)" if aircraft else
               "`make check-claims` (`python -m msev_cli.claims`)")  # fmt: skip
    note = (
        f"{command} on the seeds {seeds}; `make docs-numbers` writes this table from its results."
    )
    return _block(markdown_table(head, rows), note)


def _pm(mean, ci, digits=2) -> str:
    return f"{mean:.{digits}f} ± {ci:.{digits}f}"


def render_compare(tables, aircraft=None) -> str:
    """The comparison table on the Aerosonde, or on the JSBSim ``aircraft`` (its correction in
    units of the normalised elevator command)."""
    from msev_cli.report.sweep_aggregation import (
        _pm as mean_ci_text,
    )  # the report's, no noise digits

    (table,) = tables
    rows = []
    for case in table.sort_values("evaluation_cost.mean", kind="stable").index:
        mean, ci = _rms(table, case), float(table.loc[case, "rms_tracking_error.ci95"])
        rms = metres(mean) if mean >= 100 else _pm(mean, ci)
        cost, cost_ci = (float(table.loc[case, f"evaluation_cost.{k}"]) for k in ("mean", "ci95"))
        clip = float(table.loc[case, "du_clip_pct.mean"])
        du = 1e3 * float(table.loc[case, "rms_correction.mean"])
        rows.append((f"`{case}`", mean_ci_text(cost, cost_ci), rms, significant(du, 2) if du else "0",
                     f"{clip:.0f} %", str(int(table.loc[case, "failed"]))))  # fmt: skip
    seeds = seed_range(table.attrs["seeds"])
    du_unit = "mrad" if aircraft is None else "10⁻³"
    head = ("case", "J [m²], mean ± 95 % CI", "RMS tracking error [m]", f"RMS Δu [{du_unit}]",
            "steps with Δu limited", "failed")  # fmt: skip
    where, make, folder = ("", "`make compare`", "runs/compare/none") if aircraft is None else (
        f" of the {aircraft}, its preset `controller=jsbsim_{aircraft}`,",
        f"`make compare PLANT=jsbsim AIRCRAFT={aircraft}`", f"runs/compare/jsbsim-{aircraft}/none")  # fmt: skip
    note = (f"Every controller with its tuned weights{where} on the held-out seeds {seeds} in "
            f"calm air ({make} runs the same jobs and writes this table, with more columns, as "
            f"`{folder}/report/tables/comparison.md`); `make docs-numbers` writes it from fresh "
            "runs, sorted by J.")  # fmt: skip
    return _block(markdown_table(head, rows), note)


def render_scenarios(tables) -> str:
    """Per shipped scenario, every case sorted by J: J, RMS e, recovery time and peak error (the
    comparison table's means; the recovery time is inf where a seed never recovered)."""
    from msev_cli.claims import SCENARIOS
    from msev_cli.report.sweep_aggregation import _pm as mean_ci_text

    def number(value, text):
        return "—" if math.isnan(value) else "∞" if math.isinf(value) else text(value)

    rows = []
    for scenario, table in zip(SCENARIOS, tables, strict=True):
        for case in table.sort_values("evaluation_cost.mean", kind="stable").index:
            cost, cost_ci = (
                float(table.loc[case, f"evaluation_cost.{k}"]) for k in ("mean", "ci95")
            )
            rec, peak = (float(table.loc[case, f"{k}.mean"])
                         for k in ("recovery_time", "peak_error_after_event"))  # fmt: skip
            rows.append((f"`{scenario}`", f"`{case}`",
                         number(cost, lambda v, ci=cost_ci: mean_ci_text(v, ci)),
                         number(_rms(table, case), metres), number(rec, lambda v: f"{v:.0f}"),
                         number(peak, metres), str(int(table.loc[case, "failed"]))))  # fmt: skip
    seeds = seed_range(tables[0].attrs["seeds"])
    head = ("scenario", "case", "J [m²], mean ± 95 % CI", "RMS e [m]", "recovery time [s]",
            "peak \\|e\\| after the event [m]", "failed")  # fmt: skip
    note = (f"Every controller with its tuned weights on the held-out seeds {seeds}, in calm air, "
            "the plant changed at t = 300 s (`make compare SCENARIO=<scenario>` runs the same "
            "jobs); the means over the seeds that completed of J and RMS e over the whole run, "
            "of the recovery time (∞: at least one seed did not recover within the run) and of "
            "the peak error; —: no seed completed. `make docs-numbers` writes this table from "
            "fresh runs, each scenario's rows sorted by J.")  # fmt: skip
    return _block(markdown_table(head, rows), note)


def render_tuning(tables) -> str:
    untuned, tuned = tables
    rows = []
    for case in TUNED:
        a, b = (float(t.loc[case, "evaluation_cost.mean"]) for t in (untuned, tuned))
        rows.append((case, f"{significant(a, 4)}{_failed(untuned, case)}",
                     f"{significant(b, 4)}{_failed(tuned, case)}",
                     f"{100 * (b / a - 1):+.1f} %".replace("-", "−"),
                     significant(_rms(tuned, case), 4),
                     significant(1e3 * float(tuned.loc[case, "rms_correction.mean"]), 3),
                     f"{float(tuned.loc[case, 'du_clip_pct.mean']):.1f}"))  # fmt: skip
    seeds = seed_range(tuned.attrs["seeds"])
    head = ("case", "untuned J [m²]", "tuned J [m²]", "change", "tuned RMS e [m]",
            "tuned RMS Δu [mrad]", "tuned Δu limited [%]")  # fmt: skip
    note = (f"The means over the training seeds {seeds} of fresh runs: untuned is "
            "`controller=aerosonde_grid` (the MSEV weights of the earlier grid sweep, the other "
            "laws' defaults of `conf/controller/laws/default.yaml`) with the one bound 0.025 rad; "
            "tuned is the shipped preset with the current code, not the tuner's own trial. "
            "`make docs-numbers` writes this table.")  # fmt: skip
    return _block(markdown_table(head, rows), note)


def significant(value, digits=3) -> str:
    """``value`` to ``digits`` significant digits, trailing zeros kept (``0.750``, ``1.00``);
    ``0`` for zero."""
    if value == 0:
        return "0"
    return f"{value:#.{digits}g}".rstrip(".")


def render_nominal_horizons(table) -> str:
    rows = []
    for n, r in table.iterrows():
        rows.append((str(n), f"{significant(r['rms_deflection'])} m",
                     f"{significant(r['max_deflection'])} m",
                     f"{significant(r['total_variation'])} rad",
                     f"{significant(r['max_step'], 2)} rad",
                     "0" if r["fraction_at_bound"] == 0 else f"{r['fraction_at_bound']:.2f}"))  # fmt: skip
    head = ("N", "RMS deflection", "max \\|deflection\\|", "total variation of δE",
            "largest δE change per sample", "fraction of samples on a bound")  # fmt: skip
    note = ("The nominal control on the default trajectory with the default optimiser for each N; "
            "`make docs-numbers` writes this table.")  # fmt: skip
    return _block(markdown_table(head, rows), note)


RENDER = {
    "default-run": render_default_run,
    "paper-weights": render_paper_weights,
    "grid-weights": render_grid_weights,
    "claims": render_claims,
    "compare": render_compare,
    **{f"compare-{a}": (lambda tables, a=a: render_compare(tables, a)) for a in JSBSIM_AIRCRAFT},
    "claims-jsbsim": render_claims,
    "scenarios": render_scenarios,
    "tuning": render_tuning,
    "nominal-horizons": render_nominal_horizons,
}


def render(name, measured) -> str:
    """The text of block ``name`` from what :func:`measure` returned for it."""
    return RENDER[name](measured)


# --------------------------------------------------------------------------------------------
# the files


def blocks_in(text) -> dict:
    """Name -> the text between its markers, for every block of ``text``; a name twice raises
    ValueError."""
    out = {}
    for match in MARKER.finditer(text):
        if match["name"] in out:
            raise ValueError(f"block {match['name']!r} is marked twice")
        out[match["name"]] = match["body"]
    return out


def replace_block(text, name, body) -> str:
    """``text`` with block ``name``'s text replaced by ``body``; ValueError without its markers."""
    if name not in blocks_in(text):
        raise ValueError(f"no <!-- numbers:{name} --> ... <!-- /numbers --> block")
    return MARKER.sub(lambda m: m[0] if m["name"] != name else
                      f"<!-- numbers:{name} -->{body}<!-- /numbers -->", text)  # fmt: skip


def differs(text, name, body, volatile=None) -> bool:
    """Whether block ``name`` of ``text`` is not ``body`` (what fresh runs give), what the regular
    expression ``volatile`` matches aside."""
    written = blocks_in(text).get(name)
    if written is None or volatile is None:
        return written != body
    return re.sub(volatile, "…", written) != re.sub(volatile, "…", body)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("names", nargs="*", metavar="NAME", help=f"blocks ({', '.join(BLOCKS)})")
    parser.add_argument("--check", action="store_true",
                        help="write nothing; exit 1 if a block differs from fresh runs")  # fmt: skip
    parser.add_argument("--jobs", type=int, default=-1, help="worker processes (-1: every core)")
    parser.add_argument("--keep", type=Path, help="keep the runs' logs in this directory")
    parser.add_argument("--reuse", action="store_true",
                        help="with --keep: reuse the results kept there (complete logs of the "
                             "same configuration, the claims), running only what is missing")  # fmt: skip
    opts = parser.parse_args(argv)
    unknown = [n for n in opts.names if n not in BLOCKS]
    if unknown:
        parser.error(f"unknown block(s) {', '.join(unknown)}; the blocks: {', '.join(BLOCKS)}")
    if opts.reuse and opts.keep is None:
        parser.error("--reuse needs --keep DIR")
    work = opts.keep or Path(tempfile.mkdtemp(prefix="msev-docs-numbers-"))
    stale = []
    try:
        for name in opts.names or BLOCKS:
            block = BLOCKS[name]
            path = ROOT / block.file
            print(f"{name}: running ({block.file})", flush=True)
            body = render(name, measure(block, work, opts.jobs, opts.reuse))
            text = path.read_text(encoding="utf-8")
            if not differs(text, name, body, block.volatile if opts.check else None):
                print(f"{name}: unchanged")
                continue
            stale.append(name)
            if opts.check:
                print(f"{name}: DIFFERS from fresh runs; now:{blocks_in(text)[name]}\nfresh:{body}")
            else:
                path.write_text(replace_block(text, name, body), encoding="utf-8")
                print(f"{name}: rewritten in {block.file}")
    finally:
        if opts.keep is None:
            shutil.rmtree(work, ignore_errors=True)
    return 1 if opts.check and stale else 0


if __name__ == "__main__":
    sys.exit(main())
