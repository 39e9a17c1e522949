"""What ``whipple-rl train`` trains when no flag says otherwise: a named recipe.

A recipe fills in the choices that make an agent good or faithful to the paper; every flag of
``whipple-rl train`` still overrides it. Two exist:

- ``residual`` (the default): the path-relative setting with the curvature ahead (``relcurv``), the
  agent learning a correction of at most 20 deg to the LQR baseline's steering set angle
  (``trainers.residual``), LayerNorm critics and the validation helper; ``policy.pt`` holds the
  deployed agent mirror-symmetrised with its correction scheduled on the speed (power 2, as the
  shipped ``pretrained``). In the learning benchmark (docs/results.md) every seed finishes the
  curriculum in about 32 000 learning steps and its deployed agent meets the paper's best agent at
  all 21 speeds.
- ``paper``: the paper's method as published: the paper's state (``prop``), the agent steering alone,
  the preset's critics (plain in ``fast``), no helper process. ``whipple-rl train --recipe paper`` reproduces the paper.
"""
from __future__ import annotations

from dataclasses import dataclass

from .presets import Preset


@dataclass(frozen=True)
class Recipe:
    """The defaults one recipe gives a run.

    settings: the settings name (``whipple_rl.settings``).
    residual_lqr_deg: the residual agent's bound (deg) on its correction to the LQR, or None: the
        agent steers alone.
    critic_layer_norm: LayerNorm after each hidden layer of the two Q networks, or None: the preset's
        (``Preset.critic_layer_norm``).
    val_helper: ride half of each validation in a second process (``TrainConfig.val_helper``).
    export_symmetrize: ``policy.pt`` holds the mirror-symmetrised actor (``TrainConfig.export_symmetrize``).
    export_speed_power: a residual agent's ``policy.pt`` schedules its correction on the speed with
        this power (``TrainConfig.export_speed_power``; None: as trained).
    """

    name: str
    settings: str
    residual_lqr_deg: float | None
    critic_layer_norm: bool | None
    val_helper: bool
    export_symmetrize: bool = False
    export_speed_power: float | None = None

    def train_fields(self, **overrides) -> dict:
        """The ``TrainConfig`` fields this recipe sets (the preset aside, see ``apply_to``), updated with
        ``overrides``. The recipe's ``export_speed_power`` is for a residual agent only: it becomes None
        where the fields end without ``residual_lqr_deg``, unless ``overrides`` set it."""
        fields = {"settings": self.settings, "residual_lqr_deg": self.residual_lqr_deg,
                  "val_helper": self.val_helper, "export_symmetrize": self.export_symmetrize,
                  "export_speed_power": self.export_speed_power, **overrides}
        if fields["residual_lqr_deg"] is None and "export_speed_power" not in overrides:
            fields["export_speed_power"] = None
        return fields

    def apply_to(self, preset: Preset) -> Preset:
        """``preset`` with this recipe's critic choice (unchanged where the recipe leaves it to the preset)."""
        if self.critic_layer_norm is None:
            return preset
        return preset.with_(critic_layer_norm=self.critic_layer_norm)


RECIPES = {
    "residual": Recipe("residual", settings="relcurv", residual_lqr_deg=20.0, critic_layer_norm=True,
                       val_helper=True, export_symmetrize=True, export_speed_power=2.0),
    "paper": Recipe("paper", settings="prop", residual_lqr_deg=None, critic_layer_norm=None, val_helper=False),
}
#: the recipe of a plain ``whipple-rl train``
DEFAULT_RECIPE = "residual"


def default_recipe_name(standin: bool = False) -> str:
    """The recipe of a run that names none: ``DEFAULT_RECIPE``; on the stand-in env (a test seam, which
    has no LQR to be residual to) ``paper``."""
    return "paper" if standin else DEFAULT_RECIPE


def get_recipe(name: str) -> Recipe:
    """The recipe called ``name`` (``ValueError`` listing the valid names)."""
    try:
        return RECIPES[name]
    except KeyError:
        raise ValueError(f"unknown recipe {name!r}; choose one of: {', '.join(RECIPES)}") from None
