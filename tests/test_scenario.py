"""Scenario files: loading, overrides, validation."""

import math

import pytest

from footplace.errors import ConfigError, FootplaceError, ScenarioError, UnknownNameError
from footplace.experiments import Scenario, list_scenarios, load_scenario, parse_override


def test_the_paper_cases_are_shipped():
    assert {"case1", "case2", "case3", "case4"} <= set(list_scenarios())
    case3 = load_scenario("case3")
    assert case3.model.com_height == pytest.approx(1.32) and case3.walker.com_height == pytest.approx(1.2)
    assert load_scenario("case4").sensor.com_position_bias == pytest.approx(-0.01)
    assert math.isinf(load_scenario("case1").sensor.snr_db)


def test_overrides_change_any_field_and_parse_toml_values():
    s = load_scenario("case2").with_overrides(["walker.com_height=0.9", "sensor.snr_db=inf", "seed=7"])
    assert s.walker.com_height == 0.9 and math.isinf(s.sensor.snr_db) and s.seed == 7
    assert parse_override("command.velocities=[0.2, 0.8]") == ("command.velocities", [0.2, 0.8])


@pytest.mark.parametrize(
    "assignment, field",
    [
        ("walker.com_height=0", "walker.com_height"),
        ("walker.com_height=-1.2", "walker.com_height"),
        ("walker.step_time=0", "walker.step_time"),
        ("walker.dt=-0.001", "walker.dt"),
        ("walker.dt=0.0007", "walker.dt"),
        ("walker.steps=0", "walker.steps"),
        ("model.com_height=nan", "model.com_height"),
        ("sensor.lowpass_time_constant=-0.01", "sensor.lowpass_time_constant"),
        ("sensor.com_position_bias=inf", "sensor.com_position_bias"),
        ("walker.com_height='tall'", "walker.com_height"),
        ("disturbance.record_loss_probability=1.5", "disturbance.record_loss_probability"),
    ],
)
def test_invalid_values_name_the_field_and_value(assignment, field):
    with pytest.raises(ConfigError) as info:
        load_scenario("case2").with_overrides([assignment])
    assert info.value.field == field
    assert field in str(info.value)


def test_unknown_keys_and_names_are_rejected():
    with pytest.raises(UnknownNameError, match="walker.height"):
        load_scenario("case2").with_overrides(["walker.height=1"])
    with pytest.raises(UnknownNameError, match="sensors"):
        Scenario.from_dict({"sensors": {}})
    with pytest.raises(UnknownNameError, match="case9"):
        load_scenario("case9")
    with pytest.raises(ConfigError):
        load_scenario("case2").with_overrides(["no-equals-sign"])


def test_malformed_and_missing_files(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[walker\ncom_height = 1.2\n")
    with pytest.raises(ScenarioError, match="malformed TOML"):
        load_scenario(bad)
    with pytest.raises(ScenarioError, match="cannot read"):
        load_scenario(tmp_path / "missing.toml")
    assert issubclass(ScenarioError, FootplaceError)


def test_a_file_round_trips(tmp_path):
    path = tmp_path / "mine.toml"
    path.write_text("seed = 5\n[walker]\ncom_height = 0.9\nsteps = 20\n[sensor]\nsnr_db = 60.0\n")
    s = load_scenario(path)
    assert s.name == "mine" and s.seed == 5 and s.walker.com_height == 0.9 and s.walker.steps == 20
    assert Scenario.from_dict(s.to_dict()) == s


def test_command_schedules():
    s = load_scenario("case1").with_overrides(
        ['command.kind="steps"', "command.times=[0.0, 10.0]", "command.velocities=[0.2, 0.8]"]
    )
    assert list(s.command.targets([5.0, 10.0, 15.0], 0.5)) == [0.2, 0.8, 0.8]
    with pytest.raises(ConfigError, match="command.times"):
        load_scenario("case1").with_overrides(
            ['command.kind="ramp"', "command.times=[1.0]", "command.velocities=[0.2]"]
        )
