"""The gain-scheduled LQR baseline as a torch module: the same control law, on tensors, exportable.

:class:`LQRModule` computes :class:`~whipple_rl.control.lqr.LQRController`'s steering set angle from a
batch of float32 observations of any settings with the velocity-scaled preview spacing (the paper's
``prop``, ``alt1``, ``alt3``-``alt5`` and the path-relative ones): the same preview fit
(:func:`~whipple_rl.control.lqr.fit_preview`, run in float64), the same energy speed estimate and the
same gains and steady-turn feed-forward, interpolated linearly in speed. It exports with
``torch.export`` and needs no numpy at run time, so it can sit inside a policy: a residual agent
(``whipple_rl.trainers.residual``) adds its learned correction to this module's action.

One difference from ``LQRController``: a module inside a policy cannot raise for a speed outside the
schedule, so the scheduling speed is clamped into the grid (the controller raises or warns).
"""
from __future__ import annotations

import torch
from torch import nn

from whipple_rl.control.lqr import STEER_SET_LIMIT, LQRController, energy_speed, fit_preview, preview_points
from whipple_rl.settings import PREVIEW_TIME, get_settings


class LQRModule(nn.Module):
    """obs [..., n_obs] (float32) -> the LQR's steering set angle [..., 1] (rad, float32).

    Build it with :func:`lqr_module`. Buffers (float64): the speed grid (m/s), the gains K (n, 6),
    the steady turn per unit curvature x_ss (n, 6) and u_ss (n,).
    """

    def __init__(self, controller: LQRController) -> None:
        super().__init__()
        settings = get_settings(controller.settings)
        if settings.preview_spacing != "velocity":
            raise ValueError(f"LQRModule needs the velocity-scaled preview spacing; settings "
                             f"{settings.name!r} space the preview {settings.preview_spacing!r} m apart")
        if controller.preview.points is None:   # with ds = v * 0.4 s the count does not depend on v
            points = int(preview_points(controller.preview, 1.0 / PREVIEW_TIME, len(controller.layout.preview) - 1))
        else:
            points = int(controller.preview.points)
        self.points = points
        self.preview = controller.preview
        layout = controller.layout
        self.index = {"roll": layout.roll, "steer": layout.steer, "roll_rate": layout.roll_rate,
                      "steer_rate": layout.steer_rate, "speed": layout.speed}
        self.preview_index = list(layout.preview)
        self.speed_factor = controller.front_wheel_radius if layout.speed_is_rate else 1.0
        self.energy = controller.speed_estimate == "energy"
        schedule = controller.schedule
        self.speed_range = (float(schedule.speeds[0]), float(schedule.speeds[-1]))
        f64 = dict(dtype=torch.float64)
        self.register_buffer("speeds", torch.as_tensor(schedule.speeds, **f64))
        self.register_buffer("K", torch.as_tensor(schedule.K, **f64))
        self.register_buffer("x_ss", torch.as_tensor(schedule.x_ss, **f64))
        self.register_buffer("u_ss", torch.as_tensor(schedule.u_ss, **f64))

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        obs = obs.to(torch.float64)
        get = {name: obs[..., i] for name, i in self.index.items()}
        measured = get["speed"] * self.speed_factor
        t = obs[..., self.preview_index]
        ds = measured.abs().clamp_min(1e-3) * PREVIEW_TIME
        offset, heading, kappa = fit_preview(t, ds, self.points, self.preview, speed=measured, xp=torch)
        x = torch.stack([offset, heading, get["roll"], get["steer"], get["roll_rate"], get["steer_rate"]], -1)
        v = energy_speed(measured, get["roll"], get["steer"], xp=torch) if self.energy else measured
        v = v.clamp(*self.speed_range)
        i = (torch.searchsorted(self.speeds, v.contiguous(), right=True) - 1).clamp(0, self.speeds.numel() - 2)
        w = ((v - self.speeds[i]) / (self.speeds[i + 1] - self.speeds[i])).unsqueeze(-1)
        K = torch.lerp(self.K[i], self.K[i + 1], w)
        x_ss = torch.lerp(self.x_ss[i], self.x_ss[i + 1], w)
        u_ss = torch.lerp(self.u_ss[i], self.u_ss[i + 1], w[..., 0])
        k = kappa.clamp(-self.preview.max_curvature, self.preview.max_curvature) if self.preview.feedforward \
            else torch.zeros_like(kappa)
        u = u_ss * k - (K * (x - x_ss * k.unsqueeze(-1))).sum(-1)
        return u.clamp(-STEER_SET_LIMIT, STEER_SET_LIMIT).unsqueeze(-1).to(torch.float32)


def lqr_module(settings="prop", **controller_kwargs) -> LQRModule:
    """``LQRController(settings, **controller_kwargs)`` (weights, speeds, models, preview use, speed
    estimate) as an :class:`LQRModule` in eval mode. ``ValueError`` for settings with a constant
    preview spacing (``alt2``: the number of fitted points would depend on the speed)."""
    return LQRModule(LQRController(settings, **controller_kwargs)).eval()
