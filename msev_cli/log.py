"""The run log: one HDF5 file per run, written atomically, read back without h5py-specific types.

The layout is documented in ``docs/log-format.md``. This is the only module that writes HDF5. Files
use plain datasets and attributes (no pickles, no object arrays), so MATLAB's ``h5read``, pandas
and any HDF5 tool can read them. Every log says where it came from: the commit of msev's checkout
(the root attribute ``git_commit``) and the interpreter, platform, command line and library
versions of the process that wrote it (the group ``/provenance``), computed once per process.
"""

from __future__ import annotations

import os
import platform
import re
import subprocess
import sys
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import h5py
import numpy as np
import yaml

from . import __version__
from .errors import LogError
from .frames import CaseTables

# libyaml's loader when PyYAML has it: 3 ms for a run's config against 20 ms for the pure-Python
# one (a sweep's summary and a report read the config of every log).
_YAML_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
_YAML_DUMPER = getattr(yaml, "CSafeDumper", yaml.SafeDumper)  # the same text, 3-4x faster

#: Where a log says the units of its output and of its input correction: the datasets
#: ``cases/<case>/<name>`` of these names.
UNIT_SOURCES = {"output": "tracking_error", "input": "du"}
_UNIT_NAMES = frozenset(UNIT_SOURCES.values())

SCHEMA = "msev-log"
SCHEMA_VERSION = 1
LOG_NAME = "log.h5"

#: The distributions whose versions every log records in ``/provenance``, by their names on PyPI
#: (each an attribute of that name; ``not installed`` when the distribution is missing).
PROVENANCE_PACKAGES = ("numpy", "scipy", "numba", "h5py", "hydra-core", "optuna", "jsbsim")
#: The group of a log's provenance (docs/log-format.md).
PROVENANCE_GROUP = "provenance"
#: Seconds that each git call of :func:`git_commit` may take before the commit is ``unknown``.
GIT_TIMEOUT = 5.0
_PACKAGE_DIR = Path(__file__).resolve().parent
_PROCESS: dict = {}


def _git(directory, *args):
    """``git -C directory ARGS``'s stdout, or None when git fails, is missing or takes longer than
    :data:`GIT_TIMEOUT`. No lock is taken (``git status`` would otherwise refresh the index of a
    checkout that someone else is committing in), and a ``GIT_DIR`` of the caller's is ignored:
    the checkout is found from ``directory`` alone."""
    env = {k: v for k, v in os.environ.items()
           if k not in ("GIT_DIR", "GIT_WORK_TREE", "GIT_INDEX_FILE", "GIT_COMMON_DIR")}  # fmt: skip
    env["GIT_OPTIONAL_LOCKS"] = "0"
    try:
        proc = subprocess.run(["git", "-C", str(directory), *args], capture_output=True,
                              text=True, timeout=GIT_TIMEOUT, env=env, stdin=subprocess.DEVNULL)  # fmt: skip
    except (OSError, subprocess.SubprocessError):
        return None
    return proc.stdout if proc.returncode == 0 else None


def git_commit(directory=None, tracked="__init__.py") -> str:
    """The commit of the checkout that holds msev's package (or ``directory``): ``<sha>``,
    ``<sha>-dirty`` when ``git status --porcelain`` lists any change (untracked files included,
    ignored ones not), or ``unknown`` outside a checkout, where the checkout does not track
    ``directory/tracked`` (an installed package inside some other repository), or when git is
    missing or slow.

    The checkout is found from the package's directory, never from the working directory.
    Computed once per process and directory (three git calls, tens of ms): a Monte Carlo study's
    forked workers inherit their parent's."""
    directory = _PACKAGE_DIR if directory is None else Path(directory).resolve()
    key = ("git_commit", directory, tracked)
    if key not in _PROCESS:
        commit = "unknown"
        head = _git(directory, "rev-parse", "--verify", "HEAD")
        if head and (_git(directory, "ls-files", "--", tracked) or "").strip():
            status = _git(directory, "status", "--porcelain")
            if status is not None:
                commit = head.strip() + ("-dirty" if status.strip() else "")
        _PROCESS[key] = commit
    return _PROCESS[key]


def _distribution_version(name) -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version(name)
    except PackageNotFoundError:
        return "not installed"


def process_provenance() -> dict:
    """Where a log comes from: the attributes of its ``/provenance`` group (docs/log-format.md):
    ``python``, ``platform``, the version of each of :data:`PROVENANCE_PACKAGES`, ``argv`` (this
    process's ``sys.argv`` when the log is written: ``["msev run", <its arguments>]`` under
    ``msev run``, which hands Hydra its arguments so) and ``orig_argv`` (``sys.orig_argv``: the
    interpreter's own command line, as it started). The versions are looked up once per
    process."""
    if "versions" not in _PROCESS:
        _PROCESS["versions"] = {
            "python": f"{platform.python_implementation()} {platform.python_version()}",
            "platform": platform.platform(),
            **{name: _distribution_version(name) for name in PROVENANCE_PACKAGES},
        }
    return {**_PROCESS["versions"], "argv": [str(a) for a in sys.argv],
            "orig_argv": [str(a) for a in getattr(sys, "orig_argv", sys.argv)]}  # fmt: skip


def _attr_value(value):
    if value is None:
        return "none"
    if isinstance(value, (list, tuple)) and not value:
        return np.array([], dtype=h5py.string_dtype())
    if isinstance(value, (bool, np.bool_)):
        return np.bool_(value)
    if isinstance(value, (list, tuple)):
        if any(isinstance(v, str) for v in value):
            return np.array(value, dtype=h5py.string_dtype())
        return np.asarray(value)
    return value


def _numeric_dataset(f, name, value):
    """``f.create_dataset(name, data=value)`` for a plain numeric array through h5py's low-level
    calls, which cost half as much (a Monte Carlo seed writes ~40 datasets); any other array
    through ``create_dataset``."""
    if value.dtype.kind not in "fiub" or value.dtype.byteorder not in "=|":
        return f.create_dataset(name, data=value)
    value = np.require(value, requirements="C")
    space = h5py.h5s.create_simple(value.shape) if value.ndim else h5py.h5s.create(h5py.h5s.SCALAR)
    links = h5py.h5p.create(h5py.h5p.LINK_CREATE)
    links.set_create_intermediate_group(True)
    dset = h5py.h5d.create(f.id, name.encode(), h5py.h5t.py_create(value.dtype, logical=True), space,
                           lcpl=links)  # fmt: skip
    dset.write(h5py.h5s.ALL, h5py.h5s.ALL, value)
    return h5py.Dataset(dset)


_TYPES: dict = {}


def _set_attrs(obj, values):
    """``obj.attrs[key] = _attr_value(value)`` for every item, through h5py's low-level calls for
    plain numbers, booleans and strings: the same HDF5 types and shapes as ``attrs[...] =``, at
    47 µs an attribute against its 125 (a Monte Carlo seed's log has ~65 attributes)."""
    for key, value in values.items():
        value = _attr_value(value)
        data = np.array(value, dtype=h5py.string_dtype()) if isinstance(value, str) else value
        data = np.asarray(data)
        kind = data.dtype.kind
        if kind not in "fiub" and h5py.check_string_dtype(data.dtype) is None:
            obj.attrs[key] = value
            continue
        types = _TYPES.get(data.dtype)
        if types is None:
            types = _TYPES[data.dtype] = (h5py.h5t.py_create(data.dtype, logical=True),
                                          h5py.h5t.py_create(data.dtype))  # fmt: skip
        attr = h5py.h5a.create(obj.id, key.encode(), types[0], h5py.h5s.create_simple(data.shape))
        try:
            attr.write(np.ascontiguousarray(data), mtype=types[1])
        finally:
            attr.close()


def temporary_path(path):
    """The file that :func:`write_log` writes in this process before it renames it to ``path``
    (in the same directory, hidden: ``.log.h5.<pid>.tmp``)."""
    path = Path(path)
    return path.with_name(f".{path.name}.{os.getpid()}.tmp")


def stale_temporaries(path):
    """The files :func:`temporary_path` of ``path`` of any process: what a writer killed while it
    wrote leaves behind."""
    path = Path(path)
    return sorted(path.parent.glob(f".{path.name}.*.tmp"))


def write_log(path, *, config_yaml, status, datasets, attrs=None, group_attrs=None, error=None,
              provenance=True):  # fmt: skip
    """Write a run log atomically: to a temporary file beside ``path``, then rename.

    Every log says where it came from: the root attribute ``git_commit`` (:func:`git_commit`)
    and the group ``/provenance`` (:func:`process_provenance`), unless ``provenance`` is False.

    Parameters
    ----------
    path : path-like
        Destination, normally ``<run dir>/log.h5``.
    config_yaml : str
        The resolved configuration as YAML, stored as the ``/config`` string dataset.
    status : {"complete", "failed"}
    datasets : Mapping[str, array_like or tuple]
        HDF5 path -> array, or -> ``(array, units)``; a ``units`` attribute is set when given.
    attrs : Mapping, optional
        Extra root attributes.
    group_attrs : Mapping[str, Mapping], optional
        Group path -> attributes (the groups are created if needed).
    error : str, optional
        Root ``error`` attribute of a failed run.
    provenance : bool, default True
        Write ``git_commit`` and ``/provenance``.
    """
    group_attrs = dict(group_attrs or {})
    if provenance:
        attrs = {"git_commit": git_commit(), **(attrs or {})}
        group_attrs[PROVENANCE_GROUP] = {**process_provenance(),
                                         **group_attrs.get(PROVENANCE_GROUP, {})}  # fmt: skip
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = temporary_path(path)
    try:
        with h5py.File(tmp, "w") as f:
            root = {"schema": SCHEMA, "schema_version": SCHEMA_VERSION, "status": status,
                    "msev_version": __version__}  # fmt: skip
            if error is not None:
                root["error"] = str(error)
            _set_attrs(f, {**root, **(attrs or {})})
            f.create_dataset("config", data=config_yaml, dtype=h5py.string_dtype())
            for name, value in datasets.items():
                units = None
                if isinstance(value, tuple):
                    value, units = value
                if isinstance(value, str):
                    ds = f.create_dataset(name, data=value, dtype=h5py.string_dtype())
                else:
                    ds = _numeric_dataset(f, name, np.asarray(value))
                if units is not None:
                    _set_attrs(ds, {"units": units})
            for name, values in group_attrs.items():
                _set_attrs(f.require_group(name), values)
            f.flush()
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
    return path


def write_failed_log(path, config, error, *, overrides=(), datasets=None, plant_kind=None):
    """Write the log of a job that failed before it had results: ``status="failed"``, the
    ``error``, the job's ``overrides`` and its configuration (a dict), plus any ``datasets``
    (for example the traceback). ``plant_kind`` defaults to the config's ``plant.kind``."""
    if plant_kind is None:
        section = config.get("plant") if isinstance(config, Mapping) else None
        plant_kind = section.get("kind", "") if isinstance(section, Mapping) else ""
    return write_log(
        path,
        config_yaml=config_to_yaml(config),
        status="failed",
        datasets=datasets or {},
        attrs={"overrides": list(overrides), "plant_kind": str(plant_kind or "")},
        error=error,
    )


def _plain(value):
    if isinstance(value, bytes):
        return value.decode()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist() if value.dtype.kind in "OSU" else value
    return value


@dataclass
class RunLog(CaseTables):
    """A log on disk, read into memory: what :func:`read_log` returns, and all that the report
    reads. The run it records was a :class:`msev_cli.simulate.RunResult` in memory; ``cases``,
    ``frame(case)`` and ``metrics`` are the same as that result's
    (:class:`~msev_cli.frames.CaseTables`).

    Attributes
    ----------
    path : Path
    attrs : dict
        Root attributes (``status``, ``schema_version``, ``msev_version``, ``error``, ...).
    config : dict
        The resolved configuration (empty when read with ``config=False``).
    data : dict
        HDF5 path -> ndarray for every dataset except ``/config``.
    units : dict
        HDF5 path -> units, for datasets that have them.
    group_attrs : dict
        Group path -> attributes.
    label : str
        The log's name in a report: the directory that holds it, or, for a log that
        :func:`msev_cli.report.load_runs` found under its PATH, that directory relative to PATH
        (a sweep job's override directory).
    read_error : str or None
        Why the file could not be read, for a log that the report lists all the same
        (:func:`msev_cli.report.load_runs`; everything else is then empty); None for a log read.
    """

    path: Path
    attrs: dict = field(default_factory=dict)
    config: dict = field(default_factory=dict)
    data: dict = field(default_factory=dict)
    units: dict = field(default_factory=dict)
    group_attrs: dict = field(default_factory=dict)
    label: str = ""
    read_error: str | None = None

    def __post_init__(self):
        self.path = Path(self.path)
        if not self.label:
            self.label = self.path.parent.name or self.path.resolve().parent.name

    @property
    def readable(self) -> bool:
        """False for a file that could not be read (:attr:`read_error`)."""
        return self.read_error is None

    @property
    def status(self) -> str:
        """The root attribute ``status`` (``complete``, ``failed``); ``unreadable`` for a file that
        could not be read."""
        if self.read_error is not None:
            return "unreadable"
        return self.attrs.get("status", "unknown")

    @property
    def complete(self) -> bool:
        return self.status == "complete"

    @property
    def error(self) -> str | None:
        """Why the file could not be read, or the ``error`` attribute of a run that failed
        (``failed (no error recorded)`` without one); None for a complete run."""
        if self.read_error is not None:
            return self.read_error
        if self.complete:
            return None
        return str(self.attrs.get("error") or "failed (no error recorded)")

    @property
    def plant_kind(self) -> str:
        """The plant kind (``aircraft``, ``armax``, ...): the root attribute ``plant_kind``; for a
        log written before msev recorded it, the configuration's ``plant.kind``."""
        kind = self.attrs.get("plant_kind")
        if kind:
            return str(kind)
        section = self.config.get("plant")
        return str(section.get("kind", "")) if isinstance(section, Mapping) else ""

    @property
    def provenance(self) -> dict:
        """Where the log came from: the root attribute ``git_commit`` and the attributes of
        ``/provenance`` (``python``, ``platform``, ``argv``, ``orig_argv``, a version per
        distribution of :data:`PROVENANCE_PACKAGES`), those the log has. Empty for a log written before msev
        recorded them; only ``git_commit`` for one read with ``data=False`` or ``"metrics"``,
        which read no ``/provenance``."""
        out = {"git_commit": self.attrs["git_commit"]} if "git_commit" in self.attrs else {}
        return {**out, **self.group_attrs.get(PROVENANCE_GROUP, {})}

    @property
    def cases(self) -> list[str]:
        """Names of the cases in the log, in the order they were run."""
        order = self.group_attrs.get("cases", {}).get("order")
        if order is not None:
            return [str(c) for c in np.atleast_1d(order)]
        return sorted({p.split("/")[1] for p in self.data if p.startswith("cases/")})

    @property
    def time(self):
        """The ``/time`` dataset: t_k = kT [s]."""
        return self.data["time"]

    def case(self, name) -> dict:
        """Datasets of one case, keyed by their name inside ``/cases/<name>``."""
        prefix = f"cases/{name}/"
        return {p[len(prefix) :]: v for p, v in self.data.items() if p.startswith(prefix)}

    def group(self, name) -> dict:
        """Datasets of any group, keyed by their name inside it."""
        prefix = f"{name}/"
        return {p[len(prefix) :]: v for p, v in self.data.items() if p.startswith(prefix)}

    @property
    def _where(self):
        return f" in {self.path}"

    def _case_arrays(self, name):
        return self.case(name)

    def _case_record(self, name):
        attrs = self.group_attrs.get(f"cases/{name}", {})
        clips = attrs.get("events_du_clips")
        return {"status": str(attrs.get("status", "unknown")),
                "failed_step": int(attrs.get("failed_step", -1)),
                "metrics": self.group(f"metrics/{name}"),
                "du_clips": float("nan") if clips is None else int(clips)}  # fmt: skip

    def __getitem__(self, key):
        return self.data[key.strip("/")]

    def __contains__(self, key):
        return key.strip("/") in self.data


def _read_dataset(f, name):
    """``f[name][()]``; a plain numeric dataset through h5py's low-level calls (a fifth of the
    cost: a report of 1000 logs reads 15 000 of them)."""
    dset = h5py.h5d.open(f.id, name.encode())
    dtype = dset.dtype
    if dtype.kind not in "fiu" or dset.get_space().get_simple_extent_type() == h5py.h5s.NULL:
        return f[name][()]
    out = np.empty(dset.shape, dtype=dtype)
    if out.size:
        dset.read(h5py.h5s.ALL, h5py.h5s.ALL, out)
    return out[()] if out.ndim == 0 else out


def read_log(path, *, data=True, config=True) -> RunLog:
    """Read a log; raise :class:`~msev_cli.errors.LogError` if it is not a readable msev log.

    Parameters
    ----------
    path : path-like
    data : bool or str, default True
        False reads only the root attributes and the configuration (status, error, config): what a
        sweep's failure summary or a resume check needs, without loading every dataset.
        ``"metrics"`` also reads the ``/metrics`` datasets, the attributes of ``/cases`` and
        its groups (the cases' order, status and event counts) and the units of the cases'
        :data:`UNIT_SOURCES`: what a run's or a sweep's summary prints, without the per-step
        data or the other groups' attributes.
    config : bool, default True
        False leaves :attr:`RunLog.config` empty: the summary of a sweep of 1000 jobs reads no
        configuration, and parsing each would take it 7 s longer.
    """
    path = Path(path)
    if not path.exists():
        raise LogError(f"{path}: no such file")
    try:
        f = h5py.File(path, "r")
    except OSError as exc:
        raise LogError(f"{path}: not a readable HDF5 file ({exc.__class__.__name__})") from None
    with f:
        if f.attrs.get("schema") != SCHEMA:
            raise LogError(f"{path}: not an msev log (no schema={SCHEMA!r} attribute)")
        version = int(f.attrs.get("schema_version", -1))
        if version > SCHEMA_VERSION:
            raise LogError(
                f"{path}: schema_version {version} is newer than this msev reads "
                f"({SCHEMA_VERSION}); upgrade msev"
            )
        attrs = {k: _plain(v) for k, v in f.attrs.items()}
        try:
            text = f["config"][()].decode() if config and "config" in f else "{}"
            parsed = yaml.load(text, Loader=_YAML_LOADER)
        except (yaml.YAMLError, AttributeError):
            raise LogError(f"{path}: its /config dataset is not YAML") from None
        log = RunLog(path=path, attrs=attrs, config=parsed or {})
        if not data:
            return log

        def visit(name, info):
            # h5py's low-level walk: the type and the attribute count of every object without
            # opening it (``visititems`` opens each, ~20 ms a log: a 1000-seed summary's 20 s)
            name = name.decode()
            if info.type == h5py.h5o.TYPE_DATASET:
                wanted = data != "metrics" or name.startswith("metrics/")
                units_only = name.startswith("cases/") and name.rsplit("/", 1)[-1] in _UNIT_NAMES
                if name == "config" or not (wanted or units_only):
                    return
                if wanted:
                    log.data[name] = _read_dataset(f, name)
                if info.num_attrs and "units" in f[name].attrs:
                    log.units[name] = _plain(f[name].attrs["units"])
            elif info.type == h5py.h5o.TYPE_GROUP and info.num_attrs and name != ".":
                if data == "metrics" and name.split("/")[0] != "cases":
                    return
                log.group_attrs[name] = {k: _plain(v) for k, v in f[name].attrs.items()}

        try:
            h5py.h5o.visit(f.id, visit, info=True)
        except (OSError, RuntimeError, KeyError) as exc:
            raise LogError(f"{path}: corrupt ({exc})") from None
    return log


#: From this many logs on, :func:`read_logs` reads them on every core.
PARALLEL_READS = 100


def _read_or_error(task):
    path, data, config = task
    try:
        return read_log(path, data=data, config=config)
    except LogError as exc:
        return exc


def read_logs(paths, *, data=True, config=True) -> list:
    """:func:`read_log` of every path, in order: a :class:`RunLog`, or the
    :class:`~msev_cli.errors.LogError` that it raised. From :data:`PARALLEL_READS` logs on they
    are read on every core (:func:`msev_cli.parallel.fork_map`): what a summary of a 1000-seed
    study reads takes 5 s instead of 10. Use it for headers and metrics (``data=False`` or
    ``"metrics"``); whole logs are cheaper to read in one process than to send back."""
    from .parallel import fork_map

    tasks = [(path, data, config) for path in paths]
    if len(tasks) < PARALLEL_READS:
        return [_read_or_error(task) for task in tasks]
    return fork_map(_read_or_error, tasks)


def holds_complete_log(directory, config, ignore=()) -> bool:
    """True when ``directory/log.h5`` is a complete log of ``config``, the top-level keys in
    ``ignore`` aside (``resume``, ``progress``, ``cache_dir``: they do not change results); what
    ``resume=true`` skips."""
    path = Path(directory) / LOG_NAME
    if not path.is_file():
        return False
    try:
        old = read_log(path, data=False)
    except LogError:
        return False
    mine = {k: v for k, v in config.items() if k not in ignore}
    theirs = {k: v for k, v in old.config.items() if k not in ignore}
    return old.complete and mine == theirs


def _natural_key(path):
    """Sort key that orders the numbers in a path by value: ``seed=2`` before ``seed=10``."""
    parts = re.split(r"(\d+(?:\.\d+)?)", str(path))
    return [float(p) if i % 2 else p for i, p in enumerate(parts)]


def find_logs(path) -> list[Path]:
    """``path`` itself if it is a file, ``path/log.h5`` for a run directory, else every
    ``log.h5`` below ``path``, sorted with numbers by value (``seed=2`` before ``seed=10``).
    Raise LogError for a missing path."""
    path = Path(path)
    if path.is_file():
        return [path]
    if not path.is_dir():
        raise LogError(f"{path}: no such file or directory")
    if (path / LOG_NAME).is_file():
        return [path / LOG_NAME]
    return sorted((p for p in path.rglob(LOG_NAME) if "report" not in p.parts), key=_natural_key)


#: YAML of one top-level entry of a configuration, by (key, repr(value)): the seeds of a Monte
#: Carlo study differ in one entry, and dumping the others again would cost ~4 % of a seed.
_ENTRY_YAML: dict = {}


def config_to_yaml(config: Mapping) -> str:
    """The configuration as YAML text, keys in their given order.

    The text of a block mapping is that of its top-level entries one after the other, so each
    entry is dumped once per process (and remembered by its ``repr``)."""
    parts = []
    for key, value in config.items():
        memo = (key, repr(value))
        text = _ENTRY_YAML.get(memo)
        if text is None:
            if len(_ENTRY_YAML) > 1024:
                _ENTRY_YAML.clear()
            text = _ENTRY_YAML[memo] = yaml.dump({key: value}, Dumper=_YAML_DUMPER, sort_keys=False)
        parts.append(text)
    return "".join(parts) if parts else yaml.dump({}, Dumper=_YAML_DUMPER)
