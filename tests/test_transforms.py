"""Transforms: q', preview on a straight path and a circle, reward variants, observation vector."""
import math

import numpy as np
import pytest
import torch
from tensordict import TensorDict

from whipple_rl.bicycle import minimal_state
from whipple_rl.envs import make_env
from whipple_rl.paths import Arc, Line, Path
from whipple_rl.transforms import (ObservationVector, PathFollowingReward, PathPreview, PathTermination,
                                   YawUnitVector, rho_roll, rho_y)


def test_yaw_unit_vector_values_and_batch():
    q = torch.arange(10, dtype=torch.float32).expand(3, 10).clone()
    q[:, 2] = torch.tensor([0.0, math.pi / 2, -2.0])
    td = TensorDict({"q": q}, batch_size=[3])
    out = YawUnitVector()(td)["q_prime"]
    assert out.shape == (3, 11)
    torch.testing.assert_close(out[:, 2], torch.cos(q[:, 2]))
    torch.testing.assert_close(out[:, 3], torch.sin(q[:, 2]))
    torch.testing.assert_close(out[:, :2], q[:, :2])
    torch.testing.assert_close(out[:, 4:], q[:, 3:])


def test_reward_linear_gaussian_roll_parts():
    lin = PathFollowingReward()
    assert lin.compute(0.0, 0.3) == pytest.approx(1.0)          # on the path
    assert lin.compute(3.5, 0.0) == pytest.approx(0.0)          # at eta_y
    assert lin.compute(1.75, 0.0) == pytest.approx(0.5)
    assert lin.compute(5.0, 0.0) == 0.0                          # clipped (front distance may exceed)
    gauss = PathFollowingReward(shape="gaussian")
    assert gauss.compute(1.0, 0.0) == pytest.approx(math.exp(-0.5))
    assert gauss.compute(0.0, 0.0) == pytest.approx(1.0)
    half = PathFollowingReward(chi1=0.5)
    roll = math.radians(22.5)
    assert half.compute(1.75, roll) == pytest.approx(0.5 * 0.5 + 0.5 * 0.5)
    assert half.compute(0.0, math.pi / 4) == pytest.approx(0.5)
    assert rho_roll(-math.pi / 4) == pytest.approx(0.0) and rho_y(0.7) == pytest.approx(0.8)


def test_reward_transform_on_batched_data_matches_scalar_path():
    t = PathFollowingReward(distance="front", chi1=0.5)
    t0 = torch.tensor([[0.0], [1.0], [3.5], [4.0]])
    q = torch.zeros(4, 10)
    q[:, 3] = torch.tensor([0.0, 0.2, -0.5, 0.9])
    td = TensorDict({"t0_front": t0, "t0_rear": torch.zeros(4, 1), "q": q}, batch_size=[4])
    out = t(td)
    expected = [t.compute(float(a), float(r)) for a, r in zip(t0[:, 0], q[:, 3])]
    torch.testing.assert_close(out["reward"][:, 0], torch.tensor(expected, dtype=torch.float32))
    torch.testing.assert_close(out["t0"], t0)
    for i in range(4):  # one env's unbatched data gives the same numbers
        one = t(TensorDict({"t0_front": t0[i], "t0_rear": torch.zeros(1), "q": q[i]}, batch_size=[]))
        assert one["reward"].item() == pytest.approx(expected[i], abs=1e-6)


def test_observation_vector_keeps_given_order():
    td = TensorDict({"b": torch.ones(2), "a": torch.zeros(3)}, batch_size=[])
    out = ObservationVector(["b", "a"], "obs")(td)["obs"]
    torch.testing.assert_close(out, torch.tensor([1.0, 1.0, 0.0, 0.0, 0.0]))


def test_bad_transform_arguments():
    with pytest.raises(ValueError, match="distance"):
        PathFollowingReward(distance="middle")
    with pytest.raises(ValueError, match="shape"):
        PathFollowingReward(shape="exp")
    with pytest.raises(ValueError, match="spacing"):
        PathPreview(spacing=-2.0)
    with pytest.raises(RuntimeError, match="path"):  # not attached to an env: no path
        PathPreview()(TensorDict({"path_s": torch.zeros(1), "rear_contact": torch.zeros(2),
                                  "q": torch.zeros(10), "speed": torch.ones(1)}, batch_size=[]))


@pytest.mark.parametrize("yaw", [0.0, 0.15])
@pytest.mark.parametrize("settings,ds", [("prop", 4.0 * 0.4), ("alt2", 2.0)])
def test_preview_on_straight_path_by_hand(settings, ds, yaw):
    c = 0.8  # path: the line y = c, along +x, starting at x = -5
    path = Path.from_elements([Line(100.0)], start=(-5.0, c), heading=0.0)
    env = make_env(settings, path=path, initial_state=minimal_state(speed=4.0, yaw=yaw))
    td = env.reset()
    # P = (0, 0); nearest point (0, c) at s = 5; preview points (i ds, c)
    expected = [(i * ds) * -math.sin(yaw) + c * math.cos(yaw) for i in range(5)]
    np.testing.assert_allclose(td["t_P"].numpy(), expected, atol=2e-5)
    assert td["path_s"].item() == pytest.approx(5.0, abs=1e-5)
    assert td["t0_rear"].item() == pytest.approx(c, abs=1e-5)


@pytest.mark.parametrize("settings,ds", [("prop", 6.0 * 0.4), ("alt2", 2.0)])
def test_preview_on_circle_by_hand(settings, ds):
    R, inside = 10.0, 0.5  # full left circle of radius R, centre (0, R); bicycle 0.5 m inside it
    path = Path.from_elements([Arc(R, 2 * math.pi)], start=(0.0, 0.0), heading=0.0)
    env = make_env(settings, path=path, initial_state=minimal_state(speed=6.0, y_P=inside))
    td = env.reset()
    expected = [R * (1.0 - math.cos(i * ds / R)) - inside for i in range(5)]
    np.testing.assert_allclose(td["t_P"].numpy(), expected, atol=2e-5)
    assert td["t0_rear"].item() == pytest.approx(inside, abs=1e-5)
    assert td["t0"].item() == pytest.approx(inside, abs=1e-5)


def test_front_distance_on_circle_by_hand():
    R = 10.0
    path = Path.from_elements([Arc(R, 2 * math.pi)], start=(0.0, 0.0), heading=0.0)
    env = make_env("alt3", path=path, initial_state=minimal_state(speed=5.0))
    td = env.reset()
    Q = td["front_contact"].double().numpy()  # the upright straight bicycle: Q = P + wheelbase x
    assert Q == pytest.approx([1.02, 0.0], abs=1e-6)
    expected = abs(math.hypot(Q[0], Q[1] - R) - R)  # distance of Q to the circle
    assert td["t0_front"].item() == pytest.approx(expected, abs=1e-5)
    assert td["t0"].item() == pytest.approx(expected, abs=1e-5)  # alt3 rewards the front distance
    nxt = env.step(td.set("action", torch.zeros(1)))["next"]
    assert nxt["reward"].item() == pytest.approx((3.5 - nxt["t0_front"].item()) / 3.5, abs=1e-6)


def test_path_termination_transform_is_stricter():
    path = Path.from_elements([Line(100.0)], start=(-5.0, 0.6), heading=0.0)
    env = make_env("prop", path=path, initial_state=minimal_state(speed=5.0))
    env.append_transform(PathTermination(eta_y=0.5))
    td = env.reset()
    nxt = env.step(td.set("action", torch.zeros(1)))["next"]
    assert nxt["terminated"].item() and nxt["done"].item()


def test_tensor_only_transforms_on_a_batched_parent():
    from torchrl.envs import Compose, SerialEnv, TransformedEnv
    from torchrl.envs.utils import check_env_specs

    from whipple_rl.envs import WhippleBicycleEnv

    env = TransformedEnv(SerialEnv(2, lambda: WhippleBicycleEnv(seed=0)),
                         Compose(YawUnitVector(), PathFollowingReward(chi1=0.5),
                                 ObservationVector(["q_prime", "t0"], "obs")))
    check_env_specs(env)
    td = env.rollout(3)
    assert td["next", "obs"].shape == (2, 3, 12) and td["next", "reward"].shape == (2, 3, 1)
    env.close()


def test_sharp_reward_is_the_mean_of_linear_and_exponential_and_steeper_near_the_path():
    sharp = PathFollowingReward(shape="sharp")
    assert sharp.compute(0.0, 0.0) == pytest.approx(1.0)
    assert sharp.compute(3.5, 0.0) == pytest.approx(0.5 * math.exp(-3.5 / 0.2))
    for t0 in (0.05, 0.2, 1.0):
        assert sharp.compute(t0, 0.0) == pytest.approx(0.5 * (3.5 - t0) / 3.5 + 0.5 * math.exp(-t0 / 0.2))
    # a 5 cm step near the path costs about 9 times as much as with the linear shape
    lin = PathFollowingReward()
    drop_sharp = sharp.compute(0.0, 0.0) - sharp.compute(0.05, 0.0)
    drop_lin = lin.compute(0.0, 0.0) - lin.compute(0.05, 0.0)
    assert 7.0 < drop_sharp / drop_lin < 10.0
    t0 = torch.tensor([[0.0], [0.1], [0.7], [3.5]])
    td = TensorDict({"t0_rear": t0, "q": torch.zeros(4, 10)}, batch_size=[4])
    expected = [sharp.compute(float(a), 0.0) for a in t0[:, 0]]
    torch.testing.assert_close(sharp(td)["reward"][:, 0], torch.tensor(expected, dtype=torch.float32))
    assert np.all(np.diff(expected) < 0)
    with pytest.raises(ValueError, match="sharp"):
        PathFollowingReward(shape="steep")


def test_relsharp_env_pays_the_sharp_reward():
    env = make_env("relsharp", seed=0)
    td = env.rollout(5)
    t0 = td["next", "t0"][:, 0]
    expected = torch.tensor([rho_y(float(a), "sharp") for a in t0], dtype=torch.float32)
    torch.testing.assert_close(td["next", "reward"][:, 0], expected)
    assert td["observation"].shape[-1] == 12
    env.close()


def test_roll_rate_part_of_the_reward_by_hand():
    """roll_rate_weight w: (1 - w) * the path reward + w * (1 - |roll rate| / 1 rad/s), clipped."""
    damped = PathFollowingReward(shape="sharp", roll_rate_weight=0.2)
    sharp = PathFollowingReward(shape="sharp")
    assert damped.compute(0.1, 0.3, 0.0) == pytest.approx(0.8 * sharp.compute(0.1, 0.3) + 0.2)
    assert damped.compute(0.1, 0.0, -0.5) == pytest.approx(0.8 * sharp.compute(0.1, 0.0) + 0.2 * 0.5)
    assert damped.compute(0.0, 0.0, 3.0) == pytest.approx(0.8)            # clipped at the threshold
    assert damped.compute(0.0, 0.0, 0.4) == damped.compute(0.0, 0.0, -0.4)  # even in the roll rate
    q = torch.zeros(3, 10)
    q[:, 7] = torch.tensor([0.0, 0.25, -2.0])   # the roll rate, rad/s
    q[:, 3] = 0.4                               # the roll angle plays no part (chi1 = 1)
    td = TensorDict({"t0_rear": torch.full((3, 1), 0.05), "q": q}, batch_size=[3])
    expected = [damped.compute(0.05, 0.4, float(r)) for r in q[:, 7]]
    torch.testing.assert_close(damped(td)["reward"][:, 0], torch.tensor(expected, dtype=torch.float32))
    assert expected[0] > expected[1] > expected[2]
    for bad in (-0.1, 1.0):
        with pytest.raises(ValueError, match="roll_rate_weight"):
            PathFollowingReward(roll_rate_weight=bad)


def test_relrate_env_pays_the_roll_rate_part():
    env = make_env("relrate", seed=0)
    td = env.rollout(5)
    t0, rate = td["next", "t0"][:, 0], td["next", "q"][:, 7]
    expected = torch.tensor([0.8 * rho_y(float(a), "sharp") + 0.2 * rho_roll(float(r), 1.0)
                             for a, r in zip(t0, rate)], dtype=torch.float32)
    torch.testing.assert_close(td["next", "reward"][:, 0], expected)
    assert rate.abs().max() > 0   # the rides roll, so the part is tested
    assert td["observation"].shape[-1] == 17
    env.close()
