"""Training loop end to end on the stand-in env: smoke run, curriculum integration, Ctrl-C, NaN."""
import json

import pytest
import torch

from whipple_rl.trainers.checkpoint import CHECKPOINT_NAME, load_checkpoint, load_deterministic_actor
from whipple_rl.trainers.presets import PRESETS, Preset, get_preset
from whipple_rl.trainers.standin import StandinRanges, standin_config
from whipple_rl.trainers.curriculum import validation_success
from whipple_rl.trainers.trainer import EXIT_NAN, Trainer, train


def test_presets_are_data():
    paper = get_preset("paper")
    assert paper.hidden == (256, 256) and paper.lr == 3e-4 and paper.batch_size == 256
    assert paper.gamma == 0.99 and paper.tau == 0.005 and paper.buffer_size == 1_000_000 and paper.utd == 1.0
    fast = get_preset("fast")
    assert fast.workers == 2 and fast.utd < 1.0
    assert Preset.from_dict(fast.to_dict()) == fast
    with pytest.raises(ValueError, match="unknown preset 'slow'"):
        get_preset("slow")
    with pytest.raises(ValueError, match="frames_per_batch"):
        Preset("x", workers=2, frames_per_batch=3)
    with pytest.raises(ValueError, match="hidden"):
        Preset("x", hidden=())


@pytest.mark.parametrize("collector", ["multiasync", "thread"])
def test_smoke_run_two_workers_overlapped(tmp_path, collector):
    """~2000 steps with 2 env worker processes, collection overlapped with learning
    (MultiAsyncCollector, or a Collector over a ParallelEnv in a background thread)."""
    preset = PRESETS["fast"].with_(hidden=(16, 16), batch_size=32, init_random_frames=200, workers=2,
                                   collector=collector, frames_per_batch=100, buffer_size=10_000, utd=0.25)
    res = train(standin_config(tmp_path, total_steps=2000, preset=preset))
    s = res.summary
    assert res.status == "done" and res.exit_code == 0
    assert s["steps"] == 2000 and s["episodes"] > 0
    assert s["updates"] == pytest.approx((2000 - 200) * 0.25, abs=30)
    assert s["env_steps_per_s"] > 0 and s["updates_per_s"] > 0
    on_disk = json.loads((tmp_path / "summary.json").read_text())
    assert on_disk["steps"] == 2000 and on_disk["status"] == "done"
    scalars = {p.stem for p in (tmp_path / "logs").rglob("*.csv")}
    assert {"env_steps_per_s", "updates_per_s", "alpha"} <= scalars
    module, meta = load_deterministic_actor(tmp_path)
    assert module(torch.zeros(3, 16)).shape == (3, 1)


def test_curriculum_runs_through_trainer(tmp_path, monkeypatch):
    """With a fake validator that always succeeds the trainer walks parts 1-4, widening the env's
    reset ranges, then deploys the agent of the validation that ended the curriculum."""
    seen = []

    def fake_validate(self):
        seen.append((self.steps, self.curriculum.part, self.curriculum.widening(self.steps)))
        return [0.0] * 10

    monkeypatch.setattr(Trainer, "validate", fake_validate)
    ranges_seen = []
    cfg = standin_config(tmp_path, total_steps=4000, env_kwargs={"max_steps": 200, "eta_y": 1e9},
                         n_max=100, min_gap=200, n_dec=500, keep_validated=True)
    res = train(cfg, callbacks=[lambda tr: ranges_seen.append(tr.collection.env.ranges)])
    s = res.summary
    assert s["curriculum_complete"] and s["curriculum_part"] == 4
    assert s["steps_to_curriculum_end"] == s["curriculum_advances"][-1][0] + 500 or s["steps_to_curriculum_end"] > 0
    assert [a[1] for a in s["curriculum_advances"]] == [2, 3, 4]
    assert not any(w for _, _, w in seen)                      # never validated while widening
    steps = [st for st, _, _ in seen]
    assert all(b - a >= 200 for a, b in zip(steps, steps[1:]))
    # the env saw ranges strictly between part 1 and part 2 while widening, then part 4
    offs = sorted({r.offset for r in ranges_seen})
    assert any(0.2 < o < 0.4 for o in offs)
    assert ranges_seen[-1] == StandinRanges.for_part(4)
    _, meta = load_deterministic_actor(tmp_path)
    assert meta["deployed_kind"] == "curriculum_complete" and meta["curriculum_complete"]
    assert meta["steps"] >= s["steps_to_curriculum_end"]
    # keep_validated: one snapshot per successful validation after the curriculum end, the last one deployed
    after = [v["step"] for v in s["validations"] if v["success"] and v["step"] >= s["steps_to_curriculum_end"]]
    files = sorted((tmp_path / "validated").glob("step-*.pt"))
    assert after and [int(f.stem.split("-")[1]) for f in files] == after
    _, snap = load_deterministic_actor(files[-1])
    assert snap["steps"] == meta["steps"] == after[-1]
    # each validation records the run time at which it ran (s), growing with the steps
    walls = [v["wall_seconds"] for v in s["validations"]]
    assert walls == sorted(walls) and 0 < walls[-1] <= s["wall_seconds"]


def test_validation_gap_after_curriculum(tmp_path, monkeypatch):
    """min_gap_complete spaces the validations once the curriculum is complete (the curriculum
    itself keeps min_gap); it is recorded in the summary and refused when negative."""
    seen = []

    def fake_validate(self):
        seen.append((self.steps, self.curriculum.complete))
        return [0.0] * 10

    monkeypatch.setattr(Trainer, "validate", fake_validate)
    cfg = standin_config(tmp_path, total_steps=6000, env_kwargs={"max_steps": 200, "eta_y": 1e9},
                         n_max=100, min_gap=200, min_gap_complete=1000, n_dec=500, export=False)
    s = train(cfg).summary
    assert s["curriculum_complete"] and s["validation_gap_after_curriculum"] == 1000
    end = s["steps_to_curriculum_end"]
    before = [st for st, _ in seen if st <= end]
    after = [st for st, _ in seen if st > end]
    assert len(before) >= 4 and len(after) >= 2
    assert all(b - a >= 1000 for a, b in zip([end] + after, after))
    assert min(b - a for a, b in zip(before, before[1:])) < 1000   # before the end: min_gap only
    with pytest.raises(ValueError, match="min_gap_complete"):
        Trainer(standin_config(tmp_path / "bad", total_steps=10, min_gap_complete=-1))._setup()


def test_cli_validation_gap_after_curriculum(tmp_path):
    from whipple_rl.cli import main

    out = tmp_path / "cli"
    assert main(["train", "--standin-env", "--total-steps", "300", "--out", str(out), "--workers", "1",
                 "--no-progress", "--validation-gap-after-curriculum", "20000"]) == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["validation_gap_after_curriculum"] == 20000
    assert "--validation-gap-after-curriculum 20000" in s["command"]
    assert main(["train", "--standin-env", "--total-steps", "10", "--out", str(tmp_path / "x"),
                 "--validation-gap-after-curriculum", "-5"]) == 2


def test_cli_critic_layer_norm_on_off_and_the_presets_default(monkeypatch):
    """--critic-layer-norm alone or 'on' turns the critics' LayerNorm on, 'off' turns it off even where
    the preset has it on; without the flag the residual recipe turns it on and under the paper recipe
    the preset decides."""
    import argparse

    from whipple_rl.trainers import presets
    from whipple_rl.trainers.cli import add_arguments, config_from_args

    parser = argparse.ArgumentParser()
    add_arguments(parser)
    base = ["--total-steps", "10", "--out", "x"]
    pick = lambda *flags: config_from_args(parser.parse_args([*base, *flags])).preset.critic_layer_norm  # noqa: E731
    assert pick() is True
    assert pick("--recipe", "paper") is presets.PRESETS["fast"].critic_layer_norm is False
    assert pick("--critic-layer-norm") is True and pick("--critic-layer-norm", "on") is True
    assert pick("--critic-layer-norm", "off") is False
    assert "--critic-layer-norm off" in config_from_args(parser.parse_args([*base, "--critic-layer-norm", "off"])).command
    with pytest.raises(SystemExit):
        parser.parse_args([*base, "--critic-layer-norm", "maybe"])
    monkeypatch.setitem(presets.PRESETS, "fast", presets.PRESETS["fast"].with_(critic_layer_norm=True))
    assert pick("--recipe", "paper") is True and pick("--recipe", "paper", "--critic-layer-norm", "off") is False


def test_cli_preset_overrides(tmp_path):
    """--target-entropy, --critic-layer-norm and --n-step reach the preset, the command line, the
    summary's preset_fields and the checkpoint."""
    from whipple_rl.cli import main

    out = tmp_path / "cli"
    flags = ["--target-entropy", "-3", "--critic-layer-norm", "--n-step", "3"]
    assert main(["train", "--standin-env", "--total-steps", "300", "--out", str(out), "--workers", "1",
                 "--no-progress", *flags]) == 0
    s = json.loads((out / "summary.json").read_text())
    assert "--target-entropy -3.0" in s["command"] and "--critic-layer-norm" in s["command"]
    assert "--n-step 3" in s["command"]
    fields = s["preset_fields"]
    assert fields["target_entropy"] == -3.0 and fields["critic_layer_norm"] is True and fields["n_step"] == 3
    ckpt = load_checkpoint(out / CHECKPOINT_NAME)
    assert ckpt["preset"]["target_entropy"] == -3.0 and ckpt["preset"]["critic_layer_norm"] is True
    # the critics' LayerNorm weights (one vector per critic; Linear weights are matrices) are saved
    norms = [k for k, v in ckpt["loss"].items()
             if k.startswith("qvalue_network_params") and k.endswith(".weight") and v.dim() == 2]
    assert len(norms) == 2   # the standin preset's two hidden layers


def test_real_validation_rides(tmp_path):
    """validate() rides val_rides fresh resets and scores them with ride_error."""
    cfg = standin_config(tmp_path, total_steps=0, val_rides=4, val_ride_steps=40, val_early_stop=False,
                         env_kwargs={"max_steps": 200, "eta_y": 1e9})
    tr = Trainer(cfg)
    tr._t_start = 0.0
    tr._setup()
    errors = tr.validate()
    assert len(errors) == 4 and all(0.0 <= e < 1.0 for e in errors)
    resets = tr.val_env.reset_count
    assert resets >= 4
    tr.val_env.eta_y = 0.0  # every ride fails at once
    assert tr.validate() == [1.0] * 4      # all rides, as the paper scores them
    tr.cfg.val_early_stop = True
    assert tr.validate() == [1.0]          # the first ride decides: the validation has failed


def test_validation_with_the_helper_process(tmp_path):
    """With val_helper, validate() rides half the rides here and half in the helper process, whose env
    is seeded apart (seed * 7919 + 104 730): its rides are those of such an env in this process."""
    from whipple_rl.trainers.standin import make_standin_env
    from whipple_rl.trainers.validation import validation_errors

    cfg = standin_config(tmp_path, total_steps=0, val_rides=4, val_ride_steps=40, val_early_stop=False,
                         val_helper=True, env_kwargs={"max_steps": 200, "eta_y": 1e9})
    tr = Trainer(cfg)
    tr._t_start = 0.0
    tr._setup()
    try:
        errors = tr.validate()
        assert len(errors) == 4 and all(0.0 <= e < 1.0 for e in errors)
        assert tr.val_env.reset_count == 2          # this process rode two of the four
        twin = make_standin_env(seed=cfg.seed * 7919 + 104_730, **cfg.env_kwargs)
        twin.set_reset_ranges(tr.curriculum.ranges(0))
        assert errors[2:] == validation_errors(twin, tr.det, 2, 40, "t0", cfg.eta_y, cfg.eta_e, early_stop=False)
        tr.val_env.eta_y = 0.0     # this side's first ride fails: with early stop the validation has failed
        tr.cfg.val_early_stop = True
        errors = tr.validate()
        assert errors[0] == 1.0 and not validation_success(errors, cfg.eta_e)
    finally:
        tr._val_helper.close()
    assert not tr._val_helper.is_alive()


def test_validation_speeds_spread_rides_the_ends_of_the_speed_range(tmp_path, monkeypatch):
    """val_speeds="spread": each validation ride of part 2 gets its own speed, 2 and 7 m/s first; the
    summary records the choice; an unknown choice is refused before any ride."""
    cfg = standin_config(tmp_path, total_steps=0, val_rides=3, val_ride_steps=20, val_early_stop=False,
                         val_speeds="spread", env_kwargs={"max_steps": 200, "eta_y": 1e9})
    tr = Trainer(cfg)
    tr._t_start = 0.0
    tr._setup()
    tr.curriculum.state.part = 2
    seen = []
    set_ranges = tr.val_env.set_reset_ranges
    monkeypatch.setattr(tr.val_env, "set_reset_ranges", lambda r: (seen.append(r.speed), set_ranges(r)))
    assert len(tr.validate()) == 3 and seen == [(2.0, 2.0), (7.0, 7.0), (4.5, 4.5)]
    assert tr.summary("done")["validation_speeds"] == "spread"
    bad = Trainer(standin_config(tmp_path / "bad", total_steps=0, val_speeds="even"))
    bad._t_start = 0.0
    with pytest.raises(ValueError, match="val_speeds"):
        bad._setup()


def test_speed_sampling_reaches_the_training_env_only(tmp_path):
    """speed_sampling="arcsine" goes to the collector's env, not to the validation env; the summary and
    the command line record it; an unknown choice is refused."""
    from whipple_rl.cli import main

    seen = {}

    def look(tr):
        seen["train"] = tr.collection.env.base_env.speed_sampling
        seen["val"] = getattr(tr.val_env, "base_env", tr.val_env).speed_sampling

    res = train(standin_config(tmp_path / "a", total_steps=300, export=False, speed_sampling="arcsine"),
                callbacks=[look])
    assert res.status == "done" and seen == {"train": "arcsine", "val": "uniform"}
    assert res.summary["speed_sampling"] == "arcsine"
    assert main(["train", "--standin-env", "--total-steps", "100", "--out", str(tmp_path / "b"), "--workers", "1",
                 "--no-progress", "--speed-sampling", "arcsine"]) == 0
    assert "--speed-sampling arcsine" in json.loads((tmp_path / "b" / "summary.json").read_text())["command"]
    with pytest.raises(ValueError, match="speed_sampling"):
        train(standin_config(tmp_path / "c", total_steps=10, export=False, speed_sampling="ends"))


def test_actor_average_is_what_the_run_judges_and_ships(tmp_path):
    """actor_average: validations, deployed.pt and the checkpoint hold the moving average of the
    actor's weights, not the latest actor; the average resumes; a decay outside (0, 1) is refused."""
    from whipple_rl.cli import main

    seen = {}

    def look(tr):
        seen["trainer"] = tr

    res = train(standin_config(tmp_path / "a", total_steps=1000, export=False, actor_average=0.9,
                               min_gap=10**9), callbacks=[look])
    tr = seen["trainer"]
    assert res.status == "done" and res.summary["actor_average"] == 0.9
    latest = {k: v.clone() for k, v in tr.sac.actor_net.state_dict().items()}
    average = tr.judged_actor().state_dict()
    assert tr.judged_actor() is not tr.sac.actor_net
    assert int(tr.actor_average.n_averaged) == res.summary["updates"] > 0
    moved = [k for k in latest if latest[k].is_floating_point() and not torch.equal(latest[k], average[k])]
    assert moved  # the average lags the latest actor
    deployed = torch.load(tmp_path / "a" / "deployed.pt", weights_only=False)
    assert all(torch.equal(deployed["net_state"][k], average[k]) for k in average)
    ck = load_checkpoint(tmp_path / "a")
    assert int(ck["actor_average"]["n_averaged"]) == res.summary["updates"]
    res2 = train(standin_config(tmp_path / "a", total_steps=1200, export=False, actor_average=0.9, resume=True,
                                min_gap=10**9), callbacks=[look])
    assert int(seen["trainer"].actor_average.n_averaged) == res2.summary["updates"] > res.summary["updates"]
    plain = train(standin_config(tmp_path / "b", total_steps=300, export=False), callbacks=[look])
    assert plain.summary["actor_average"] is None and seen["trainer"].judged_actor() is seen["trainer"].sac.actor_net
    for bad in (1.0, 0.0, -0.5, True):
        with pytest.raises(ValueError, match="actor_average"):
            train(standin_config(tmp_path / f"bad{bad}", total_steps=10, export=False, actor_average=bad))
    assert main(["train", "--standin-env", "--total-steps", "100", "--out", str(tmp_path / "c"), "--workers", "1",
                 "--no-progress", "--actor-average", "0.99"]) == 0
    assert "--actor-average 0.99" in json.loads((tmp_path / "c" / "summary.json").read_text())["command"]


def test_ctrl_c_writes_checkpoint_and_exits_0(tmp_path):
    def interrupt(tr):
        if tr.steps >= 600:
            raise KeyboardInterrupt

    res = train(standin_config(tmp_path, total_steps=5000, export=False), callbacks=[interrupt])
    assert res.status == "interrupted" and res.exit_code == 0
    ck = load_checkpoint(tmp_path)
    assert ck["counters"]["steps"] == 600
    assert json.loads((tmp_path / "summary.json").read_text())["status"] == "interrupted"
    res2 = train(standin_config(tmp_path, total_steps=800, resume=True, export=False))
    assert res2.status == "done" and load_checkpoint(tmp_path)["counters"]["steps"] == 800


def test_nan_loss_stops_and_keeps_last_good_checkpoint(tmp_path):
    cfg = standin_config(tmp_path, total_steps=5000, checkpoint_every=500, export=False,
                         env_kwargs={"max_steps": 200, "nan_after": 700})
    good = {}

    def remember(tr):
        if (tmp_path / CHECKPOINT_NAME).exists() and "bytes" not in good:
            good["bytes"] = (tmp_path / CHECKPOINT_NAME).read_bytes()

    res = train(cfg, callbacks=[remember])
    assert res.status == "nan_loss" and res.exit_code == EXIT_NAN
    assert res.summary["steps"] < 5000
    assert (tmp_path / CHECKPOINT_NAME).read_bytes() == good["bytes"]
    ck = load_checkpoint(tmp_path)
    assert ck["counters"]["steps"] == 500
    assert all(torch.isfinite(v).all() for v in ck["loss"].values() if v.is_floating_point())


def test_cli_crossq_replaces_the_recipes_layer_norm_and_a_crossq_run_resumes(tmp_path, monkeypatch):
    """--crossq: the preset's crossq on and, under the residual recipe, its LayerNorm off (an explicit
    --critic-layer-norm with it is refused); the command line holds it; a stand-in CrossQ run
    checkpoints the critics' running statistics and resumes from them."""
    import argparse

    from whipple_rl.trainers.cli import add_arguments, config_from_args

    parser = argparse.ArgumentParser()
    add_arguments(parser)
    cfg = config_from_args(parser.parse_args(["--total-steps", "10", "--out", "x", "--crossq"]))
    assert cfg.preset.crossq and not cfg.preset.critic_layer_norm and "--crossq" in cfg.command
    assert not config_from_args(parser.parse_args(["--total-steps", "10", "--out", "x"])).preset.crossq
    with pytest.raises(ValueError, match="choose one"):
        config_from_args(parser.parse_args(["--total-steps", "10", "--out", "x", "--crossq", "--critic-layer-norm"]))
    from whipple_rl.trainers.standin import standin_config
    from whipple_rl.trainers.trainer import train

    out = tmp_path / "cq"
    preset = standin_config(out).preset.with_(crossq=True)
    assert train(standin_config(out, total_steps=600, preset=preset)).status == "done"
    stats = load_checkpoint(out)["loss"]
    tracked = {k: int(v[0]) for k, v in stats.items() if k.endswith("num_batches_tracked")}
    assert len(tracked) == 3 and min(tracked.values()) > 0   # input and two hidden layers, updated
    assert train(standin_config(out, total_steps=1000, preset=preset, resume=True)).status == "done"
    resumed = load_checkpoint(out)["loss"]
    assert all(int(resumed[k][0]) > n for k, n in tracked.items())
    crossq_compiled = tmp_path / "cq-compiled"
    with pytest.raises(ValueError, match="CrossQ preset .* runs eagerly"):
        train(standin_config(crossq_compiled, total_steps=600, preset=preset, compile_update=True))
    assert not crossq_compiled.exists()   # refused before the run folder is made


def test_cli_train_and_resume(tmp_path, capsys):
    from whipple_rl.cli import main

    out = tmp_path / "cli"
    args = ["train", "--standin-env", "--settings", "prop", "--seed", "1", "--total-steps", "300",
            "--out", str(out), "--workers", "1", "--no-progress"]
    assert main(args) == 0
    # the run stops at the first whole batch (fast preset: 200 steps) at or after --total-steps
    assert json.loads((out / "summary.json").read_text())["steps"] == 400
    args[args.index("300")] = "600"
    assert main(args + ["--resume"]) == 0
    assert load_checkpoint(out)["counters"]["steps"] == 600
    assert "600 steps" in capsys.readouterr().out
    assert main(["train", "--standin-env", "--settings", "nope", "--total-steps", "10", "--out",
                 str(tmp_path / "x")]) == 2


def _report_sigint_disposition(conn):
    import signal

    conn.send(signal.getsignal(signal.SIGINT) == signal.SIG_IGN == signal.getsignal(signal.SIGTERM))
    conn.close()


@pytest.mark.parametrize("method", ["spawn", "fork"])
def test_workers_start_ignoring_ctrl_c_while_the_main_process_keeps_its_handler(method):
    """Inside workers_ignore_stop_signals a started process ignores SIGINT and SIGTERM, but the main process keeps its
    handler between the starts (a Ctrl-C during the workers' start-up must not be lost); the handler
    is back in place after each start and Process.start is restored after the block."""
    import multiprocessing
    import signal

    from whipple_rl.trainers import collection as tr

    ctx = multiprocessing.get_context(method)
    seen = []
    previous = signal.signal(signal.SIGINT, lambda *a: seen.append(1))
    original_start = multiprocessing.process.BaseProcess.start
    try:
        with tr.workers_ignore_stop_signals():
            handler = signal.getsignal(signal.SIGINT)
            parent, child = ctx.Pipe()
            proc = ctx.Process(target=_report_sigint_disposition, args=(child,))
            proc.start()
            child.close()
            assert signal.getsignal(signal.SIGINT) is handler and handler != signal.SIG_IGN
            assert parent.recv() is True            # the child ignores SIGINT and SIGTERM
            proc.join(timeout=60)
            signal.raise_signal(signal.SIGINT)      # reaches the handler inside the block
        assert seen == [1]
        assert multiprocessing.process.BaseProcess.start is original_start
    finally:
        signal.signal(signal.SIGINT, previous)


def test_a_closed_parallel_env_restarted_for_new_ranges_starts_workers_ignoring_ctrl_c():
    """Collection._apply_ranges restarts a closed ParallelEnv before it sets the ranges; the workers
    it starts there ignore SIGINT like those of the first start."""
    import multiprocessing
    import types

    from whipple_rl.trainers import collection as tr

    ctx = multiprocessing.get_context("fork")

    class _ClosedEnv:
        is_closed = True
        ignores = ranges = None

        def start(self):
            parent, child = ctx.Pipe()
            proc = ctx.Process(target=_report_sigint_disposition, args=(child,))
            proc.start()
            child.close()
            self.ignores = parent.recv()
            proc.join(timeout=60)
            self.is_closed = False

        def set_reset_ranges(self, r):
            self.ranges = r

    env = _ClosedEnv()
    collection = types.SimpleNamespace(_pending_ranges="part 2", workers=2, env=env)
    tr.Collection._apply_ranges(collection)
    assert env.ignores is True and env.ranges == "part 2" and collection._pending_ranges is None


@pytest.mark.parametrize("signum_name, message", [("SIGINT", "Ctrl-C: stopping"), ("SIGTERM", "SIGTERM: stopping")])
def test_first_ctrl_c_to_the_process_group_stops_a_multiasync_run(tmp_path, signum_name, message):
    """A real SIGINT to the whole process group (what a terminal's Ctrl-C sends), or SIGTERM to it
    (what a batch scheduler sends to a job's processes), while two MultiAsyncCollector workers run:
    the workers ignore it, the main process stops at its next batch, writes the checkpoint and exits 0
    (one signal, not two)."""
    import os
    import signal
    import subprocess
    import sys
    import time

    out = tmp_path / "run"
    cmd = [sys.executable, "-m", "whipple_rl.cli", "train", "--standin-env", "--settings", "prop",
           "--total-steps", "100000000", "--out", str(out), "--workers", "2", "--no-progress",
           "--checkpoint-every", "100000000"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, start_new_session=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        deadline = time.time() + 180
        # the first log point (2000 steps) is written: the workers are up and batches flow
        while time.time() < deadline and not any((out / "logs").rglob("env_steps_per_s.csv")):
            time.sleep(0.5)
        time.sleep(1.0)
        assert proc.poll() is None, proc.stdout.read().decode()
        os.killpg(proc.pid, getattr(signal, signum_name))
        text = proc.communicate(timeout=90)[0].decode()
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == 0, text
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "interrupted" and summary["steps"] > 0
    assert load_checkpoint(out)["counters"]["steps"] == summary["steps"]
    assert message in text


def test_status_lines_without_progress_bar(tmp_path, capsys):
    """With the bar off, a status line per log point (status_every_s=0); none with status_every_s=None."""
    import re

    res = train(standin_config(tmp_path / "a", total_steps=1500, export=False, status_every_s=0.0))
    assert res.status == "done"
    lines = [ln for ln in capsys.readouterr().out.splitlines() if ln.startswith("step ")]
    steps = [int(re.match(r"step ([\d,]+)/1,500", ln).group(1).replace(",", "")) for ln in lines]
    assert steps == [500, 1000, 1500]                   # log_every=500, batches of 50 steps
    assert lines[-1].startswith("step 1,500/1,500 (100 %)") and "about 0:00:00 left" in lines[-1]
    assert all("part " in ln and "steps/s" in ln and "run time" in ln and "left" in ln for ln in lines)
    train(standin_config(tmp_path / "b", total_steps=1000, export=False, status_every_s=None))
    assert not [ln for ln in capsys.readouterr().out.splitlines() if ln.startswith("step ")]
