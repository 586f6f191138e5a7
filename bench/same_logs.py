"""Show that a change of the code leaves the logs bitwise identical (issue 11 §8, issue 19 §9).

Runs these scenarios with the code of a git revision (``--ref``, checked out into a temporary git
worktree) and with the working tree (the checkout that holds this script), then compares every
dataset and every attribute of the logs:

- ``default``: ``msev run`` (the paper's experiment, three cases, 1200 samples);
- ``armax``: ``msev run plant=armax model.order=2``;
- ``cases``: ``msev run "cases=[adaptive,fixed,open_loop,lqg,lqg_fixed,gmv,gmv_fixed,mv,pid]"``
  (every registered case);
- ``dryden``: ``msev run disturbance=dryden``;
- ``jsbsim``: ``msev run plant=jsbsim`` (the Cessna 172, c172x);
- ``sweep``: ``msev run -m trajectory=short horizon=2,4 model.order=2,4`` (4 jobs).

Both sides use the same virtual environment (same numpy, scipy, numba), and each scenario a cold
nominal-control cache of its own. What may differ:

- the root attribute ``msev_version``;
- wall-clock timings: every attribute whose name ends in ``_seconds`` (``step_seconds``, the
  controller's wall time per step);
- the ``/config`` text: it is compared as data, every key of the old configuration must keep its
  value (and type); keys that the new code adds are listed;
- anything *new* (a dataset, a group, an attribute anywhere, e.g. a root ``git_commit``, a
  ``/provenance`` group, ``units`` of an input): listed, not a failure.

Anything present on both sides must be identical (same dtype, shape and bytes), and anything of the
old logs must still be there. Every difference is printed and makes the script exit 1.

Run: ``.venv/bin/python bench/same_logs.py`` (``--ref 9b95a6d`` by default; takes a while: both
sides compile their numba kernels, compute the nominal controls and fly JSBSim).

- ``--before DIR``: the ``before`` logs live in ``DIR``; a scenario whose logs ``DIR`` already holds
  complete (from an earlier run of the same ``--ref``) is reused, a missing one is run into ``DIR``.
- ``--after DIR``: the same for the working tree's logs (reused as they are: delete ``DIR/NAME``, or
  pass a new ``DIR``, after changing the code). Without it they go to a temporary directory.
- ``--only NAME,...``: these scenarios only.
- ``--allow-timeouts``: the JSBSim plant linearises its model with a wall-clock timeout (20 s,
  ``LINEARIZE_TIMEOUT``); on a loaded machine some of them time out, and ``jsbsim``'s
  ``/linearization/time_constant`` then has NaN where the other side has numbers (and its
  ``time_constant_agreement`` metrics differ). That difference is named as such; this flag lets it
  pass (listed) when the numbers of both sides agree wherever both have one.

E.g. ``.venv/bin/python bench/same_logs.py --before /work/samelogs-before``.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import h5py
import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_REF = "9b95a6d"
#: Every case of the controller registry (``registry.case_names()`` at 9b95a6d), spelled out so
#: that the before side, at an older revision, runs the same list.
ALL_CASES = "adaptive,fixed,open_loop,lqg,lqg_fixed,gmv,gmv_fixed,mv,pid"
SCENARIOS = {
    "default": [],
    "armax": ["plant=armax", "model.order=2"],
    "cases": [f"cases=[{ALL_CASES}]"],
    "dryden": ["disturbance=dryden"],
    "jsbsim": ["plant=jsbsim"],
    "sweep": ["-m", "trajectory=short", "horizon=2,4", "model.order=2,4"],
}
#: Root attributes that may differ.
ALLOWED_ATTRS = {"msev_version"}
#: The JSBSim plant's linearised time constants: NaN where a linearisation failed or took longer
#: than its wall-clock timeout (``LINEARIZE_TIMEOUT``, 20 s), which a loaded machine reaches.
TAU = "linearization/time_constant"
#: A scenario's directory holds this file once all its runs have finished.
DONE = ".same_logs_done"
#: A side's directory records the commit whose code wrote it.
REF_FILE = ".same_logs_ref"


def _is_timing(key):
    """Wall-clock timings (``step_seconds``, any ``*_seconds``): never two runs alike."""
    return key.endswith("_seconds")


def _git(*args):
    out = subprocess.run(
        ["git", "-C", str(ROOT), *args], check=True, capture_output=True, text=True
    )
    return out.stdout.strip()


def checkout(ref, where):
    """A worktree of ``ref`` in ``where`` that imports as ``msev_cli`` with its ``conf``."""
    subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", str(where), ref],
                   check=True, capture_output=True)  # fmt: skip
    conf = where / "msev_cli" / "conf"
    if not conf.exists():
        conf.symlink_to(where / "conf", target_is_directory=True)


def _env(src):
    return {**os.environ, "PYTHONPATH": str(src), "MPLBACKEND": "Agg"}


def check_imports(src, cwd, python=sys.executable):
    """Refuse to run unless ``msev_cli`` and its ``msev_cli.conf`` import from ``src`` (an
    editable install elsewhere may otherwise supply either). ``cwd``: where the runs start (the
    first entry of their ``sys.path``)."""
    code = "import msev_cli, msev_cli.conf; print(msev_cli.__file__); print(msev_cli.conf.__file__)"
    out = subprocess.run([python, "-c", code], cwd=cwd, env=_env(src), check=True,
                         capture_output=True, text=True).stdout.split()  # fmt: skip
    src = Path(src).resolve()
    wrong = [p for p in out if not Path(p).resolve().is_relative_to(src)]
    if wrong:
        sys.exit(f"with PYTHONPATH={src}, {' and '.join(wrong)} import from elsewhere: make "
                 f"{src / 'msev_cli' / 'conf'} a symlink to {src / 'conf'}")  # fmt: skip


def run_scenario(src, out, name, python=sys.executable):
    """Run scenario ``name`` with the package in ``src`` (a checkout) into ``out/name``; seconds."""
    args = SCENARIOS[name]
    key = "hydra.sweep.dir" if "-m" in args else "hydra.run.dir"
    # relative paths, so that both sides record the same overrides and config
    cmd = [python, "-m", "msev_cli", "run", *args, f"{key}={name}", f"cache_dir=cache/{name}",
           "progress=false"]  # fmt: skip
    print(f"  {' '.join(cmd[3:])}", end=" ", flush=True)
    start = time.perf_counter()
    done = subprocess.run(cmd, cwd=out, env=_env(src), capture_output=True, text=True)
    seconds = time.perf_counter() - start
    if done.returncode != 0:
        print(f"FAILED (exit {done.returncode}, {seconds:.0f} s)", flush=True)
        sys.stderr.write(done.stdout[-4000:] + done.stderr[-4000:])
        raise SystemExit(f"scenario {name} failed in {out}")
    (out / name / DONE).write_text(f"{seconds:.1f}\n")
    print(f"({seconds:.0f} s)", flush=True)
    return seconds


def fill_side(label, out, names, src_of, commit):
    """Make ``out`` hold the complete logs of ``names`` written by ``commit``: reuse those that
    are there, run the others with the checkout ``src_of()``. Returns the seconds it ran."""
    out.mkdir(parents=True, exist_ok=True)
    ref_file = out / REF_FILE
    if ref_file.exists() and commit is not None:
        recorded = ref_file.read_text().split()[0]
        if recorded != commit:
            sys.exit(f"{out} holds logs of {recorded}, not of {commit}: use another directory")
    todo = [n for n in names if not (out / n / DONE).exists()]
    reused = [n for n in names if n not in todo]
    print(f"{label}: {out}" + (f" (reusing {', '.join(reused)})" if reused else ""), flush=True)
    total = 0.0
    if todo:
        src = src_of()
        check_imports(src, out)
        if commit is not None:
            ref_file.write_text(f"{commit}\n")
        for name in todo:
            if (out / name).exists():
                shutil.rmtree(out / name)  # an unfinished run
            shutil.rmtree(out / "cache" / name, ignore_errors=True)
            total += run_scenario(src, out, name)
        print(f"  {label} side ran {len(todo)} scenarios in {total:.0f} s", flush=True)
    return total


def _items(path):
    """(datasets, attributes, groups) of the log ``path``: ``attributes`` maps every object that
    has some (the root ``/``, a group, a dataset) to them."""
    data, attrs, groups = {}, {}, set()
    with h5py.File(path, "r") as f:
        attrs["/"] = dict(f.attrs)

        def visit(name, obj):
            if isinstance(obj, h5py.Dataset):
                data[name] = obj[()]
            else:
                groups.add(name)
            if len(obj.attrs):
                attrs[name] = dict(obj.attrs)

        f.visititems(visit)
    return data, attrs, groups


def _equal(a, b):
    a, b = np.asarray(a), np.asarray(b)
    if a.dtype != b.dtype or a.shape != b.shape:
        return False
    if a.dtype.kind == "O":
        return a.tolist() == b.tolist()
    return a.tobytes() == b.tobytes()


def _nan_only(a, b):
    """How the float arrays ``a`` and ``b`` differ when they do only where one of them is NaN (a
    text), else None."""
    a, b = np.asarray(a), np.asarray(b)
    if a.dtype != b.dtype or a.shape != b.shape or a.dtype.kind != "f":
        return None
    nan_a, nan_b = np.isnan(a), np.isnan(b)
    if (nan_a == nan_b).all() or not np.array_equal(a[~(nan_a | nan_b)], b[~(nan_a | nan_b)]):
        return None
    where = np.flatnonzero(nan_a != nan_b)
    return (f"equal where both are numbers, NaN on one side only at {where.size} elements "
            f"({where[0]}..{where[-1]}; before {int(nan_a.sum())} NaN, after {int(nan_b.sum())})")  # fmt: skip


def _config_problems(old, new, prefix=""):
    problems, added = [], []
    for key, value in old.items():
        name = f"{prefix}{key}"
        if key not in new:
            problems.append(f"config key {name} is gone")
        elif isinstance(value, dict) and isinstance(new[key], dict):
            p, a = _config_problems(value, new[key], name + ".")
            problems += p
            added += a
        elif value != new[key] or type(value) is not type(new[key]):
            problems.append(f"config {name}: {value!r} -> {new[key]!r}")
    added += [f"{prefix}{k}" for k in new if k not in old]
    return problems, added


def _logs(side):
    return sorted(p.relative_to(side) for p in side.rglob("log.h5") if "cache" not in p.parts)


def compare(before, after, names=None, allow_timeouts=False):
    """Differences between the log trees ``before`` and ``after`` (of the scenarios ``names``,
    default all): (problems, notes, number of logs compared); ``notes`` maps each allowed
    difference to the number of logs that show it. ``allow_timeouts``: see ``--allow-timeouts``."""
    problems, notes = [], {}

    def note(text):
        notes[text] = notes.get(text, 0) + 1

    def keep(rel):
        return names is None or rel.parts[0] in names

    old_logs = [r for r in _logs(before) if keep(r)]
    new_logs = [r for r in _logs(after) if keep(r)]
    if old_logs != new_logs:
        problems.append(f"different logs: {[str(r) for r in old_logs]} vs "
                        f"{[str(r) for r in new_logs]}")  # fmt: skip
    for rel in old_logs:
        if rel not in new_logs:
            continue
        (od, oa, og), (nd, na, ng) = _items(before / rel), _items(after / rel)
        timeouts = TAU in od and TAU in nd and _nan_only(od[TAU], nd[TAU])
        for group in sorted(og - ng):
            problems.append(f"{rel}: group /{group} is gone")
        for group in sorted(ng - og):
            note(f"new group /{group}")
        for name in sorted(set(od) | set(nd)):
            if name not in nd:
                problems.append(f"{rel}: dataset /{name} is gone")
            elif name not in od:
                note(f"new dataset /{name}")
            elif name == "config":
                old = yaml.safe_load(od[name].decode())
                new = yaml.safe_load(nd[name].decode())
                p, added = _config_problems(old, new)
                problems += [f"{rel}: {x}" for x in p]
                for key in added:
                    note(f"new config key {key}")
            elif not _equal(od[name], nd[name]):
                text = f"{rel}: dataset /{name} differs"
                if timeouts and (name == TAU or name.endswith("/time_constant_agreement")):
                    if allow_timeouts:
                        why = timeouts if name == TAU else f"computed from /{TAU}"
                        note(f"{text}, allowed (--allow-timeouts): {why}")
                        continue
                    if name == TAU:
                        text += (f": {timeouts} -- JSBSim linearisations that timed out "
                                 "(LINEARIZE_TIMEOUT) on one side: machine load, not the code "
                                 "(--allow-timeouts lets this and time_constant_agreement pass)")  # fmt: skip
                problems.append(text)
        for obj in sorted(set(oa) | set(na)):
            old, new = oa.get(obj, {}), na.get(obj, {})
            where = obj if obj == "/" else f"/{obj}"
            for key in sorted(set(old) | set(new)):
                if key not in new:
                    problems.append(f"{rel}: attribute {where}@{key} is gone ({old[key]!r})")
                elif key not in old:
                    note(f"new attribute {where}@{key}")
                elif _is_timing(key):
                    note(f"timing attribute @{key}, not compared")
                elif obj == "/" and key in ALLOWED_ATTRS:
                    note(f"root attribute {key}: {old[key]!r} -> {new[key]!r}")
                elif not _equal(old[key], new[key]):
                    problems.append(f"{rel}: attribute {where}@{key}: {old[key]!r} -> {new[key]!r}")
    return problems, notes, len(old_logs)


def main(argv=None):
    parser = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--ref", help=f"git revision of the 'before' side (default {DEFAULT_REF})")
    parser.add_argument("--before", type=Path, help="the 'before' logs: reuse, or write, here")
    parser.add_argument("--after", type=Path, help="the working tree's logs: reuse, or write, here")
    parser.add_argument("--only", help=f"comma-separated scenarios (of {','.join(SCENARIOS)})")
    parser.add_argument("--allow-timeouts", action="store_true",
                        help=f"let /{TAU} differ where one side is NaN (a JSBSim linearisation "
                             "timed out under load), and the time_constant_agreement metrics "
                             "computed from it")  # fmt: skip
    opts = parser.parse_args(argv)
    names = list(SCENARIOS)
    if opts.only:
        names = [n.strip() for n in opts.only.split(",") if n.strip()]
        unknown = [n for n in names if n not in SCENARIOS]
        if unknown:
            parser.error(f"unknown scenarios {unknown}; known: {', '.join(SCENARIOS)}")
    ref = opts.ref or DEFAULT_REF
    commit = _git("rev-parse", "--verify", f"{ref}^{{commit}}")
    tmp = Path(tempfile.mkdtemp(prefix="msev-same-logs-"))
    src = tmp / "src"

    def ref_checkout():
        checkout(commit, src)
        return src

    try:
        before = (opts.before or tmp / "before").resolve()
        after = (opts.after or tmp / "after").resolve()
        seconds = fill_side(f"before ({ref} = {commit[:10]})", before, names, ref_checkout, commit)
        if src.exists():  # free the checkout before the after side runs
            subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(src)],
                           capture_output=True)  # fmt: skip
        head = _git("describe", "--always", "--dirty")
        seconds_after = fill_side(f"after (working tree {ROOT}, {head})", after, names,
                                  lambda: ROOT, None)  # fmt: skip
        problems, notes, count = compare(before, after, set(names), opts.allow_timeouts)
    finally:
        if src.exists():
            subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(src)],
                           capture_output=True)  # fmt: skip
        shutil.rmtree(tmp, ignore_errors=True)
    if seconds or seconds_after:
        print(f"ran: before {seconds:.0f} s, after {seconds_after:.0f} s")
    for text, n in sorted(notes.items()):
        print(f"note: {text} ({n}x)")
    for problem in problems:
        print(f"DIFFERS: {problem}")
    print(
        f"{count} logs compared ({', '.join(names)}): "
        f"{'identical' if not problems else f'{len(problems)} differences'}"
    )
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
