"""Settings as data: Table 6 of the paper, feature names, bad names."""
import dataclasses

import pytest

from whipple_rl.settings import SETTINGS, Settings, feature_names, get_settings


def test_table6_rows():
    rows = {name: (s.yaw_unit_vector, s.preview_spacing, s.distance, s.reward_shape, s.chi1, s.algorithm)
            for name, s in SETTINGS.items()}
    assert rows == {
        "prop": (True, "velocity", "rear", "linear", 1.0, "SAC"),
        "alt1": (False, "velocity", "rear", "linear", 1.0, "SAC"),
        "alt2": (True, 2.0, "rear", "linear", 1.0, "SAC"),
        "alt3": (True, "velocity", "front", "linear", 1.0, "SAC"),
        "alt4": (True, "velocity", "rear", "gaussian", 1.0, "SAC"),
        "alt5": (True, "velocity", "rear", "linear", 0.5, "SAC"),
    }
    # each alternative differs from prop in exactly one parameter
    prop = dataclasses.asdict(SETTINGS["prop"])
    for name, s in SETTINGS.items():
        diff = {k for k, v in dataclasses.asdict(s).items() if prop[k] != v and k != "name"}
        assert len(diff) == (0 if name == "prop" else 1), (name, diff)


def test_frozen_and_chi2():
    s = get_settings("alt5")
    assert s.chi2 == pytest.approx(0.5)
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.chi1 = 1.0  # type: ignore[misc]


def test_feature_names_order_and_sizes():
    names = feature_names("prop")
    assert names == ["x_P", "y_P", "yaw_x", "yaw_y", "roll", "steer", "theta_R", "theta_F", "roll_rate",
                     "steer_rate", "theta_F_rate", "t_P0", "t_P1", "t_P2", "t_P3", "t_P4"]
    assert feature_names("alt1")[:3] == ["x_P", "y_P", "yaw"] and len(feature_names("alt1")) == 15
    assert {name: s.n_obs for name, s in SETTINGS.items()} == {
        "prop": 16, "alt1": 15, "alt2": 16, "alt3": 16, "alt4": 16, "alt5": 16}


def test_unknown_settings_lists_valid_names():
    with pytest.raises(ValueError) as info:
        get_settings("alt9")
    msg = str(info.value)
    assert "alt9" in msg and all(name in msg for name in SETTINGS)
    assert get_settings(SETTINGS["alt2"]) is SETTINGS["alt2"]


@pytest.mark.parametrize("kwargs", [dict(preview_spacing=-1.0), dict(preview_spacing="time"),
                                    dict(distance="middle"), dict(reward_shape="cubic"), dict(chi1=1.5)])
def test_bad_fields(kwargs):
    with pytest.raises(ValueError):
        Settings("x", **kwargs)
