import pytest
from pydantic import ValidationError

from agents.config import AgentConfig
from agents.config.loading import ConfigError, load_config


def test_defaults_load(tmp_path):
    p = tmp_path / "a.toml"
    p.write_text('robot_id = "r5"\nrole = "leader"\n[watchdog]\ntimeout_s = 0.3\n')
    cfg = load_config(p, AgentConfig)
    assert cfg.robot_id == "r5" and cfg.watchdog.timeout_s == 0.3 and cfg.loop_hz == 25.0


def test_unknown_key_names_file_key_and_allowed_keys(tmp_path):
    p = tmp_path / "a.toml"
    p.write_text("[watchdog]\ntimeout = 0.3\n")
    with pytest.raises(ConfigError) as err:
        load_config(p, AgentConfig)
    msg = str(err.value)
    assert str(p) in msg and "watchdog.timeout" in msg and "sensor_timeout_s" in msg and "timeout_s" in msg


def test_bad_enum_value_names_allowed_values(tmp_path):
    p = tmp_path / "a.toml"
    p.write_text('role = "captain"\n')
    with pytest.raises(ConfigError) as err:
        load_config(p, AgentConfig)
    assert "role" in str(err.value) and "leader" in str(err.value) and "follower" in str(err.value)


def test_out_of_range_value(tmp_path):
    p = tmp_path / "a.toml"
    p.write_text("[watchdog]\ntimeout_s = -1\n")
    with pytest.raises(ConfigError, match="watchdog.timeout_s"):
        load_config(p, AgentConfig)


def test_missing_file_and_bad_toml(tmp_path):
    with pytest.raises(ConfigError, match="not found"):
        load_config(tmp_path / "none.toml", AgentConfig)
    p = tmp_path / "bad.toml"
    p.write_text("robot_id = \n")
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_config(p, AgentConfig)


def test_config_is_frozen():
    cfg = AgentConfig()
    with pytest.raises(ValidationError):
        cfg.robot_id = "x"


def test_unknown_controller_and_driver_names_list_the_known_ones(tmp_path):
    p = tmp_path / "a.toml"
    p.write_text('[control]\ntrack = "magic"\n[driver]\nname = "warp"\n')
    with pytest.raises(ConfigError) as err:
        load_config(p, AgentConfig)
    msg = str(err.value)
    assert "control.track" in msg and "slot_pursuit" in msg
    assert "driver.name" in msg and "known: mavlink, parts, sim" in msg
