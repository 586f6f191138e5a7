"""Every YAML under conf/ composes and validates; bad values are refused with one clear line."""

from importlib.resources import files

import pytest

from msev_cli.cli import compose_config
from msev_cli.errors import ConfigError
from msev_cli.schema import validate

CONF = files("msev_cli.conf")
GROUPS = sorted(
    p.name for p in CONF.iterdir() if p.is_dir() and p.name not in ("hydra", "__pycache__")
)


def group_options():
    for group in GROUPS:
        for option in sorted((CONF / group).iterdir(), key=lambda p: p.name):
            if option.name.endswith(".yaml"):
                yield group, option.name[:-5]


def file_settings(group, option):
    """``(path, value)`` of every literal value that the file ``conf/<group>/<option>.yaml`` sets,
    ``path`` the keys from the top of the composed configuration (``defaults``, ``hydra`` and
    interpolations left out)."""
    from omegaconf import OmegaConf

    text = (CONF / group / f"{option}.yaml").read_text()
    node = OmegaConf.to_container(OmegaConf.create(text), resolve=False)
    node.pop("defaults", None)
    node.pop("hydra", None)
    todo = [((), node) if text.startswith("# @package _global_") else ((group,), node)]
    while todo:
        path, value = todo.pop()
        if isinstance(value, dict):
            todo += [((*path, k), v) for k, v in value.items()]
        elif not (isinstance(value, str) and "${" in value):
            yield path, value


def at(cfg, path):
    """The value at ``path`` in ``cfg``, or ``"<missing>"``."""
    for key in path:
        if not isinstance(cfg, dict) or key not in cfg:
            return "<missing>"
        cfg = cfg[key]
    return cfg


@pytest.mark.parametrize(("group", "option"), list(group_options()))
def test_every_config_file_composes_and_validates(group, option):
    overrides = [f"{group}={option}"]
    if (group, option) == ("controller", "jsbsim"):  # it reads its weights from the plant's presets
        overrides.append("plant=jsbsim")
    if group == "experiment":
        overrides = [f"+experiment={option}"]
    cfg = compose_config(overrides)
    # the option is what was composed: every value that its file sets is there
    settings = list(file_settings(group, option))
    assert settings
    for path, value in settings:
        assert at(cfg, path) == value, ".".join(path)
    # and it validates to a normalised configuration: validating that again changes nothing
    out = validate(cfg)
    assert validate(out) == out


def test_defaults_and_weight_patterns():
    cfg = validate(compose_config(["plant=armax", "controller=paper"]))
    assert cfg["T"] == 0.5 and cfg["samples"] == 2000 and cfg["model"]["order"] == 4
    assert cfg["controller"]["W"] == [0.01, 0.0, 0.0, 0.0]  # eq. (32)
    assert cfg["controller"]["S"] == [0.02] * 4  # eq. (33)
    assert cfg["controller"]["U"] == 1000.0  # eq. (34)
    assert cfg["cases"] == ["adaptive", "fixed", "open_loop"]
    explicit = validate(compose_config(["plant=armax", "model.order=2", "controller.W=[1,2]"]))
    assert explicit["controller"]["W"] == [1.0, 2.0]


BAD = [
    ("model.order=0", "model.order"),
    ("controller.U=-1", "controller.U"),
    ("controller.U=0", "controller.U"),
    ("noise.var=-1", "noise.var"),
    ("plant.a=hello", "plant.a"),
    ("model.forgetting=1.5", "model.forgetting"),
    ("model.forgetting=0", "model.forgetting"),
    ("model.p0=-5", "model.p0"),
    ("seed=abc", "seed"),
    ("T=0", "T"),
    ("controller.W=[1,2,3]", "controller.W"),
    ("model.residual=both", "model.residual"),
    ("cases=[adaptive,magic]", "cases"),
]


@pytest.mark.parametrize(("override", "key"), BAD)
def test_bad_values_raise_config_error_naming_the_key(override, key):
    with pytest.raises(ConfigError) as info:
        validate(compose_config(["plant=armax", override]))
    assert info.value.key == key


@pytest.mark.parametrize(
    ("override", "key"), [*BAD[:4], ("plant=nosuchplant", "plant"), ("model.ordr=3", "ordr")]
)
def test_cli_prints_one_line_and_writes_nothing(tmp_path, override, key, msev):
    overrides = [override] if override.startswith("plant=") else ["plant=armax", override]
    proc = msev("run", *overrides, "hydra.run.dir=out", cwd=tmp_path)
    assert proc.returncode != 0
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert key in lines[0] and "Traceback" not in proc.stderr
    assert not list(tmp_path.rglob("log.h5")) and not (tmp_path / "out").exists()


def test_validation_does_not_load_the_simulation_libraries():
    # The parent of a sweep validates every job; loading SciPy's solvers, numba, HDF5 or the
    # aircraft there would only delay the workers (~0.6 s).
    import subprocess
    import sys

    code = (
        "import sys\n"
        "from msev_cli.cli import compose_config\n"
        "from msev_cli.schema import validate\n"
        "for o in ([], ['disturbance=dryden'], ['plant=armax']):\n"
        "    validate(compose_config(o))\n"
        "heavy = ['scipy.optimize', 'scipy.linalg', 'scipy.signal', 'h5py', 'matplotlib', 'numba',\n"
        "         'msev_cli.plant.aircraft.model', 'msev_cli.simulate']\n"
        "print(sorted(m for m in heavy if m in sys.modules))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_every_config_directory_is_a_package_of_the_wheel(repo_root):
    # a group directory missing from pyproject's packages would be left out of a plain install
    import tomllib

    project = tomllib.loads((repo_root / "pyproject.toml").read_text(encoding="utf-8"))
    packages = set(project["tool"]["setuptools"]["packages"])
    data = project["tool"]["setuptools"]["package-data"]
    for folder in sorted(p for p in (repo_root / "conf").rglob("*") if p.is_dir()):
        if folder.name == "__pycache__":
            continue
        name = ".".join(["msev_cli.conf", *folder.relative_to(repo_root / "conf").parts])
        assert name in packages, name
        if any(folder.glob("*.yaml")):
            assert data.get(name) == ["*.yaml"], name
    assert project["project"]["license"] == "MIT"  # an SPDX string, not a deprecated table


def test_every_code_package_is_a_package_of_the_wheel(repo_root):
    # a subpackage of msev_cli missing from pyproject's packages would be left out of a wheel
    import tomllib

    project = tomllib.loads((repo_root / "pyproject.toml").read_text(encoding="utf-8"))
    packages = set(project["tool"]["setuptools"]["packages"])
    code = repo_root / "msev_cli"
    found = {
        ".".join(["msev_cli", *p.parent.relative_to(code).parts]) for p in code.rglob("__init__.py")
    }
    assert found - packages == set()


def test_a_config_error_survives_pickling_whole():
    # a worker process (a parallel msev tune's trial) sends it back to its parent
    import pickle

    from msev_cli.errors import ConfigError

    error = pickle.loads(pickle.dumps(ConfigError("model.order", 0, "must be an integer >= 1")))
    assert (error.key, error.value, error.rule) == ("model.order", 0, "must be an integer >= 1")
    assert str(error) == "invalid config: model.order=0: must be an integer >= 1"
