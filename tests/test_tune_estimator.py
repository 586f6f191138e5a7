"""msev tune --estimator (issue 22 §4: the estimator's tracking options are part of the adaptive
laws' tuning space): opt-in, only for the cases that identify their model online (``mv`` then
becomes tunable), a study of its own, a preset whose ``case_overrides`` carry the case's
``estimator`` and that msev run takes; without it, the space and the study of every default
experiment are what they were; a bad option is refused in one line before any work."""

import optuna
import pytest
import yaml

from msev_cli import tune
from msev_cli.cache import content_key
from msev_cli.controllers import case, case_names, make_controller
from msev_cli.controllers.self_tuning import ESTIMATOR_SEARCH
from msev_cli.errors import ConfigError, MsevError
from msev_cli.log import read_log

SMALL = ["plant=armax", "model.order=2", "samples=300", "controller.du_max=null",
         "controller.W=1.0", "controller.S=0.0", "controller.U=0.5"]  # fmt: skip

#: The cases that identify their model online, whose estimator --estimator searches.
ONLINE = ("adaptive", "lqg", "gmv", "mv")

GAP, BOUND, RESET = (ESTIMATOR_SEARCH[k][1] for k in ("forgetting", "max_trace", "reset_trace"))


def test_the_estimator_is_searched_on_request_and_only_for_the_cases_that_adapt():
    assert tune.estimator_cases() == ONLINE
    assert GAP == ("log", 1e-4, 5e-2)  # 1 - lambda: memories of 10^4 to 20 samples
    every = ["reset_trace", "forgetting", "max_trace"]  # any order: the declared one
    for name in case_names():
        law, spec = case(name)
        if name in ONLINE:
            own = {} if name == "mv" else tune.search_space(name)  # mv: nothing of its own
            assert list(tune.search_space(name, ["forgetting"]).items()) == [
                *own.items(),
                ("forgetting_gap", GAP),
            ], name
            assert list(tune.search_space(name, every).items()) == [
                *own.items(),
                ("forgetting_gap", GAP),
                ("max_trace", BOUND),
                ("reset_trace", RESET),
            ], name
        elif name == "open_loop":  # applies no correction: nothing to tune, estimator or not
            with pytest.raises(MsevError, match="'open_loop' has nothing to tune"):
                tune.search_space(name, ["forgetting"])
        else:  # fixed, lqg_fixed, gmv_fixed, pid: no model identified online
            with pytest.raises(MsevError, match=f"'{name}' does not identify a model online"):
                tune.search_space(name, ["forgetting"])
        if name not in ("mv", "open_loop"):  # the default space: the law's own, no estimator
            default = tune.search_space(name)
            assert not set(default) & {p for p, _ in ESTIMATOR_SEARCH.values()}, name
            assert list(default) == [k for k in law.tuning.space if spec.options.get(k) is None]
    with pytest.raises(MsevError, match=r"'mv' has nothing to tune but its estimator \(--est"):
        tune.search_space("mv")
    with pytest.raises(ConfigError, match="'forgetfulness': is not an estimator option"):
        tune.search_space("adaptive", ["forgetfulness"])


def test_the_estimators_search_values_are_the_cases_estimator_override(compose):
    from msev_cli.controllers import registry

    params = {"w": 0.04, "c": 0.5, "forgetting_gap": 0.02, "max_trace": 5.0, "reset_trace": 0.1}
    entry = tune.overrides_of("adaptive", params)
    assert entry == {"W": 0.04, "U": 1.0, "S": pytest.approx(0.1),
                     "estimator": {"forgetting": pytest.approx(0.98), "max_trace": 5.0,
                                   "reset_trace": 0.1}}  # fmt: skip
    assert tune.overrides_of("mv", {"forgetting_gap": 0.01}) == {
        "estimator": {"forgetting": pytest.approx(0.99)}
    }
    assert "estimator" not in tune.overrides_of("adaptive", {"w": 0.04, "c": 0.5})
    section = {**compose(*SMALL)["controller"], "case_overrides": {"adaptive": entry}}
    assert registry.validate(section, 2)["case_overrides"]["adaptive"]["estimator"] == {
        "forgetting": pytest.approx(0.98), "max_trace": 5.0, "reset_trace": 0.1
    }  # fmt: skip
    # the untuned point is the estimator as the case runs it: off (clipped to the range's end
    # nearest to off), the model's, or the case's own
    every = ["forgetting", "max_trace", "reset_trace"]
    off = tune.default_params("mv", compose(*SMALL), every)
    assert off == {"forgetting_gap": GAP[1], "max_trace": BOUND[2], "reset_trace": RESET[1]}
    model = compose(*SMALL, "model.forgetting=0.98", "model.max_trace=50")
    assert tune.default_params("gmv", model, every) == pytest.approx(
        {"lam": 0.1, "forgetting_gap": 0.02, "max_trace": 50.0, "reset_trace": RESET[1]}
    )
    own = compose(*SMALL, "model.forgetting=0.98",
                  "+controller.case_overrides.adaptive.estimator.forgetting=0.995")  # fmt: skip
    assert tune.default_params("adaptive", own, ["forgetting"])["forgetting_gap"] == pytest.approx(
        0.005
    )
    assert tune.default_params("lqg", own, ["forgetting"])["forgetting_gap"] == pytest.approx(0.02)


def _experiment_before(name, config, seeds):
    """:func:`msev_cli.tune.experiment` as it was before the estimator's opt-in (commit d8667ec),
    written out: what the name of a default study hashes."""
    law, spec = case(name)
    space = {k: v for k, v in law.tuning.space.items() if spec.options.get(k) is None}
    tuned = law.tuning.overrides({k: low for k, (_, low, _) in space.items()})
    cfg = {k: v for k, v in config.items() if k not in ("seed", "cases", "progress", "cache_dir")}
    cfg["controller"] = {k: v for k, v in config["controller"].items()
                         if k not in ("case_overrides", "front") and k not in tuned}  # fmt: skip
    return {"case": name, "objective": tune.OBJECTIVE, "seeds": list(seeds),
            "space": {k: list(v) for k, v in space.items()}, "config": cfg,
            "sampler_seed": 0}  # fmt: skip


def test_a_default_study_keeps_its_name_and_the_estimators_is_another(compose):
    default = compose()  # the default experiment, controller=aerosonde: the shipped preset
    assert default["controller"]["case_overrides"]["lqg"]  # its tuned weights, valid
    seeds = [0, 1, 2, 3, 4]
    for name in ("adaptive", "fixed", "lqg", "lqg_fixed", "gmv", "gmv_fixed", "pid"):
        before = _experiment_before(name, default, seeds)
        assert tune.experiment(name, default, seeds) == before, name
        assert tune.study_name(name, default, seeds) == (
            f"{name}-aerosonde-{content_key(before)[:12]}"
        )
    cfg = compose(*SMALL)
    plain = tune.study_name("adaptive", cfg, [0])
    names = {plain, tune.study_name("adaptive", cfg, [0], estimator=["forgetting"]),
             tune.study_name("adaptive", cfg, [0], estimator=["forgetting", "max_trace"]),
             tune.study_name("adaptive", cfg, [0], estimator=["max_trace"])}  # fmt: skip
    assert len(names) == 4 and all(n.startswith("adaptive-armax-") for n in names)
    assert tune.study_name("adaptive", cfg, [0], estimator=["max_trace", "forgetting"]) == (
        tune.study_name("adaptive", cfg, [0], estimator=["forgetting", "max_trace"])
    )
    # the trial sets the case's estimator as a whole: controller.estimator is not the experiment
    searched = tune.experiment("adaptive", cfg, [0], estimator=["forgetting"])
    assert "estimator" not in searched["config"]["controller"]
    assert "estimator" in tune.experiment("adaptive", cfg, [0])["config"]["controller"]


def test_a_tuning_with_the_estimator_writes_a_preset_that_msev_run_takes(tmp_path, msev, compose):
    args = ["tune", "adaptive", "mv", *SMALL, "--estimator", "forgetting", "--trials", "3",
            "--seeds", "0", "--jobs", "1", "--storage", "s.db", "--preset", "est",
            "--preset-dir", "presets"]  # fmt: skip
    proc = msev(*args, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    cfg = compose(*SMALL)
    for name, line in zip(("adaptive", "mv"), proc.stdout.splitlines(), strict=False):
        study = tune.study_name(name, cfg, [0], estimator=["forgetting"])
        assert f"of study {study} " in line, line
        trials = optuna.load_study(study_name=study, storage=f"sqlite:///{tmp_path / 's.db'}")
        assert len(trials.trials) == 3 and all("forgetting_gap" in t.params for t in trials.trials)
    text = (tmp_path / "presets" / "controller" / "est.yaml").read_text()
    assert "--estimator forgetting" in text.splitlines()[0]
    preset = yaml.safe_load(text)
    for name in ("adaptive", "mv"):
        forgetting = preset["case_overrides"][name]["estimator"]["forgetting"]
        assert 1 - GAP[2] <= forgetting <= 1 - GAP[1], name
    assert set(preset["case_overrides"]["mv"]) == {"estimator"}  # nothing else to tune
    assert {"W", "U", "S", "estimator"} == set(preset["case_overrides"]["adaptive"])
    assert preset["estimator"] == {"forgetting": None, "max_trace": None, "reset_trace": None}
    run = msev("run", *SMALL, f"hydra.searchpath=[file://{tmp_path / 'presets'}]",
               "controller=est", "cases=[adaptive,mv,lqg]", "hydra.run.dir=out",
               cwd=tmp_path)  # fmt: skip
    assert run.returncode == 0, run.stderr
    logged = read_log(tmp_path / "out" / "log.h5").config
    for name in ("adaptive", "mv"):
        chosen = preset["case_overrides"][name]["estimator"]["forgetting"]
        assert logged["controller"]["case_overrides"][name]["estimator"]["forgetting"] == chosen
        assert make_controller(name, logged).estimator.forgetting == chosen  # what the case ran
    assert make_controller("lqg", logged).estimator.forgetting == 1.0  # untuned: the model's


def test_a_bad_estimator_option_is_refused_in_one_line_before_any_work(tmp_path, capsys):
    from msev_cli.cli import main

    storage = tmp_path / "s.db"
    for cases, value, text in (
        (["adaptive"], "forgetfulness", "argument --estimator: 'forgetfulness': is not an "
         "estimator option that msev tune searches (forgetting, max_trace, reset_trace); did you "
         "mean forgetting?"),
        (["adaptive"], ",", "argument --estimator: ',': name one or more of the options "
         "forgetting, max_trace, reset_trace"),
        (["adaptive", "pid"], "forgetting", "--estimator forgetting: case 'pid' does not identify "
         "a model online, so it has no estimator to tune (the cases that do: adaptive, lqg, gmv, "
         "mv)"),
        (["adaptive", "open_loop"], "forgetting", "case 'open_loop' has nothing to tune"),
        (["mv"], None, "case 'mv' has nothing to tune but its estimator (--estimator)"),
    ):  # fmt: skip
        flag = [] if value is None else ["--estimator", value]
        code = main(["tune", *cases, *SMALL, *flag, "--trials", "1", "--jobs", "1",
                     "--storage", str(storage)])  # fmt: skip
        err = capsys.readouterr().err
        assert code == 2 and len(err.strip().splitlines()) == 1, err
        assert text in err, err
    assert not storage.exists()  # refused before any tuning, the first case's too
