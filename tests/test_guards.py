"""Issue 23 §5-6: bounded and guarded inputs, and errors that say what to do.

Every command refuses a configuration in one line with exit status 2; the horizon is bounded by
the run's length and by the nominal search's cost; an unknown key gets the closest known keys,
Hydra's ``+`` prefix where adding the key is valid, or the plant (any group option) that has it.
"""

import time

import pytest

from msev_cli.errors import ConfigError

# The new names are imported inside the tests, so that each test fails on its own without them.


def one_line(proc, code=2):
    """The one line of stderr of a refused command, after checking it and the exit status."""
    err = proc.stderr.strip()
    assert proc.returncode == code, proc.stderr
    assert "\n" not in err and "Traceback" not in err, err
    return err


def problem(*overrides):
    """The one-line refusal of ``msev run OVERRIDES`` (what it prints after ``msev: ``)."""
    from msev_cli.cli.compose import prevalidate

    return prevalidate(list(overrides))


# --------------------------------------------------------------------------------------------
# 1. one line, exit status 2, from every command


def test_run_refuses_a_plus_on_a_key_that_has_a_value_in_one_line(tmp_path, msev):
    # Hydra's own message was three lines and the exit status 1
    err = one_line(msev("run", "+horizon=3", "hydra.run.dir=out", cwd=tmp_path))
    assert err == ("msev: invalid config: horizon=3: is in the configuration already; drop the + "
                   "(horizon=3), or replace it: ++horizon=3")  # fmt: skip
    assert not (tmp_path / "out").exists()


def test_tune_refuses_a_bad_key_or_value_in_one_line_as_run_does(tmp_path, msev):
    # was Hydra's 64-line traceback, exit status 1
    typo = one_line(msev("tune", "adaptive", "horizn=3", "--trials", "1", cwd=tmp_path))
    run = one_line(msev("run", "horizn=3", cwd=tmp_path))
    assert typo == run and typo.startswith("msev: invalid config: horizn=3: ")
    # was exit status 1
    bad = one_line(msev("tune", "adaptive", "model.order=0", "--trials", "1", cwd=tmp_path))
    assert bad == "msev: invalid config: model.order=0: must be an integer >= 1"
    sweep = one_line(msev("tune", "adaptive", "seed=1,2", cwd=tmp_path))
    assert "seed" in sweep and "not a sweep" in sweep
    assert not (tmp_path / "runs").exists()


def test_tune_and_report_refuse_their_arguments_in_one_line(tmp_path, msev):
    # argparse printed the usage (3-4 lines) before the message
    err = one_line(msev("tune", "adaptive", "--trils", "3", cwd=tmp_path))
    assert "unrecognized arguments: --trils 3" in err and "did you mean --trials?" in err
    err = one_line(msev("report", str(tmp_path), "--formt", "png", cwd=tmp_path))
    assert "did you mean --format" in err and "(msev report --help)" in err
    # was exit status 1
    err = one_line(msev("report", str(tmp_path), "--format", "pgn", cwd=tmp_path))
    assert err == ("msev: invalid argument: --format pgn: must be one or more of png, pdf, svg; "
                   "did you mean png?")  # fmt: skip


def test_rerun_refuses_a_stored_configuration_in_one_line_with_the_hints(tmp_path, msev, compose):
    from msev_cli.log import write_failed_log

    cfg = compose("plant=armax", "samples=20", "model.order=2")
    typo = {k: v for k, v in cfg.items() if k != "horizon"} | {"horizn": 4}
    write_failed_log(tmp_path / "typo" / "log.h5", typo, "x")
    err = one_line(msev("rerun", "typo", cwd=tmp_path))
    assert "stored invalid config: horizn=4: unknown key; did you mean horizon?" in err
    # an older log whose horizon the run cannot predict (it ran before: exit status 0)
    long = compose("trajectory=short", "samples=20", "cases=[open_loop]", "cache_dir=null")
    write_failed_log(tmp_path / "long" / "log.h5", {**long, "horizon": 50}, "x")
    err = one_line(msev("rerun", "long", cwd=tmp_path))
    assert "stored invalid config: horizon=50: must be <= samples = 20" in err
    assert not (tmp_path / "long-rerun").exists()


def test_a_config_error_raised_by_a_command_exits_with_status_2(monkeypatch, capsys):
    import msev_cli.cli as cli

    def refuse(args):
        raise ConfigError("horizon", 0, "must be an integer >= 1")

    monkeypatch.setattr(cli, "cmd_rerun", refuse)  # was exit status 1, as for a failed run
    assert cli.main(["rerun", "x"]) == 2
    assert capsys.readouterr().err == "msev: invalid config: horizon=0: must be an integer >= 1\n"


# --------------------------------------------------------------------------------------------
# 2. the horizon: no longer than the run, and a search that ends


def test_the_horizon_is_at_most_the_runs_samples(compose):
    assert compose("trajectory=short", "horizon=160")["horizon"] == 160  # its 160 samples
    with pytest.raises(ConfigError) as err:
        compose("trajectory=short", "horizon=161")
    assert err.value.key == "horizon"
    assert err.value.rule.startswith("must be <= the trajectory's samples = 160")
    with pytest.raises(ConfigError) as err:
        compose("samples=3")  # the default horizon, 4
    assert err.value.key == "horizon" and "must be <= samples = 3" in err.value.rule
    # a plant without the nominal search does not read the horizon
    assert compose("plant=armax", "horizon=100000")["horizon"] == 100000


def test_compute_nominal_refuses_a_horizon_longer_than_its_samples(aerosonde):
    from msev_cli.plant.aircraft.nominal import compute_nominal
    from msev_cli.trajectory import load

    with pytest.raises(ConfigError) as err:
        compute_nominal(aerosonde, load("short"), 0.5, 10, 11)
    assert err.value.key == "horizon" and "<= samples = 10" in err.value.rule


def test_msev_run_with_a_huge_horizon_stops_at_once_naming_it(tmp_path, msev):
    # the horizon=100000: it ran for minutes without a line of output
    start = time.perf_counter()
    err = one_line(msev("run", "horizon=100000", "hydra.run.dir=out", cwd=tmp_path, timeout=60))
    assert time.perf_counter() - start < 30
    assert err.startswith("msev: invalid config: horizon=100000: must be <= the trajectory's "
                          "samples = 1200")  # fmt: skip
    assert not (tmp_path / "out").exists()


def test_a_search_beyond_the_cost_bound_is_refused_naming_horizon(compose):
    with pytest.raises(ConfigError) as err:
        compose("samples=20000", "horizon=1000")  # about 1.5 h of search
    assert err.value.key == "horizon" and "the nominal search would take about" in err.value.rule
    assert "more than the bound of 30 min" in err.value.rule
    from msev_cli.nominal.settings import MAX_SEARCH_SECONDS

    # every shipped experiment stays far below the bound
    for overrides in ([], ["horizon=20"], ["nominal.method=nelder-mead", "horizon=20"],
                      ["plant=jsbsim"], ["plant=jsbsim", "horizon=20"],
                      ["plant=jsbsim", "plant.aircraft=f16", "horizon=20"]):  # fmt: skip
        assert _search_seconds(compose(*overrides)) < MAX_SEARCH_SECONDS / 5, overrides
    assert compose("horizon=1200")["horizon"] == 1200  # the longest horizon of the paper's run


def _search_seconds(cfg):
    """The nominal search's estimated seconds at the cost the plant kind declares."""
    from msev_cli.nominal.settings import search_seconds
    from msev_cli.plant import kind_module

    return search_seconds(cfg, kind_module(cfg["plant"]["kind"]).prediction_cost(cfg))


def test_the_cost_estimate_is_that_of_a_measured_search(compose, aerosonde):
    from msev_cli.plant.aircraft.nominal import run_search
    from msev_cli.trajectory import Trajectory

    cfg = compose("trajectory=short", "samples=40", "horizon=40", "cache_dir=null")
    traj = Trajectory.from_config(cfg["trajectory"])
    run_search(aerosonde, traj, cfg["T"], 2, 2, cfg["nominal"])  # the compiled kernels loaded
    start = time.process_time()
    run_search(aerosonde, traj, cfg["T"], 40, 40, cfg["nominal"])
    spent = time.process_time() - start
    assert 0.33 < _search_seconds(cfg) / spent < 3.0, (_search_seconds(cfg), spent)


# --------------------------------------------------------------------------------------------
# 3. did you mean, and Hydra's + prefix where it applies


@pytest.mark.parametrize(
    ("override", "hint"),
    [
        ("horizn=3", "did you mean horizon?"),
        ("model.ordr=2", "did you mean model.order?"),
        ("nominal.methd=secant", "did you mean nominal.method?"),
        ("controller.case_overides.fixed.U=1", "did you mean controller.case_overrides.fixed.U?"),
        ("+horizn=3", "did you mean horizon?"),  # added, then refused by the schema
        ("+model.ordr=2", "did you mean model.order?"),
        ("+nominal.methd=secant", "did you mean nominal.method?"),
        ("plant=aerosnde", "did you mean plant=aerosonde?"),
    ],
)
def test_an_unknown_key_gets_the_closest_known_keys(override, hint):
    line = problem(override)
    assert line.startswith(f"invalid config: {override.lstrip('+').split('=')[0]}")
    assert hint in line and "\n" not in line


def test_a_key_that_may_be_added_gets_the_plus_prefix_and_others_do_not(compose):
    line = problem("plant=armax", "controller.case_overrides.fixed.U=100")
    assert line == ("invalid config: controller.case_overrides.fixed.U=100: not in the defaults of "
                    "this configuration; Hydra's + prefix adds it: "
                    "+controller.case_overrides.fixed.U=100")  # fmt: skip
    # ... and so it does
    cfg = compose("plant=armax", "+controller.case_overrides.fixed.U=100")
    assert cfg["controller"]["case_overrides"]["fixed"] == {"U": 100.0}
    # a key that no law has is not to be added: the law's keys instead
    line = problem("controller.case_overrides.adaptive.Q=5")
    assert "+" not in line and "is not a key of the msev law (S, U, W," in line
    for override in ("horizn=3", "plant.mas=3"):
        assert "+" not in problem(override)
    # a group outside the defaults list, and one inside it
    assert problem("experiment=paper").endswith("Hydra's + prefix adds it: +experiment=paper")
    assert problem("+plant=armax").endswith("drop the +: plant=armax")


# --------------------------------------------------------------------------------------------
# 4. a key of another plant


def test_a_key_of_another_plant_names_the_plant_to_add(tmp_path, msev):
    err = one_line(msev("run", "plant.aircraft=f16", cwd=tmp_path))
    assert err == ("msev: invalid config: plant.aircraft='f16': plant.aircraft is a key of "
                   "plant=jsbsim; add plant=jsbsim")  # fmt: skip
    assert problem("mismatch.fuel_burn=false").endswith(  # plant=jsbsim's, at the root
        "mismatch.fuel_burn is a key of plant=jsbsim; add plant=jsbsim"
    )
    assert "is a key of plant=jsbsim; add plant=jsbsim" in problem("+plant.aircraft=f16")
    assert problem("plant.excitation_std=0").endswith(
        "is a key of plant=armax, plant=armax_nmp; add one of them"
    )
    assert problem("paper.run=turbulence").endswith("add +experiment=paper")


def test_which_plant_has_a_key_is_read_from_the_config_files(repo_root):
    import yaml

    from msev_cli.cli.compose import key_owners

    for path in sorted((repo_root / "conf" / "plant").glob("*.yaml")):
        text = path.read_text(encoding="utf-8")
        data = yaml.safe_load(text)
        plant = data["plant"] if "@package _global_" in text.split("\n", 1)[0] else data
        for key in plant:
            assert f"plant={path.stem}" in key_owners(f"plant.{key}"), (path.stem, key)
    assert key_owners("plant.aircraft") == ["plant=jsbsim"]
    assert key_owners("plant.no_such_key") == []


# --------------------------------------------------------------------------------------------
# 5. --seeds


def test_a_reversed_seed_range_is_named_as_such(tmp_path, msev):
    # was "seeds are integers >= 0", after the usage
    err = one_line(msev("tune", "adaptive", "--seeds", "5-1", cwd=tmp_path))
    assert "'5-1': the range 5-1 is reversed (5 > 1), so it holds no seed; write 1-5" in err
    from msev_cli.cli.tune import _seeds

    assert _seeds("0-2,7") == [0, 1, 2, 7] and _seeds("3-3") == [3]
