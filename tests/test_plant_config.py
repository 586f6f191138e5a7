"""The plant config: loading, overrides, and clear messages for bad input."""

import numpy as np
import pytest
from omegaconf import OmegaConf

from msev_cli import state as st
from msev_cli.errors import ConfigError
from msev_cli.plant import Aircraft, load, load_config, validate
from msev_cli.plant.aircraft import params as layout


def test_load_default_plant():
    plant = load()
    assert isinstance(plant, Aircraft) and plant.name == "aerosonde"
    assert plant.saturation == 0.25 and plant.n_sub == 5 and plant.dt_sub == 0.1
    assert plant.config["integrator"] == "dop853"
    assert plant.params.shape == (layout.N_PARAMS,) and plant.params.dtype == np.float64
    cfg = load_config()
    assert cfg["kind"] == "aircraft" and cfg["mass_rate"] == 0.0 and cfg["torque"] is True
    # throttle_ref null -> the level trim throttle at airspeed_ref
    np.testing.assert_allclose(plant.throttle_ref, plant.trim(25.0, 100.0).throttle, rtol=1e-12)


def test_overrides_dotted_and_nested():
    plant = load("aerosonde", **{"thrust.rule": "fixed"}, lateral={"enabled": False}, mass=12.0)
    assert plant.params[layout.THRUST_RULE] == 0 and plant.params[layout.LAT_ON] == 0
    assert plant.params[layout.MASS] == 12.0
    assert plant.params[layout.K_PHI] == load().params[layout.K_PHI]  # the rest is kept


def test_validate_accepts_dictconfig_and_returns_the_plain_section_from_config_builds():
    section = OmegaConf.create(load_config())
    cfg = validate(section, T=0.25)
    assert type(cfg) is dict and cfg == load_config()
    plant = Aircraft.from_config(cfg, T=0.25)
    assert plant.n_sub == 3 and plant.config == cfg  # ceil(0.25 / 0.1)


def test_unknown_plant_is_named():
    with pytest.raises(ConfigError, match="plant=.*available"):
        load("no_such_plane")


@pytest.mark.parametrize(
    "override, key",
    [
        ({"mass": 0.0}, "plant.mass"),
        ({"mass": -3.0}, "plant.mass"),
        ({"inertia": {"Jxz": 2.0}}, "plant.inertia.Jxz"),
        ({"inertia": {"Jx": -0.1}}, "plant.inertia.Jx"),
        ({"inertia": {"Jy": 0.0}}, "plant.inertia.Jy"),
        ({"rho": 0.0}, "plant.rho"),
        ({"dt_sub": 0.0}, "plant.dt_sub"),
        ({"saturation": -0.25}, "plant.saturation"),
        ({"mass_min": 20.0}, "plant.mass_min"),
        ({"thrust": {"rule": "rocket"}}, "plant.thrust.rule"),
        ({"thrust": {"throttle_ref": 1.5}}, "plant.thrust.throttle_ref"),
        ({"lateral": {"enabled": "yes"}}, "plant.lateral.enabled"),
        ({"lateral": {"k_phi": float("nan")}}, "plant.lateral.k_phi"),
        ({"domain": {"max_theta_deg": 95.0}}, "plant.domain.max_theta_deg"),
        ({"mass_rat": -0.1}, "plant.mass_rat"),
        ({"aero": {"C_L_zero": 0.2}}, "plant.aero.C_L_zero"),
    ],
)
def test_bad_values_name_the_key(override, key):
    cfg = load_config("aerosonde", **override)
    with pytest.raises(ConfigError) as info:
        validate(cfg)
    assert info.value.key == key
    assert key in str(info.value)
    with pytest.raises(ConfigError) as info:  # the notebook entry point validates too
        load("aerosonde", **override)
    assert info.value.key == key


def test_the_true_plant_section_is_named_truth():
    from msev_cli.cli import compose_config
    from msev_cli.plant.aircraft.config import validate_aircraft
    from msev_cli.schema import validate as validate_run

    bad = load_config("aerosonde", mass=-1.0)
    with pytest.raises(ConfigError) as info:
        validate_aircraft(bad, key="truth")
    assert info.value.key == "truth.mass"
    heavy_min = load_config("aerosonde", mass_min=20.0)
    with pytest.raises(ConfigError, match=r"truth\.mass_min=20\.0: must be <= truth\.mass"):
        validate_aircraft(heavy_min, key="truth")
    # the run schema validates the truth section once, with its own key
    run = compose_config([])
    run["truth"] = bad
    with pytest.raises(ConfigError) as info:
        validate_run(run)
    assert info.value.key == "truth.mass"
    run["truth"] = load_config("aerosonde", mass=12.0)
    assert validate_run(run)["truth"] == run["truth"]


def test_inertia_message_says_positive_definite():
    with pytest.raises(ConfigError, match="positive definite"):
        load("aerosonde", inertia={"Jxz": 1.3})


def test_missing_key_is_named():
    cfg = load_config()
    del cfg["propeller"]["D"]
    with pytest.raises(ConfigError, match="plant.propeller.D"):
        validate(cfg)


def test_bad_sample_time():
    plant = load()
    x = plant.trim().x
    for T in (0.0, -0.5, float("nan")):
        with pytest.raises(ConfigError, match="sampling period") as info:
            plant.step(0.0, x, [0, 0, 0], T=T)
        assert info.value.key == "T"
    with pytest.raises(ConfigError) as info:
        plant.step(0.0, x, [0, 0, 0], T=0.005)  # dt_sub = 0.1 > T
    assert info.value.key == "plant.dt_sub"
    with pytest.raises(ConfigError) as info:
        validate(load_config(), T=0.005, T_key="controller.T")
    assert info.value.key == "plant.dt_sub"
    with pytest.raises(ConfigError) as info:
        validate(load_config(), T=0.0, T_key="controller.T")
    assert info.value.key == "controller.T"
    with pytest.raises(ConfigError) as info:
        load("aerosonde", T=-1.0)
    assert info.value.key == "T"
    with pytest.raises(ConfigError):
        plant.discretize(np.eye(2), np.ones((2, 1)), 0.0)


def test_bad_vector_shapes():
    plant = load()
    with pytest.raises(ValueError, match="x must have 12"):
        plant.derivatives(0.0, np.zeros(11), np.zeros(3))
    with pytest.raises(ValueError, match="u must have 3"):
        plant.derivatives(0.0, np.zeros(st.N_STATES), np.zeros(2))
