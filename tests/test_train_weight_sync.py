"""Collector workers (multiasync) act with the weights of the last ``sync_weights()``, never with a
network the learner is in the middle of changing."""
import torch

from whipple_rl.trainers.agent import STEER_LIMIT, build_sac
from whipple_rl.trainers.presets import PRESETS
from whipple_rl.trainers.standin import standin_config
from whipple_rl.trainers.collection import Collection as _Collection


def test_multiasync_workers_see_new_weights_only_after_sync(tmp_path):
    preset = PRESETS["fast"].with_(hidden=(16, 16), batch_size=32, init_random_frames=0, workers=1,
                                   collector="multiasync", frames_per_batch=50, buffer_size=1000)
    cfg = standin_config(tmp_path, preset=preset)
    parts = build_sac(16, preset)
    coll = _Collection(cfg, parts.actor, parts.actor_net, 16, 0, 0, tmp_path)
    try:
        coll.start((None, (1, 1, 1.0)))
        coll.next_batch()
        # change the actor the way an optimizer does (in place, through the loss's parameters):
        # every weight 0, the loc bias 20, so the policy steers at the upper limit
        params = list(parts.loss.actor_network_params.flatten_keys().values())
        with torch.no_grad():
            for p in params:
                p.zero_()
            params[-1][0] = 20.0
        before_sync = torch.cat([coll.next_batch()["action"] for _ in range(3)])
        assert (before_sync < STEER_LIMIT - 0.01).float().mean() > 0.5  # still the random network
        coll.sync_weights()
        coll.next_batch()  # may have been collected (in part) before the sync
        after_sync = torch.cat([coll.next_batch()["action"] for _ in range(2)])
        assert torch.allclose(after_sync, torch.full_like(after_sync, STEER_LIMIT), atol=1e-3)
    finally:
        coll.close()
