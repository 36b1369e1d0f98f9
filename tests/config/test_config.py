"""The configuration refuses bad files with a message naming the file, the key path and the rule."""

import dataclasses

import pytest

from config import ConfigError, load_config


def write(tmp_path, text):
    path = tmp_path / "user.yaml"
    path.write_text(text)
    return path


def test_defaults_are_complete_and_frozen():
    config = load_config()
    assert config.cable.length_m == 3.0
    assert (config.camera.width_px, config.camera.height_px) == (1032, 772)
    with pytest.raises(dataclasses.FrozenInstanceError):
        config.cable.length_m = 1.0


def test_user_file_overrides_only_what_it_names(tmp_path):
    config = load_config(write(tmp_path, "cable:\n  length_m: 2.5\n"))
    assert config.cable.length_m == 2.5
    assert config.cable.segments == load_config().cable.segments


@pytest.mark.parametrize(
    "text, key_path, rule",
    [
        ("cable:\n  lenght_m: 2\n", "cable.lenght_m", "known key"),
        ("cable:\n  length_m: 20\n", "cable.length_m", "[0.2, 6.0]"),
        ("cable:\n  segments: 10.5\n", "cable.segments", "expected an integer, got 10.5"),
        ("session:\n  tree: 3\n", "session.tree", "expected a string, got 3"),
        ("appearance:\n  texture: plaid\n", "appearance.texture", "smooth"),
        ("robot:\n  left_base_m: [1]\n", "robot.left_base_m", "2 numbers"),
        ("yumi:\n  adapters_m: [[0.3, -0.2], [0.1]]\n", "yumi.adapters_m[1]", "2 numbers"),
        ("yumi:\n  adapters_m: 0.3\n", "yumi.adapters_m", "a list"),
        ("camera: 3\n", "camera", "mapping"),
        ("session:\n  max_minutes: .nan\n", "session.max_minutes", "finite"),
        ("robot:\n  speed_m_per_s: .inf\n", "robot.speed_m_per_s", "finite"),
        ("yumi:\n  adapters_m: [[0.3, .nan]]\n", "yumi.adapters_m[0][1]", "finite"),
        ("nonsense:\n  a: 1\n", "nonsense", "known key"),
    ],
)
def test_bad_value_names_file_key_and_rule(tmp_path, text, key_path, rule):
    path = write(tmp_path, text)
    with pytest.raises(ConfigError) as caught:
        load_config(path)
    message = str(caught.value)
    assert str(path) in message and f"{key_path}:" in message and rule in message
    assert caught.value.key_path == key_path


def test_missing_and_malformed_files_are_named(tmp_path):
    with pytest.raises(ConfigError, match="nope.yaml"):
        load_config(tmp_path / "nope.yaml")
    with pytest.raises(ConfigError, match="valid YAML"):
        load_config(write(tmp_path, "cable: [1,\n"))
    binary = tmp_path / "binary.yaml"
    binary.write_bytes(b"\xff\xfe\x00cable: 1")
    with pytest.raises(ConfigError, match=r"binary\.yaml: <file>: expected a UTF-8 text file"):
        load_config(binary)


def test_in_code_overrides_are_checked_too():
    with pytest.raises(ConfigError, match="overrides: robot.speed_m_per_s"):
        load_config(overrides={"robot": {"speed_m_per_s": 2.0}})
