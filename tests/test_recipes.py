"""The recipes of ``whipple-rl train`` (trainers.recipes): what a run trains when no flag says otherwise."""
import argparse

import pytest

from whipple_rl.trainers.cli import add_arguments, config_from_args
from whipple_rl.trainers.presets import PRESETS
from whipple_rl.trainers.recipes import DEFAULT_RECIPE, RECIPES, get_recipe


def _config(*flags):
    parser = argparse.ArgumentParser()
    add_arguments(parser)
    return config_from_args(parser.parse_args(["--total-steps", "10", "--out", "x", *flags]))


def test_plain_train_is_the_residual_recipe():
    """No flag: relcurv settings, a 20 deg residual to the LQR, LayerNorm critics, the validation
    helper, and the command line records every choice."""
    assert DEFAULT_RECIPE == "residual"
    cfg = _config()
    assert (cfg.settings, cfg.residual_lqr_deg, cfg.preset.critic_layer_norm, cfg.val_helper) == \
        ("relcurv", 20.0, True, True)
    assert (cfg.export_symmetrize, cfg.export_speed_power) == (True, 2.0)
    for part in ("--recipe residual", "--settings relcurv", "--residual-lqr 20.0", "--critic-layer-norm on",
                 "--validation-helper on", "--export-symmetrize on", "--export-speed-power 2.0"):
        assert part in cfg.command


def test_paper_recipe_is_the_papers_method():
    """--recipe paper: prop settings, the agent steering alone, the preset's critics, no helper."""
    cfg = _config("--recipe", "paper")
    assert (cfg.settings, cfg.residual_lqr_deg, cfg.val_helper) == ("prop", None, False)
    assert (cfg.export_symmetrize, cfg.export_speed_power) == (False, None)
    assert cfg.preset == PRESETS["fast"]
    assert "--residual-lqr 0" in cfg.command and "--critic-layer-norm" not in cfg.command


def test_flags_override_the_recipe():
    """Each flag wins over its recipe's value; --residual-lqr 0 turns the residual off (and with it
    the recipe's speed schedule at export); --export-speed-power -1 exports as trained."""
    cfg = _config("--settings", "rel", "--residual-lqr", "0", "--critic-layer-norm", "off",
                  "--validation-helper", "off", "--export-symmetrize", "off")
    assert (cfg.settings, cfg.residual_lqr_deg, cfg.preset.critic_layer_norm, cfg.val_helper) == \
        ("rel", None, False, False)
    assert (cfg.export_symmetrize, cfg.export_speed_power) == (False, None)
    assert _config("--export-speed-power", "-1").export_speed_power is None
    assert _config("--export-speed-power", "3").export_speed_power == 3.0
    cfg = _config("--recipe", "paper", "--residual-lqr", "10", "--settings", "relcurv")
    assert (cfg.settings, cfg.residual_lqr_deg) == ("relcurv", 10.0)


def test_unknown_recipe_is_refused_with_the_valid_names():
    with pytest.raises(ValueError, match="residual, paper"):
        get_recipe("nope")
    parser = argparse.ArgumentParser()
    add_arguments(parser)
    with pytest.raises(SystemExit):
        parser.parse_args(["--total-steps", "10", "--out", "x", "--recipe", "nope"])


def test_recipe_applies_its_critic_choice_to_a_preset():
    fast = PRESETS["fast"]
    assert RECIPES["residual"].apply_to(fast).critic_layer_norm is True
    assert RECIPES["paper"].apply_to(fast) is fast
    assert RECIPES["residual"].train_fields() == {"settings": "relcurv", "residual_lqr_deg": 20.0, "val_helper": True,
                                                  "export_symmetrize": True, "export_speed_power": 2.0}
    # the recipe's speed schedule is for a residual agent only; an explicit one stays (and is refused later)
    assert RECIPES["residual"].train_fields(residual_lqr_deg=None)["export_speed_power"] is None
    assert RECIPES["residual"].train_fields(residual_lqr_deg=None, export_speed_power=3.0)["export_speed_power"] == 3.0
    assert RECIPES["residual"].train_fields(residual_lqr_deg=10.0)["export_speed_power"] == 2.0


def test_default_recipe_name_is_residual_but_paper_on_the_standin_env():
    from whipple_rl.trainers.recipes import default_recipe_name

    assert default_recipe_name() == DEFAULT_RECIPE == "residual" and default_recipe_name(standin=True) == "paper"
