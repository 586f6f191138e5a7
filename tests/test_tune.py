"""msev tune: the same budget for every case, the untuned default as the first trial, a finite
penalty for a diverged seed, a stored study that resumes, and a preset that msev run takes."""

import numpy as np
import optuna
import pytest

from msev_cli import tune
from msev_cli.errors import MsevError
from msev_cli.log import read_log

SMALL = ["plant=armax", "model.order=2", "samples=300", "controller.du_max=null",
         "controller.W=1.0", "controller.S=0.0", "controller.U=0.5"]  # fmt: skip


def test_search_values_map_to_the_case_settings(compose):
    cfg = compose(*SMALL)
    values = tune.default_params("fixed", cfg)
    assert values["w"] == 1.0 and values["U"] == 0.5 and values["c"] == 0.0
    assert values["du_max"] == tune.DU_MAX_SPACE[2]  # no bound: the widest
    assert tune.overrides_of("lqg", {"w": 0.04, "U": 25.0, "c": 0.5, "du_max": 0.1}) == {
        "du_max": 0.1,
        "W": 0.04,
        "U": 25.0,
        "S": 0.5,
    }  # s = c sqrt(w U) = 0.5 * 1
    assert "lam" not in tune.default_params("mv", cfg)  # MV has lambda = 0, nothing but the bound
    with pytest.raises(Exception, match="nothing to tune"):
        tune.default_params("open_loop", cfg)


COST = [("w", ("log", 1e-4, 10.0)), ("U", ("log", 0.1, 1e4)), ("c", ("linear", -1.0, 1.0))]
BOUND = [("du_max", ("log", 5e-3, 0.25))]


def test_each_case_searches_its_laws_space_then_the_bound():
    from msev_cli.controllers import case_names

    spaces = {"adaptive": COST + BOUND, "fixed": COST + BOUND, "lqg": COST + BOUND,
              "lqg_fixed": COST + BOUND, "gmv": [("lam", ("log", 1e-3, 1e3)), *BOUND],
              "gmv_fixed": [("lam", ("log", 1e-3, 1e3)), *BOUND], "mv": BOUND,
              "pid": [(k, ("log", 1e-5, 10.0)) for k in ("kp", "ki", "kd")] + BOUND}  # fmt: skip
    for name in case_names():
        if name in spaces:
            assert list(tune.search_space(name).items()) == spaces[name], name
        else:
            with pytest.raises(MsevError, match="nothing to tune"):
                tune.search_space(name)
    assert set(case_names()) - set(spaces) == {"open_loop"}


def test_a_new_law_brings_its_search_space(monkeypatch):
    from msev_cli.controllers import Case, Law, Tuning

    tuning = Tuning(space={"g": ("log", 1.0, 2.0), "h": ("linear", 0.0, 1.0)},
                    overrides=lambda p: {"new": {"g": float(p["g"]), "h": float(p.get("h", 0))}},
                    defaults=lambda settings: dict(settings["new"]))  # fmt: skip
    law = Law("new", ("new",), None, (), None, None, tuning=tuning)
    cases = {"new": Case("new", False), "new_h": Case("new_h", False, {"h": 0.3}),
             "inert": Case("inert", False, tunable=False)}  # fmt: skip
    monkeypatch.setattr(tune, "resolve_case", lambda name: (law, cases[name]))
    bound = ("du_max", tune.DU_MAX_SPACE)
    assert list(tune.search_space("new").items()) == [*tuning.space.items(), bound]
    assert list(tune.search_space("new_h").items()) == [("g", ("log", 1.0, 2.0)), bound]
    assert tune.overrides_of("new", {"g": 1.5, "h": 0.25, "du_max": 0.1}) == {
        "du_max": 0.1, "new": {"g": 1.5, "h": 0.25}}  # fmt: skip
    config = {"controller": {"du_max": 0.01, "new": {"g": 5.0, "h": 0.5}}}
    assert tune.default_params("new", config) == {"du_max": 0.01, "g": 2.0, "h": 0.5}  # clipped
    assert tune.default_params("new_h", config) == {"du_max": 0.01, "g": 2.0}  # h is the case's
    with pytest.raises(MsevError, match="'inert' has nothing to tune"):
        tune.default_params("inert", config)
    no_tuning = Law("bare", ("bare",), None, (), None, None)
    monkeypatch.setattr(tune, "resolve_case", lambda name: (no_tuning, Case(name, False)))
    with pytest.raises(MsevError, match="'bare' has nothing to tune"):
        tune.search_space("bare")


def test_a_diverging_seed_costs_the_finite_penalty(compose):
    cfg = compose(*SMALL, "plant.a=[-2.2,1.3]", "plant.excitation_std=0")  # unstable plant
    params = {"kp": 1e-5, "ki": 1e-5, "kd": 1e-5, "du_max": 0.005}  # too weak to stabilise it
    values = tune.evaluate("pid", cfg, params, seeds=[0, 1])
    assert values == [tune.penalty(cfg)] * 2 and np.isfinite(values).all()


def test_tuning_starts_from_the_default_improves_on_it_and_resumes(compose, tmp_path, msev):
    storage = f"sqlite:///{tmp_path / 'study.db'}"
    cfg = compose(*SMALL, "controller.pid.kp=1e-4", "controller.pid.ki=1e-4",
                  "controller.pid.kd=1e-4")  # a poor untuned default  # fmt: skip
    result = tune.tune("pid", cfg, trials=6, seeds=[0, 1], jobs=2, storage=storage)
    assert result["trials"] == 6
    study = optuna.load_study(study_name="pid", storage=storage)
    first = min(study.trials, key=lambda t: t.number)
    assert first.user_attrs["default"] and first.params == pytest.approx(
        tune.default_params("pid", cfg)
    )
    # the default trial's objective is the mean over the training seeds of the default settings
    assert result["default"] == pytest.approx(np.mean(
        tune.evaluate("pid", cfg, first.params, seeds=[0, 1])), rel=1e-12)  # fmt: skip
    assert result["best"] <= result["default"]
    # the same budget again: nothing left to do, the stored study is reused
    again = tune.tune("pid", cfg, trials=6, seeds=[0, 1], jobs=2, storage=storage)
    assert again["trials"] == 6 and again["best"] == result["best"]


def test_msev_tune_writes_a_preset_that_msev_run_takes(tmp_path, msev):
    proc = msev("tune", "pid", *SMALL, "--trials", "3", "--seeds", "0", "--jobs", "1",
                "--storage", "study.db", "--preset", "mine", "--preset-dir", "presets",
                cwd=tmp_path)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert "untuned" in proc.stdout and "tuned" in proc.stdout
    preset = tmp_path / "presets" / "controller" / "mine.yaml"
    assert preset.is_file() and "case_overrides" in preset.read_text()
    run = msev("run", *SMALL, f"hydra.searchpath=[file://{tmp_path / 'presets'}]",
               "controller=mine", "cases=[pid]", "hydra.run.dir=out", cwd=tmp_path)  # fmt: skip
    assert run.returncode == 0, run.stderr
    tuned = read_log(tmp_path / "out" / "log.h5").config["controller"]["case_overrides"]["pid"]
    assert set(tuned) == {"du_max", "pid"} and tuned["pid"]["kp"] > 0


def test_bad_tune_arguments_are_one_line(tmp_path, msev):
    for args, text in ((["magic"], "unknown case 'magic'"), (["open_loop"], "nothing to tune"),
                       (["pid", "--trials", "0"], "--trials 0")):  # fmt: skip
        proc = msev("tune", *args, *SMALL, "--storage", "s.db", cwd=tmp_path)
        assert proc.returncode != 0 and text in proc.stderr, proc.stderr
        assert len(proc.stderr.strip().splitlines()) == 1, proc.stderr
