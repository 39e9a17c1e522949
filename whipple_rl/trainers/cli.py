"""``whipple-rl train``: train one SAC agent with the curriculum (see docs/training.md)."""
from __future__ import annotations

import argparse
import sys


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from .presets import PRESETS
    from .recipes import DEFAULT_RECIPE, RECIPES

    parser.add_argument("--recipe", default=None, choices=sorted(RECIPES),
                        help=f"what the run trains unless another flag says otherwise (trainers.recipes): "
                             f"residual (the default: relcurv settings, a 20 deg correction to the LQR, "
                             f"LayerNorm critics, the validation helper) or paper (the paper's method: prop "
                             f"settings, the agent steering alone); default {DEFAULT_RECIPE}")
    parser.add_argument("--settings", default=None,
                        help="settings name (prop, alt1 .. alt5, rel, relsharp, relcurv, relrate; "
                             "default: the recipe's)")
    parser.add_argument("--seed", type=int, default=0, help="random seed")
    parser.add_argument("--total-steps", type=int, required=True,
                        help="learning steps (environment steps over all workers) to reach")
    parser.add_argument("--out", required=True, help="run folder (checkpoint, logs, summary.json, policy)")
    parser.add_argument("--resume", action="store_true", help="continue the run in --out to --total-steps")
    parser.add_argument("--preset", default="fast", choices=sorted(PRESETS), help="hyper-parameter preset")
    parser.add_argument("--save-buffer", action="store_true",
                        help="also checkpoint the replay buffer (TorchRL memmap storage, large)")
    parser.add_argument("--keep-validated", action="store_true",
                        help="write every successful validation after the curriculum end to OUT/validated/ "
                             "(candidates for 'whipple-rl select')")
    parser.add_argument("--mirror-augment", action="store_true",
                        help="store every transition with its mirror image (y -> -y, steering negated) in "
                             "the replay buffer")
    parser.add_argument("--randomize", default="none", metavar="NONE|PRESET|FILE.json",
                        help="domain randomisation of the training rides: none (default), default or "
                             "bicycle-drive (the named ranges of docs/robustness.md) or a JSON file of DomainRandomization fields; "
                             "validation rides stay nominal")
    parser.add_argument("--init-actor", default=None, metavar="SOURCE",
                        help="start from a trained actor instead of a random one: 'pretrained', a run folder, "
                             "a deployed.pt / validated snapshot / checkpoint.pt, or an exported policy file "
                             "(critics start fresh); ignored with --resume")
    parser.add_argument("--start-part", type=int, default=1, choices=(1, 2, 3, 4),
                        help="curriculum part of the first resets (4: the full ranges at once; "
                             "a passed validation in part 4 ends the curriculum)")
    parser.add_argument("--critic-warmup", type=int, default=0, metavar="N",
                        help="the first N updates train the critics only (actor and entropy coefficient "
                             "held), for a run started from --init-actor")
    parser.add_argument("--lr", type=float, default=None, help="override the preset's learning rate")
    parser.add_argument("--actor-lr", type=float, default=None,
                        help="the actor's learning rate, if not the preset's (or --lr): e.g. a small one "
                             "to fine-tune a trained actor")
    parser.add_argument("--alpha-init", type=float, default=None,
                        help="override the preset's initial entropy coefficient")
    parser.add_argument("--validation-gap-after-curriculum", type=int, default=None, metavar="STEPS",
                        help="least learning steps between two validations once the curriculum is complete "
                             "(default: the same as before, 4000); a larger gap spends less of the run on "
                             "validations, which then only pick the --keep-validated snapshots")
    parser.add_argument("--utd", type=float, default=None,
                        help="override the preset's updates per environment step (update-to-data ratio)")
    parser.add_argument("--target-entropy", type=float, default=None, metavar="NATS",
                        help="override the preset's target entropy of the policy (nats; SAC's usual -1 keeps "
                             "about 5 deg of exploration noise on the steering set angle, -3 about 0.7 deg)")
    parser.add_argument("--n-step", type=int, default=None, metavar="N",
                        help="override the preset's n-step transitions: the critics bootstrap N control steps "
                             "ahead (Preset.n_step; 1 is SAC's one-step target)")
    parser.add_argument("--critic-layer-norm", nargs="?", const="on", choices=("on", "off"), default=None,
                        help="on (or the bare flag): LayerNorm after each hidden layer of the two Q networks; "
                             "off: plain ReLU layers; default: the recipe's (residual: on; paper: the preset's)")
    parser.add_argument("--crossq", action="store_true",
                        help="CrossQ instead of SAC's target critics: TorchRL's CrossQLoss, batch-renormalised "
                             "critics (in place of the recipe's LayerNorm), Adam beta1 0.5 (Preset.crossq)")
    parser.add_argument("--compile", action="store_true",
                        help="run the SAC loss under torch.compile with fused Adam: the same updates, "
                             "about 2.5 times faster once compiled (the first update compiles: tens of seconds on 2 cores)")
    parser.add_argument("--validation-helper", choices=("on", "off"), default=None,
                        help="on: a second process rides half of each validation's rides at the same time "
                             "(validation.ValidationHelper); default: the recipe's")
    parser.add_argument("--speed-sampling", choices=("uniform", "arcsine"), default="uniform",
                        help="how training rides draw their speed from the curriculum's range: uniform (the "
                             "paper's) or arcsine (more rides near both ends; validation rides unchanged)")
    parser.add_argument("--validation-speeds", choices=("random", "spread"), default="random",
                        help="random: each validation ride draws its speed from the curriculum's range (the "
                             "paper's); spread: the rides' speeds evenly spaced over it, both ends included")
    parser.add_argument("--actor-average", type=float, default=None, metavar="DECAY",
                        help="validate, keep and ship a moving average of the actor's weights (decay per "
                             "update, e.g. 0.999) instead of the latest actor; training rides still use the "
                             "latest (default: off, the paper's)")
    parser.add_argument("--residual-lqr", type=float, default=None, metavar="DEG",
                        help="residual agent: the agent learns a correction of at most DEG degrees to the LQR "
                             "baseline's steering set angle (the sum clipped to +-70 deg; trainers.residual); "
                             "the exported policy holds both; 0: off, the agent steers alone (default: the "
                             "recipe's, 20 for residual, off for paper)")
    parser.add_argument("--residual-penalty", type=float, default=0.0, metavar="W",
                        help="with --residual-lqr: lower each training step's reward by W * (correction / "
                             "bound)^2, so that a correction must pay for itself in closeness (default 0)")
    parser.add_argument("--residual-speed-power", type=float, default=0.0, metavar="P",
                        help="with --residual-lqr: apply the correction as min(1, v / 7 m/s)^P times itself, "
                             "its authority scheduled on the speed like the LQR's gains (default 0: the "
                             "same bound at every speed; needs settings that observe the speed)")
    parser.add_argument("--export-symmetrize", choices=("on", "off"), default=None,
                        help="on: policy.pt holds the deployed actor mirror-symmetrised, as 'whipple-rl export "
                             "--symmetrize' writes it (default: the recipe's: on for residual, off for paper)")
    parser.add_argument("--export-speed-power", type=float, default=None, metavar="P",
                        help="a residual agent's policy.pt applies its correction as min(1, v / 7 m/s)^P times "
                             "itself, as 'whipple-rl export --residual-speed-power P' writes it (default: the "
                             "recipe's: 2 for residual; -1: as trained)")
    parser.add_argument("--checkpoint-every", type=int, default=25_000, help="steps between checkpoints")
    parser.add_argument("--workers", type=int, default=None, help="override the preset's env workers")
    parser.add_argument("--no-progress", action="store_true",
                        help="no tqdm progress bar; a one-line status on stdout about once a minute instead")
    # test seam: train on the tiny stand-in env of whipple_rl.trainers.standin (tests, docs)
    parser.add_argument("--standin-env", action="store_true", help=argparse.SUPPRESS)


def resolve_recipe(args: argparse.Namespace) -> None:
    """Fill the arguments left unset (None) from the run's recipe, in place: ``args.recipe``,
    ``settings``, ``residual_lqr`` (0 becomes None: off), ``critic_layer_norm``, ``validation_helper``,
    ``export_symmetrize`` and ``export_speed_power`` (-1 becomes None: as trained; the recipe's
    power applies to a residual agent only). A run on the stand-in env (a test seam) defaults to the ``paper`` recipe."""
    from .recipes import default_recipe_name, get_recipe

    recipe = get_recipe(args.recipe or default_recipe_name(getattr(args, "standin_env", False)))
    args.recipe = recipe.name
    asked = {}
    if args.settings is not None:
        asked["settings"] = args.settings
    if args.residual_lqr is not None:
        asked["residual_lqr_deg"] = args.residual_lqr or None          # 0: off
    if args.validation_helper is not None:
        asked["val_helper"] = args.validation_helper == "on"
    if args.export_symmetrize is not None:
        asked["export_symmetrize"] = args.export_symmetrize == "on"
    if args.export_speed_power is not None:
        asked["export_speed_power"] = None if args.export_speed_power == -1 else args.export_speed_power
    fields = recipe.train_fields(**asked)
    args.settings, args.residual_lqr = fields["settings"], fields["residual_lqr_deg"]
    args.validation_helper = "on" if fields["val_helper"] else "off"
    args.export_symmetrize = "on" if fields["export_symmetrize"] else "off"
    args.export_speed_power = fields["export_speed_power"]
    if args.critic_layer_norm is None and recipe.critic_layer_norm is not None:
        # CrossQ's batch renormalisation takes the place of the recipe's LayerNorm
        args.critic_layer_norm = "on" if recipe.critic_layer_norm and not args.crossq else "off"


def config_from_args(args: argparse.Namespace):
    from whipple_rl.settings import get_settings

    from .presets import get_preset
    from .randomization import randomization_from_spec
    from .trainer import TrainConfig

    resolve_recipe(args)
    get_settings(args.settings)  # ValueError listing the valid names
    preset = get_preset(args.preset)
    if args.workers is not None:
        preset = preset.with_(workers=args.workers,
                              frames_per_batch=max(args.workers, preset.frames_per_batch // args.workers * args.workers))
    overrides = (("lr", args.lr), ("alpha_init", args.alpha_init), ("utd", args.utd),
                 ("target_entropy", args.target_entropy), ("n_step", args.n_step))
    changes = {k: v for k, v in overrides if v is not None}
    if args.critic_layer_norm is not None:
        changes["critic_layer_norm"] = args.critic_layer_norm == "on"
    if args.crossq:
        changes["crossq"] = True
    if changes:
        preset = preset.with_(**changes)  # ValueError for values <= 0
    if args.critic_warmup < 0:
        raise ValueError(f"--critic-warmup must be >= 0, got {args.critic_warmup}")
    gap = args.validation_gap_after_curriculum
    if gap is not None and gap < 0:
        raise ValueError(f"--validation-gap-after-curriculum must be >= 0, got {gap}")
    if args.total_steps < 0:
        raise ValueError(f"--total-steps must be >= 0, got {args.total_steps}")
    randomization = randomization_from_spec(getattr(args, "randomize", "none"))  # ValueError naming the choices
    extra = {}
    if getattr(args, "standin_env", False):
        from .standin import StandinRanges, make_standin_env

        extra = dict(env_factory=make_standin_env, for_part=StandinRanges.for_part, lerp=StandinRanges.lerp)
    return TrainConfig(settings=args.settings, seed=args.seed, total_steps=args.total_steps, out_dir=args.out,
                       preset=preset, resume=args.resume, save_buffer=args.save_buffer,
                       checkpoint_every=args.checkpoint_every, progress=not args.no_progress,
                       keep_validated=args.keep_validated, mirror_augment=args.mirror_augment,
                       init_actor=args.init_actor, start_part=args.start_part, critic_warmup=args.critic_warmup,
                       actor_lr=args.actor_lr, min_gap_complete=gap, compile_update=args.compile,
                       randomization=randomization, val_helper=args.validation_helper == "on",
                       val_speeds=args.validation_speeds, speed_sampling=args.speed_sampling,
                       actor_average=args.actor_average, residual_lqr_deg=args.residual_lqr,
                       residual_penalty=args.residual_penalty, residual_speed_power=args.residual_speed_power,
                       export_symmetrize=args.export_symmetrize == "on", export_speed_power=args.export_speed_power,
                       command=_command_line(args), **extra)


def _command_line(args: argparse.Namespace) -> str:
    """The run's command, rebuilt from its arguments (recorded in summary.json and the exported policy)."""
    import shlex

    parts = ["whipple-rl", "train", "--recipe", args.recipe, "--settings", args.settings, "--seed", str(args.seed),
             "--total-steps", str(args.total_steps), "--out", str(args.out), "--preset", args.preset]
    if args.resume:
        parts.append("--resume")
    if args.save_buffer:
        parts.append("--save-buffer")
    if args.keep_validated:
        parts.append("--keep-validated")
    if args.mirror_augment:
        parts.append("--mirror-augment")
    if getattr(args, "randomize", "none") != "none":
        parts += ["--randomize", args.randomize]
    if args.init_actor is not None:
        parts += ["--init-actor", args.init_actor]
    if args.start_part != 1:
        parts += ["--start-part", str(args.start_part)]
    if args.critic_warmup:
        parts += ["--critic-warmup", str(args.critic_warmup)]
    if args.lr is not None:
        parts += ["--lr", repr(args.lr)]
    if args.actor_lr is not None:
        parts += ["--actor-lr", repr(args.actor_lr)]
    if args.alpha_init is not None:
        parts += ["--alpha-init", repr(args.alpha_init)]
    if args.utd is not None:
        parts += ["--utd", repr(args.utd)]
    if args.target_entropy is not None:
        parts += ["--target-entropy", repr(args.target_entropy)]
    if args.n_step is not None:
        parts += ["--n-step", str(args.n_step)]
    if args.critic_layer_norm is not None:
        parts += ["--critic-layer-norm", args.critic_layer_norm]
    if args.crossq:
        parts.append("--crossq")
    if args.compile:
        parts.append("--compile")
    if args.validation_gap_after_curriculum is not None:
        parts += ["--validation-gap-after-curriculum", str(args.validation_gap_after_curriculum)]
    parts += ["--validation-helper", args.validation_helper]
    if args.speed_sampling != "uniform":
        parts += ["--speed-sampling", args.speed_sampling]
    if args.validation_speeds != "random":
        parts += ["--validation-speeds", args.validation_speeds]
    if args.actor_average is not None:
        parts += ["--actor-average", repr(args.actor_average)]
    parts += ["--residual-lqr", "0" if args.residual_lqr is None else repr(args.residual_lqr)]
    if args.residual_penalty:
        parts += ["--residual-penalty", repr(args.residual_penalty)]
    if args.residual_speed_power:
        parts += ["--residual-speed-power", repr(args.residual_speed_power)]
    parts += ["--export-symmetrize", args.export_symmetrize]
    parts += ["--export-speed-power", "-1" if args.export_speed_power is None else repr(args.export_speed_power)]
    if args.checkpoint_every != 25_000:
        parts += ["--checkpoint-every", str(args.checkpoint_every)]
    if args.workers is not None:
        parts += ["--workers", str(args.workers)]
    return " ".join(shlex.quote(p) for p in parts)


def run(args: argparse.Namespace) -> int:
    from .checkpoint import CheckpointError
    from .trainer import EXIT_ERROR, train

    try:
        cfg = config_from_args(args)
        result = train(cfg)
    except (CheckpointError, ValueError) as exc:
        print(f"whipple-rl train: error: {exc}", file=sys.stderr)
        return EXIT_ERROR
    s = result.summary
    print(f"{result.status}: {s['steps']} steps, {s['updates']} updates, part {s['curriculum_part']}, "
          f"curriculum {'complete at step ' + str(s['steps_to_curriculum_end']) if s['curriculum_complete'] else 'not complete'}, "
          f"{s['env_steps_per_s']:.0f} steps/s, {s['updates_per_s']:.0f} updates/s -> {args.out}")
    return result.exit_code
