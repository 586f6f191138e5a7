"""Show that a change of the code leaves the logs bitwise identical (issue 11 §8).

Runs three scenarios with the code of a git revision (``--ref``, checked out into a temporary git
worktree) and with the working tree, then compares every dataset and every attribute of the logs:

- ``default``: ``msev run`` (the paper's experiment, three cases, 1200 samples);
- ``armax``: ``msev run plant=armax``;
- ``sweep``: ``msev run -m trajectory=short horizon=2,4 model.order=2,4`` (4 jobs).

Both sides use the same virtual environment (same numpy, scipy, numba) and a cold cache of their
own. The root attributes ``msev_version`` and ``plant_kind`` (new in issue 11) are allowed to
differ or to be new, and so is every case's ``step_seconds`` (the controller's wall time per step,
which no two runs share). The ``/config`` dataset is compared as data: every key of the old
configuration must keep its value; keys that the new code adds are listed. Anything else that
differs is printed and makes the script exit 1.

Run: ``.venv/bin/python bench/same_logs.py --ref 61734b9`` (takes a few minutes: both sides
compile their numba kernels and compute the nominal control). ``--before DIR`` reuses the logs of
an earlier run's ``before`` side.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import h5py
import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = {
    "default": [],
    "armax": ["plant=armax"],
    "sweep": ["-m", "trajectory=short", "horizon=2,4", "model.order=2,4"],
}
ALLOWED_ATTRS = {"msev_version", "plant_kind"}
#: Attributes of any group that may be new or differ: the controller's wall time per step.
TIMING_ATTRS = {"step_seconds"}


def run_side(src, out, python=sys.executable):
    """Run every scenario with the package in ``src`` (a checkout) into ``out``."""
    env = {**os.environ, "PYTHONPATH": str(src), "MPLBACKEND": "Agg"}
    for name, args in SCENARIOS.items():
        key = "hydra.sweep.dir" if "-m" in args else "hydra.run.dir"
        # relative paths, so that both sides record the same overrides and config
        cmd = [python, "-m", "msev_cli", "run", *args, f"{key}={name}", "cache_dir=cache",
               "progress=false"]  # fmt: skip
        print(f"  {' '.join(cmd[3:])}", flush=True)
        subprocess.run(cmd, cwd=out, env=env, check=True, capture_output=True)


def checkout(ref, where):
    """A worktree of ``ref`` in ``where`` that imports as ``msev_cli`` with its ``conf``."""
    subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", str(where), ref],
                   check=True, capture_output=True)  # fmt: skip
    conf = where / "msev_cli" / "conf"
    if not conf.exists():
        conf.symlink_to(where / "conf", target_is_directory=True)


def _items(path):
    data, attrs = {}, {}
    with h5py.File(path, "r") as f:
        attrs["/"] = dict(f.attrs)

        def visit(name, obj):
            if isinstance(obj, h5py.Dataset):
                data[name] = obj[()]
            if len(obj.attrs):
                attrs[name] = dict(obj.attrs)

        f.visititems(visit)
    return data, attrs


def _equal(a, b):
    a, b = np.asarray(a), np.asarray(b)
    if a.dtype.kind in "OSU" or b.dtype.kind in "OSU":
        return a.shape == b.shape and a.tolist() == b.tolist()
    return a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()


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
        elif value != new[key]:
            problems.append(f"config {name}: {value!r} -> {new[key]!r}")
    added += [f"{prefix}{k}" for k in new if k not in old]
    return problems, added


def compare(before, after):
    """Differences between the log trees ``before`` and ``after``: (problems, notes)."""
    problems, notes = [], set()
    old_logs = sorted(
        p.relative_to(before) for p in before.rglob("log.h5") if "cache" not in p.parts
    )
    new_logs = sorted(p.relative_to(after) for p in after.rglob("log.h5") if "cache" not in p.parts)
    if old_logs != new_logs:
        problems.append(f"different logs: {old_logs} vs {new_logs}")
    for rel in old_logs:
        if rel not in new_logs:
            continue
        (od, oa), (nd, na) = _items(before / rel), _items(after / rel)
        for name in sorted(set(od) | set(nd)):
            if name not in od or name not in nd:
                problems.append(
                    f"{rel}: dataset /{name} only {'after' if name in nd else 'before'}"
                )
            elif name == "config":
                old = yaml.safe_load(od[name].decode())
                new = yaml.safe_load(nd[name].decode())
                p, added = _config_problems(old, new)
                problems += [f"{rel}: {x}" for x in p]
                notes.update(f"new config key {k}" for k in added)
            elif not _equal(od[name], nd[name]):
                problems.append(f"{rel}: dataset /{name} differs")
        for group in sorted(set(oa) | set(na)):
            old, new = oa.get(group, {}), na.get(group, {})
            for key in sorted(set(old) | set(new)):
                if key in TIMING_ATTRS:
                    continue
                if group == "/" and key in ALLOWED_ATTRS:
                    if key in new:
                        notes.add(f"root attribute {key} = {new[key]!r}")
                    continue
                if key not in old or key not in new or not _equal(old[key], new[key]):
                    problems.append(f"{rel}: attribute {group}@{key}: "
                                    f"{old.get(key, '(absent)')!r} -> {new.get(key, '(absent)')!r}")  # fmt: skip
    return problems, sorted(notes), len(old_logs)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--ref", default="HEAD", help="git revision of the 'before' side")
    parser.add_argument("--before", type=Path, help="reuse this directory of 'before' logs")
    parser.add_argument("--keep", type=Path, help="keep the logs in this directory")
    opts = parser.parse_args(argv)
    tmp = Path(tempfile.mkdtemp(prefix="msev-same-logs-"))
    try:
        before = opts.before
        if before is None:
            before = (opts.keep or tmp) / "before"
            before.mkdir(parents=True, exist_ok=True)
            src = tmp / "src"
            checkout(opts.ref, src)
            print(f"before ({opts.ref}):", flush=True)
            run_side(src, before)
        after = (opts.keep or tmp) / "after"
        if after.exists():
            shutil.rmtree(after)
        after.mkdir(parents=True)
        print("after (working tree):", flush=True)
        run_side(ROOT, after)
        problems, notes, count = compare(before.resolve(), after.resolve())
    finally:
        if (tmp / "src").exists():
            subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force",
                            str(tmp / "src")], capture_output=True)  # fmt: skip
        shutil.rmtree(tmp, ignore_errors=True)
    for note in notes:
        print(f"note: {note}")
    for problem in problems:
        print(f"DIFFERS: {problem}")
    print(
        f"{count} logs compared: {'identical' if not problems else f'{len(problems)} differences'}"
    )
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
