"""The learning benchmark: train seeds under a budget, then judge their agents against the paper.

    python benchmarks/learning.py --seeds 0,1,2 --minutes 60 --out lb   # whipple-rl train's default recipe
    python benchmarks/learning.py --recipe paper --seeds 0,1,2 --minutes 60 --out lb-paper   # the paper's
    python benchmarks/learning.py ... --keep-validated      # also find the first agent at the paper's level
    python benchmarks/learning.py ... --quick               # 3 speeds, 1 random ride: a check, not a result
    python benchmarks/learning.py ... --preset-arg utd=0.5 --train-arg min_gap_complete=10000
    python benchmarks/learning.py ... --randomize default   # train on randomised rides (judged nominal)

Each seed trains in ``OUT/<settings>-<preset>-s<seed>/`` (the run folder of ``whipple-rl train``),
one run at a time, with the library's ``whipple_rl.trainers.trainer.train``; a ``--minutes`` budget
is run time (``Trainer.wall_seconds``, summed over resumes), enforced by a callback that sets
``trainer.stop_requested`` (the run then writes its checkpoint and policy and stops cleanly).
Re-running the same command skips seeds whose budget is spent and resumes an interrupted one from
its checkpoint (with its replay buffer unless ``--no-save-buffer``); a larger budget continues
finished seeds. After training, each seed's deployed agent (``policy.pt``) and, with
``--keep-validated``, its validated snapshots are ridden on the benchmark path and the random paths
(``whipple_rl.evaluation.learning``); results go to ``OUT/learning.json`` (its table per seed in
``OUT/learning.md``) and the figures
``OUT/T_benchmark.png``, ``OUT/T_random.png`` and ``OUT/validation_minutes.png``. The rides of a run
are cached in ``OUT/<run>/learning-eval.json``, so an interrupted evaluation also resumes.
SIGTERM (``kill PID``, a batch scheduler's stop) stops the benchmark like Ctrl-C: while a seed
trains, at the run's next batch with a checkpoint (the trainer's own handler); while agents are
ridden, without starting another ride, the agents ridden whole so far cached and the ride workers
stopped (exit code 130).
See docs/learning-benchmark.md.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import shlex
import signal
import sys
import time
from pathlib import Path

EXIT_OK, EXIT_BAD_INPUT, EXIT_INTERRUPTED = 0, 2, 130
#: learning steps a --minutes run may reach at most (the clock stops it long before)
DEFAULT_MAX_STEPS = 100_000_000
#: TrainConfig fields the benchmark sets itself (not accepted by --train-arg), with the flag to use
RESERVED_TRAIN_FIELDS = {"settings": "--settings", "seed": "--seeds", "total_steps": "--steps / --minutes",
                         "out_dir": "--out", "preset": "--preset / --preset-arg", "resume": "(automatic)",
                         "save_buffer": "--no-save-buffer", "keep_validated": "--keep-validated",
                         "progress": "--no-progress", "command": "(automatic)", "env_factory": "(not settable)",
                         "for_part": "(not settable)", "lerp": "(not settable)", "randomization": "--randomize"}
RUN_RECORD = "benchmark.json"        # in each run folder: what the run was started with
EVAL_CACHE = "learning-eval.json"    # in each run folder: its rides (resumable evaluation)
RESULTS = "learning.json"
TABLE = "learning.md"                # the per-seed table of learning.json, in Markdown


class BenchmarkInterrupted(Exception):
    """A run stopped (Ctrl-C) before its budget was spent."""


def say(text: str) -> None:
    """One progress line."""
    print(f"[learning {time.strftime('%H:%M:%S')}] {text}", flush=True)


# -- input ----------------------------------------------------------------------------------------
def parse_seeds(text: str) -> list[int]:
    """``"0,1,2"`` -> ``[0, 1, 2]``; ``"0:3"`` -> ``[0, 1, 2]``; ``ValueError`` otherwise."""
    try:
        if ":" in text:
            a, b = (int(x) for x in text.split(":"))
            seeds = list(range(a, b))
        else:
            seeds = [int(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise ValueError(f"--seeds: expected a comma list of integers (0,1,2) or a range (0:3), got {text!r}") from None
    if not seeds or len(set(seeds)) != len(seeds) or min(seeds) < 0:
        raise ValueError(f"--seeds: expected distinct integers >= 0, got {text!r}")
    return seeds


def parse_overrides(items: list[str] | None, cls, flag: str, reserved: dict | None = None) -> dict:
    """``["utd=0.5", "hidden=[64,64]"]`` -> ``{"utd": 0.5, "hidden": (64, 64)}`` for the fields of the
    dataclass ``cls`` (values read as JSON, else kept as text; lists become tuples); ``ValueError``
    naming the valid fields for an unknown one."""
    names = [f.name for f in dataclasses.fields(cls)]
    reserved = reserved or {}
    out = {}
    for item in items or []:
        key, sep, text = item.partition("=")
        key = key.strip().replace("-", "_")
        if not sep or not key:
            raise ValueError(f"{flag}: expected KEY=VALUE, got {item!r}")
        if key in reserved:
            raise ValueError(f"{flag} {key}: set by the benchmark itself; use {reserved[key]}")
        if key not in names:
            valid = [n for n in names if n not in reserved]
            raise ValueError(f"{flag}: unknown field {key!r}; valid fields: {', '.join(valid)}")
        try:
            value = json.loads(text)
        except json.JSONDecodeError:
            value = text
        out[key] = tuple(value) if isinstance(value, list) else value
    return out


def build_preset(name: str, changes: dict, recipe=None):
    """The preset ``name`` with the critic choice of ``recipe`` (a ``trainers.recipes.Recipe``, if
    given), then ``changes`` (``ValueError`` listing the valid presets / bad values)."""
    from whipple_rl.trainers.presets import get_preset

    preset = get_preset(name)
    if recipe is not None:
        preset = recipe.apply_to(preset)
    if changes:
        preset = preset.with_(**changes)
    return preset


def run_name(settings: str, preset: str, seed: int) -> str:
    return f"{settings}-{preset}-s{seed}"


# -- training ----------------------------------------------------------------------------------
def run_state(run_dir: Path, budget: dict) -> str:
    """``"new"``, ``"resume"`` or ``"finished"`` (budget spent, or stopped by a non-finite loss)."""
    summary = run_dir / "summary.json"
    s = json.loads(summary.read_text()) if summary.is_file() else None
    if s is not None and s.get("status") == "nan_loss":
        return "finished"
    if not (run_dir / "checkpoint.pt").is_file():
        return "new"
    if s is None:
        return "resume"
    return "finished" if budget_spent(s, budget) else "resume"


def budget_spent(summary: dict, budget: dict) -> bool:
    """Has a run whose summary.json is ``summary`` spent ``budget``: ``{"steps": n}``, or
    ``{"minutes": m, "max_steps": n}`` (run time m minutes, or n learning steps reached first)?"""
    steps = int(summary.get("steps") or 0)
    if "steps" in budget:
        return steps >= int(budget["steps"])
    return (float(summary.get("wall_seconds") or 0.0) >= 60.0 * float(budget["minutes"])
            or steps >= int(budget.get("max_steps", DEFAULT_MAX_STEPS)))


def stop_after(seconds: float):
    """A trainer callback that asks the run to stop once its run time reaches ``seconds``."""

    def callback(trainer) -> None:
        if not trainer.stop_requested and trainer.wall_seconds() >= seconds:
            say(f"run time budget ({seconds / 60.0:g} min) spent at step {trainer.steps:,}: stopping the run "
                "(the trainer reports it as interrupted)")
            trainer.stop_requested = True

    return callback


def check_run_record(run_dir: Path, record: dict) -> None:
    """Write the run's record, or check that an existing run was started with the same settings,
    preset and trainer options (``ValueError`` naming the difference)."""
    path = run_dir / RUN_RECORD
    if path.is_file():
        old = json.loads(path.read_text())
        for key in ("settings", "preset", "train_args", "standin_env"):
            if old.get(key) != record.get(key):
                raise ValueError(f"run folder {str(run_dir)!r} was started with {key} {old.get(key)!r}, not "
                                 f"{record.get(key)!r}; choose another --out to compare variants")
    run_dir.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(record, indent=1))


def plain_train_args(train_args: dict) -> dict:
    """``train_args`` as the JSON data ``check_run_record`` compares with a run's saved record: tuples
    as lists, a ``DomainRandomization`` as its ``to_dict()``."""
    from whipple_rl.trainers.randomization import DomainRandomization

    return {k: (v.to_dict() if isinstance(v, DomainRandomization) else list(v) if isinstance(v, tuple) else v)
            for k, v in train_args.items()}


def train_seed(args, seed: int, preset, train_args: dict, budget: dict, run_dir: Path) -> str:
    """Train (or resume) one seed to its budget; returns the run's state afterwards ("finished")."""
    import torch

    from whipple_rl.trainers.trainer import TrainConfig, train

    state = run_state(run_dir, budget)
    if state == "finished":
        say(f"seed {seed}: budget spent, not training ({run_dir})")
        return state
    record = {"settings": args.settings, "preset": preset.to_dict(), "train_args": plain_train_args(train_args),
              "standin_env": bool(args.standin_env)}
    check_run_record(run_dir, record)
    extra = dict(train_args)
    if args.standin_env:   # test seam: the trainer's tiny stand-in env
        from whipple_rl.trainers.standin import StandinRanges, make_standin_env

        extra.update(env_factory=make_standin_env, for_part=StandinRanges.for_part, lerp=StandinRanges.lerp)
    total = int(budget["steps"]) if "steps" in budget else int(budget["max_steps"])
    cfg = TrainConfig(settings=args.settings, seed=seed, total_steps=total, out_dir=str(run_dir), preset=preset,
                      resume=state == "resume", save_buffer=not args.no_save_buffer,
                      keep_validated=args.keep_validated, progress=not args.no_progress,
                      command=args.command, **extra)
    callbacks = [stop_after(60.0 * float(budget["minutes"]))] if "minutes" in budget else []
    what = f"{budget['steps']:,} steps" if "steps" in budget else f"{budget['minutes']:g} minutes"
    say(f"seed {seed}: {'resuming' if state == 'resume' else 'training'} to {what} -> {run_dir}")
    if cfg.compile_update:
        # the seeds train in this one process, and PyTorch keeps at most 8 compiled graphs of the
        # loss per process: without this, a ninth seed would update eagerly (slower, and timed so)
        torch.compiler.reset()
    result = train(cfg, callbacks)
    s = result.summary
    if result.status == "nan_loss":
        say(f"seed {seed}: stopped by a non-finite loss at step {s['steps']:,}; evaluating its last good agent")
        return "finished"
    if not budget_spent(s, budget):
        raise BenchmarkInterrupted(f"seed {seed} stopped at step {s['steps']:,} ({s['wall_seconds'] / 60:.1f} min) "
                                   f"before its budget; run the same command again to resume it")
    say(f"seed {seed}: trained {s['steps']:,} steps in {s['wall_seconds'] / 60:.1f} min, curriculum "
        + (f"complete at step {s['steps_to_curriculum_end']:,}" if s["curriculum_complete"] else
           f"not complete (part {s['curriculum_part']})")
        + f", {s['env_steps_per_s']:.0f} env steps/s, {s['updates_per_s']:.0f} updates/s")
    return "finished"


# -- evaluation -----------------------------------------------------------------------------------
def _load_cache(run_dir: Path, plan) -> dict:
    p = run_dir / EVAL_CACHE
    if p.is_file():
        cache = json.loads(p.read_text())
        if cache.get("plan") == plan.as_dict():
            return cache
    return {"plan": plan.as_dict(), "deployed": None, "snapshots": {}, "first_meeting": None}


def _save_cache(run_dir: Path, cache: dict) -> None:
    tmp = run_dir / (EVAL_CACHE + ".tmp")
    tmp.write_text(json.dumps(cache, indent=1))
    tmp.replace(run_dir / EVAL_CACHE)


def deployed_steps(run_dir: Path) -> int | None:
    """Learning step of the run's deployed agent (policy.pt metadata, else summary.json)."""
    policy = run_dir / "policy.pt"
    if policy.is_file():
        from whipple_rl.explain import read_policy_metadata

        steps = read_policy_metadata(policy).get("steps")
        if steps is not None:
            return int(steps)
    s = json.loads((run_dir / "summary.json").read_text())
    return (s.get("deployed") or {}).get("steps")


def evaluate_seed(run_dir: Path, seed: int, plan, keep_validated: bool, workers: int | None) -> dict:
    """Ride the run's deployed agent on the plan and, with ``keep_validated``, search its snapshots for
    the first agent that meets the paper; cached in the run folder. Returns the evaluation record."""
    from whipple_rl.evaluation.learning import (evaluate_policy, first_meeting_snapshot, paper_verdict,
                                                validated_snapshots)

    cache = _load_cache(run_dir, plan)
    steps = deployed_steps(run_dir)
    spec = str(run_dir / "policy.pt") if (run_dir / "policy.pt").is_file() else str(run_dir)
    dep = cache.get("deployed")
    if dep is None or dep.get("steps") != steps:
        n_rand = len(plan.speeds) * plan.random_rides
        say(f"seed {seed}: riding the deployed agent (step {steps if steps is None else f'{steps:,}'}): benchmark "
            f"path at {len(plan.speeds)} speeds, {n_rand} random-path rides")
        rows = evaluate_policy(spec, f"seed {seed}", plan, workers=workers)
        cache["deployed"] = dep = {"steps": steps, "file": spec, "rows": rows}
        cache["first_meeting"] = None
        _save_cache(run_dir, cache)
    verdict = paper_verdict(dep["rows"], plan.speeds, need_random=plan.random_rides > 0)
    say(f"seed {seed}: deployed agent " + ("meets the paper" if verdict.meets else
                                           f"misses the paper: {'; '.join(verdict.misses[:3])}"
                                           + (" ..." if len(verdict.misses) > 3 else "")))
    first = None
    snaps = validated_snapshots(run_dir) if keep_validated else []
    if snaps:
        say(f"seed {seed}: searching {len(snaps)} validated snapshots for the first agent at the paper's level")
        found = first_meeting_snapshot(snaps, plan, cache=cache["snapshots"], workers=workers, say=say,
                                       on_result=lambda _c: _save_cache(run_dir, cache))
        if found is not None:
            first = {"source": "validated", "step": found["step"], "file": found["file"]}
    if first is None and verdict.meets:   # an upper bound: the first such agent came at this step or before
        first = {"source": "deployed", "step": steps, "file": spec}
    cache["first_meeting"] = first
    _save_cache(run_dir, cache)
    if first is not None:
        say(f"seed {seed}: first agent at the paper's level: step {first['step']:,} ({first['source']})")
    else:
        say(f"seed {seed}: no agent at the paper's level found")
    return {"deployed": dep, "first_meeting": first}


def _rides_of(plan) -> dict:
    """The plan's rides (a baseline rides them as it is, symmetrised or not)."""
    return {k: v for k, v in plan.as_dict().items() if k != "symmetrize"}


def baseline_record(out: Path, name: str, settings: str, plan, workers: int | None) -> dict | None:
    """T(v) of the baseline (``load_policy(name)``, e.g. "lqr") on the plan, cached in OUT."""
    if name == "none":
        return None
    from whipple_rl.evaluation.learning import evaluate_policy, per_speed

    path = out / f"baseline-{name}.json"
    if path.is_file():
        rec = json.loads(path.read_text())
        if rec.get("plan") == _rides_of(plan) and rec.get("settings") == settings:
            return rec
    say(f"baseline {name}: riding the plan ({len(plan.speeds)} speeds)")
    rows = evaluate_policy(name, name, plan, settings=settings, workers=workers, symmetrize=False)
    rec = {"label": name, "settings": settings, "plan": _rides_of(plan), "T_benchmark": per_speed(rows, "benchmark"),
           "T_random": per_speed(rows, "random")}
    path.write_text(json.dumps(rec, indent=1))
    return rec


def write_results(out: Path, records: list, plan, config: dict, baseline: dict | None) -> None:
    from whipple_rl.evaluation.learning import (assemble, markdown_table, plot_T_per_seed,
                                                plot_validation_over_minutes)

    data = assemble(records, plan, config, baseline)
    tmp = out / (RESULTS + ".tmp")
    tmp.write_text(json.dumps(data, indent=1))
    tmp.replace(out / RESULTS)
    (out / TABLE).write_text(markdown_table(data) + "\n")
    plot_T_per_seed(records, baseline, out)
    plot_validation_over_minutes(records, out / "validation_minutes.png")


# -- main -------------------------------------------------------------------------------------
def make_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python benchmarks/learning.py", description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--recipe", default=None,
                   help="what the seeds train unless --settings, --train-arg or --preset-arg say otherwise: "
                        "residual (the default of 'whipple-rl train') or paper (trainers.recipes)")
    p.add_argument("--settings", default=None,
                   help="settings name (any whipple_rl.settings.get_settings accepts; default: the recipe's)")
    p.add_argument("--preset", default="fast", help="training preset (whipple_rl.trainers.presets)")
    p.add_argument("--seeds", default="0,1,2", help="seeds: 0,1,2 or a range 0:3 (default 0,1,2)")
    budget = p.add_mutually_exclusive_group(required=True)
    budget.add_argument("--minutes", type=float, help="run time per seed (minutes)")
    budget.add_argument("--steps", type=int, help="learning steps per seed")
    p.add_argument("--out", required=True, help="benchmark folder (run folders, learning.json, figures)")
    p.add_argument("--keep-validated", action="store_true",
                   help="keep every agent validated after the curriculum end and find the first that meets the paper")
    p.add_argument("--quick", action="store_true", help="evaluate at 3 speeds with 1 random ride each (tests)")
    p.add_argument("--train-arg", action="append", metavar="KEY=VALUE",
                   help="a TrainConfig field (JSON value), e.g. min_gap_complete=10000; repeatable")
    p.add_argument("--preset-arg", action="append", metavar="KEY=VALUE",
                   help="a Preset field (JSON value), e.g. utd=0.5 or hidden=[64,64]; repeatable")
    p.add_argument("--randomize", default="none", metavar="NONE|PRESET|FILE.json",
                   help="domain randomisation of the training rides, as 'whipple-rl train --randomize' "
                        "(the evaluation rides stay nominal; default: none)")
    p.add_argument("--max-steps", type=int, default=DEFAULT_MAX_STEPS,
                   help="with --minutes: learning steps a run may reach at most")
    p.add_argument("--no-save-buffer", action="store_true",
                   help="do not checkpoint the replay buffer (a resumed run then restarts from an empty buffer)")
    p.add_argument("--symmetrize", action="store_true",
                   help="ride the agents mirror-symmetrised, as 'whipple-rl export --symmetrize' ships them")
    p.add_argument("--baseline", default="lqr", help="policy drawn beside the seeds ('lqr'; 'none': no baseline)")
    p.add_argument("--eval-workers", type=int, default=None, help="ride processes (default: 2)")
    p.add_argument("--no-eval", action="store_true", help="train only")
    p.add_argument("--no-progress", action="store_true", help="training status lines instead of a progress bar")
    p.add_argument("--standin-env", action="store_true", help=argparse.SUPPRESS)   # test seam
    return p


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    args = make_parser().parse_args(argv)
    args.command = "python benchmarks/learning.py " + " ".join(shlex.quote(a) for a in argv)
    try:
        from whipple_rl.evaluation.learning import EvaluationPlan, check_budget, run_record
        from whipple_rl.settings import get_settings

        from whipple_rl.trainers.presets import Preset
        from whipple_rl.trainers.randomization import randomization_from_spec
        from whipple_rl.trainers.recipes import default_recipe_name, get_recipe
        from whipple_rl.trainers.trainer import TrainConfig

        recipe = get_recipe(args.recipe or default_recipe_name(args.standin_env))
        args.recipe = recipe.name
        if args.settings is None:
            args.settings = recipe.settings
        get_settings(args.settings)            # ValueError listing the valid settings
        seeds = parse_seeds(args.seeds)
        preset = build_preset(args.preset, parse_overrides(args.preset_arg, Preset, "--preset-arg",
                                                           {"name": "--preset"}), recipe)
        asked = parse_overrides(args.train_arg, TrainConfig, "--train-arg", RESERVED_TRAIN_FIELDS)
        train_args = {k: v for k, v in recipe.train_fields(**asked).items() if k != "settings"}
        randomization = randomization_from_spec(args.randomize)   # ValueError naming the choices
        if randomization is not None:
            train_args["randomization"] = randomization
        TrainConfig(**train_args)              # a bad value fails here, before any training
        defaults = {f.name: f.default for f in dataclasses.fields(TrainConfig)}
        get = lambda k: train_args.get(k, defaults[k])   # noqa: E731
        check_budget(args.minutes, args.steps, preset.init_random_frames, get("min_gap"), preset.utd,
                     get("val_rides"), get("val_ride_steps"))
        if args.baseline != "none" and not args.no_eval:
            from whipple_rl.explain import load_policy

            load_policy(args.baseline, settings=args.settings)   # ValueError naming the valid policies
        if args.max_steps < 1:
            raise ValueError(f"--max-steps must be >= 1, got {args.max_steps}")
        if args.eval_workers is not None and args.eval_workers < 1:
            raise ValueError(f"--eval-workers must be >= 1, got {args.eval_workers}")
    except ValueError as exc:
        print(f"learning benchmark: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    budget = ({"steps": int(args.steps)} if args.steps is not None else
              {"minutes": float(args.minutes), "max_steps": int(args.max_steps)})
    plan = EvaluationPlan.quick(args.symmetrize) if args.quick else EvaluationPlan.paper(args.symmetrize)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    config = {"command": args.command, "recipe": args.recipe, "settings": args.settings, "preset": preset.to_dict(), "seeds": seeds,
              "budget": budget, "train_args": plain_train_args(train_args),
              "keep_validated": bool(args.keep_validated), "save_buffer": not args.no_save_buffer}
    say(f"{len(seeds)} seed(s) of {args.settings}/{args.preset}, "
        + (f"{args.steps:,} steps" if args.steps is not None else f"{args.minutes:g} minutes") + " each -> "
        + str(out) + ("" if args.no_eval else f"; evaluation plan {plan.name!r}"))
    records = []
    baseline = None
    from whipple_rl.trainers.collection import sigint

    # SIGTERM raises KeyboardInterrupt, as Ctrl-C does (the trainer handles both itself while a seed trains)
    with sigint(signal.default_int_handler, also=(signal.SIGTERM,)):
        return _run_seeds(args, seeds, preset, train_args, budget, plan, out, config, records, baseline)


def _run_seeds(args, seeds, preset, train_args, budget, plan, out: Path, config: dict, records: list,
               baseline) -> int:
    try:
        for seed in seeds:
            run_dir = out / run_name(args.settings, args.preset, seed)
            train_seed(args, seed, preset, train_args, budget, run_dir)
            if args.no_eval:
                continue
            if baseline is None and args.baseline != "none":
                try:
                    baseline = baseline_record(out, args.baseline, args.settings, plan, args.eval_workers)
                except Exception as exc:   # the baseline is drawn for comparison only: go on without it
                    say(f"baseline {args.baseline!r} could not be ridden ({type(exc).__name__}: {exc}); "
                        "going on without it")
                    args.baseline = "none"
            evaluation = evaluate_seed(run_dir, seed, plan, args.keep_validated, args.eval_workers)
            records.append(run_record(run_dir, evaluation, plan, budget))
            write_results(out, records, plan, config, baseline)
    except BenchmarkInterrupted as exc:
        say(f"interrupted: {exc}")
        return EXIT_INTERRUPTED
    except KeyboardInterrupt:
        say("interrupted; run the same command again to resume")
        return EXIT_INTERRUPTED
    except ValueError as exc:
        print(f"learning benchmark: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    if not args.no_eval:
        met = sum(r["first_meeting_paper"] is not None for r in records)
        if records:
            print((out / TABLE).read_text(), flush=True)
        say(f"done: {met} of {len(records)} seed(s) reached an agent at the paper's level; "
            f"{out / RESULTS}, {out / TABLE}, {out / 'T_benchmark.png'}, {out / 'validation_minutes.png'}")
    return EXIT_OK


if __name__ == "__main__":
    raise SystemExit(main())
