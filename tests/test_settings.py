"""Settings as data: Table 6 of the paper, the path-relative rel, feature names, mirror signs, bad names."""
import dataclasses

import pytest

from whipple_rl.settings import (PAPER_SETTINGS, SETTINGS, Settings, feature_names, get_settings, mirror_signs,
                                  mirror_signs_for)


def test_table6_rows():
    assert set(PAPER_SETTINGS) | {"rel", "relsharp", "relcurv", "relrate"} == set(SETTINGS)
    rows = {name: (s.yaw_unit_vector, s.preview_spacing, s.distance, s.reward_shape, s.chi1, s.algorithm,
                   s.observation) for name, s in SETTINGS.items() if name in PAPER_SETTINGS}
    assert rows == {
        "prop": (True, "velocity", "rear", "linear", 1.0, "SAC", "paper"),
        "alt1": (False, "velocity", "rear", "linear", 1.0, "SAC", "paper"),
        "alt2": (True, 2.0, "rear", "linear", 1.0, "SAC", "paper"),
        "alt3": (True, "velocity", "front", "linear", 1.0, "SAC", "paper"),
        "alt4": (True, "velocity", "rear", "gaussian", 1.0, "SAC", "paper"),
        "alt5": (True, "velocity", "rear", "linear", 0.5, "SAC", "paper"),
    }
    # each alternative (and rel) differs from prop in exactly one parameter; relsharp from rel in one,
    # relcurv from relsharp in one, relrate from relcurv in one
    prop = dataclasses.asdict(SETTINGS["prop"])
    rel = dataclasses.asdict(SETTINGS["rel"])
    relsharp = dataclasses.asdict(SETTINGS["relsharp"])
    assert {k for k, v in relsharp.items() if rel[k] != v} == {"name", "reward_shape"}
    assert {k for k, v in dataclasses.asdict(SETTINGS["relcurv"]).items() if relsharp[k] != v} == {
        "name", "curvature_ahead"}
    relcurv = dataclasses.asdict(SETTINGS["relcurv"])
    assert {k for k, v in dataclasses.asdict(SETTINGS["relrate"]).items() if relcurv[k] != v} == {
        "name", "roll_rate_weight"}
    for name, s in SETTINGS.items():
        if name in ("relsharp", "relcurv", "relrate"):
            continue
        diff = {k for k, v in dataclasses.asdict(s).items() if prop[k] != v and k != "name"}
        assert len(diff) == (0 if name == "prop" else 1), (name, diff)
    assert {k for k, v in dataclasses.asdict(SETTINGS["rel"]).items() if prop[k] != v} == {"name", "observation"}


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
        "prop": 16, "alt1": 15, "alt2": 16, "alt3": 16, "alt4": 16, "alt5": 16, "rel": 12, "relsharp": 12,
        "relcurv": 17, "relrate": 17}


def test_rel_feature_names_hold_no_global_pose():
    names = feature_names("rel")
    assert names == ["roll", "steer", "roll_rate", "steer_rate", "speed", "heading_error", "lateral_offset",
                     "t_P0", "t_P1", "t_P2", "t_P3", "t_P4"]
    assert not {"x_P", "y_P", "yaw", "yaw_x", "yaw_y", "theta_R", "theta_F", "theta_F_rate"} & set(names)
    # a relative Settings ignores yaw_unit_vector: the layout is the same either way
    assert feature_names(Settings("r", yaw_unit_vector=False, observation="relative")) == names


def test_relcurv_feature_names_and_mirror_signs():
    assert feature_names("relcurv") == feature_names("rel") + [f"kappa_P{i}" for i in range(5)]
    assert mirror_signs("relcurv") == mirror_signs("rel") + [-1.0] * 5   # a mirrored path turns the other way
    from whipple_rl.scenarios import sensor_std

    assert [sensor_std(n) for n in feature_names("relcurv")[12:]] == [0.0] * 5   # map data, not measured
    assert sensor_std("t_P0") > 0
    with pytest.raises(ValueError, match="curvature_ahead needs observation 'relative'"):
        Settings("p", curvature_ahead=True)
    with pytest.raises(ValueError, match="curvature_ahead must be True or False"):
        Settings("r", observation="relative", curvature_ahead="yes")


def test_mirror_signs():
    signs = dict(zip(feature_names("rel"), mirror_signs("rel")))
    assert signs.pop("speed") == 1.0 and set(signs.values()) == {-1.0}
    prop = dict(zip(feature_names("prop"), mirror_signs("prop")))
    assert [n for n, v in prop.items() if v == 1.0] == ["x_P", "yaw_x", "theta_R", "theta_F", "theta_F_rate"]
    with pytest.raises(ValueError, match="my_feature"):
        mirror_signs_for(["roll", "my_feature"])


def test_unknown_settings_lists_valid_names():
    with pytest.raises(ValueError) as info:
        get_settings("alt9")
    msg = str(info.value)
    assert "alt9" in msg and all(name in msg for name in SETTINGS)
    assert get_settings(SETTINGS["alt2"]) is SETTINGS["alt2"]


@pytest.mark.parametrize("kwargs", [dict(preview_spacing=-1.0), dict(preview_spacing="time"),
                                    dict(distance="middle"), dict(reward_shape="cubic"), dict(chi1=1.5),
                                    dict(observation="global"), dict(roll_rate_weight=1.0),
                                    dict(roll_rate_weight=-0.1), dict(roll_rate_weight=True)])
def test_bad_fields(kwargs):
    with pytest.raises(ValueError, match=next(iter(kwargs)).split("_")[0]):
        Settings("x", **kwargs)
