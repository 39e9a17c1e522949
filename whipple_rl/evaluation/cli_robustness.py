"""``whipple-rl robustness``: the robustness suite (whipple_rl.evaluation.robustness) for one or more policies.

    whipple-rl robustness --policy P1,P2,... [--quick] [--json] [--families noise,delay,...] [--path FILE] --out DIR

Writes DIR/robustness.json (``results``: one row per family, level and policy; ``rides``: one row per
ride), robustness_failure_rate.png and robustness_mean_distance.png, and prints the table. Each ride's
row goes to DIR/robustness-rides.jsonl as soon as it ends: stopped by Ctrl-C or SIGTERM (exit code
130), the same command with ``--resume`` rides only what is missing.
"""
from __future__ import annotations

import json
import signal
import sys

from whipple_rl.evaluation._cli import add_policy_argument, eprint, fail, to_jsonable, unique_labels, write_json


def add_arguments(parser) -> None:
    add_policy_argument(parser, multiple=True)
    parser.add_argument("--quick", action="store_true",
                        help="three levels per family, two 20 s rides per level (a check in minutes)")
    parser.add_argument("--families", default=None,
                        help="comma list of families (default: all: noise, delay, actuator, bicycle, push, start)")
    parser.add_argument("--path", default=None, metavar="FILE",
                        help="ride your own path instead of the benchmark and random paths: a .json file of "
                             "elements or a .csv of waypoints x, y in m (see docs/robustness.md)")
    parser.add_argument("--speeds", default=None,
                        help="speeds in m/s for the benchmark (or --path) rides, v1,v2,... "
                             "(default: 3,5,7; --quick: 3)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the random paths and the noise (default: 0)")
    parser.add_argument("--workers", type=int, default=None, help="processes (default: 2 or the core count)")
    parser.add_argument("--out", default="whipple-rl-robustness", help="output folder (default: ./whipple-rl-robustness)")
    parser.add_argument("--json", action="store_true", help="print robustness.json's results to stdout")
    parser.add_argument("--no-progress", action="store_true",
                        help="no progress bar: a status line on stderr about once a minute instead")
    parser.add_argument("--no-figures", action="store_true", help="write robustness.json only")
    parser.add_argument("--resume", action="store_true",
                        help="reuse the rides in DIR/robustness-rides.jsonl (of a stopped run, or of other policies) "
                             "and ride only the missing ones")


def robustness(policies, out, quick=False, families=None, path_file=None, speeds=None, seed=0, workers=None,
               settings=None, figures=True, progress=True, labels=None, resume=False) -> dict:
    """Run the suite and write ``out/robustness.json`` (and figures); returns the record. Every ride
    also goes to ``out/robustness-rides.jsonl`` when it ends (``run_suite``'s journal; ``resume``
    reuses the rides already there)."""
    import dataclasses
    from pathlib import Path

    import whipple_rl
    from whipple_rl.evaluation.metrics import parse_speeds
    from whipple_rl.evaluation.robustness import FULL_PLAN, JOURNAL_NAME, QUICK_PLAN, plot_suite, run_suite

    labels = labels or unique_labels(list(policies))
    plan = QUICK_PLAN if quick else FULL_PLAN
    plan = dataclasses.replace(plan, seed=int(seed))
    if speeds is not None:
        plan = dataclasses.replace(plan, benchmark_speeds=tuple(parse_speeds(speeds)))
    if path_file is not None:
        from whipple_rl.paths.files import load_path_file

        plan = dataclasses.replace(plan, path=load_path_file(path_file), path_name=Path(path_file).name)
    if isinstance(families, str):
        families = [f.strip() for f in families.split(",") if f.strip()]
    out = Path(out)
    record = run_suite(list(policies), labels=labels, quick=quick, plan=plan, families=families,
                       settings=settings, workers=workers, progress=progress, journal=out / JOURNAL_NAME,
                       resume=resume)
    record["library_version"] = whipple_rl.__version__
    record["units"] = {"distance": "m", "speed": "m/s", "wall_time": "s"}
    record["figures"] = []
    if figures:
        tag = " (quick)" if quick else ""
        record["figures"] = [
            str(plot_suite(record["results"], out / "robustness_failure_rate.png", "failure_rate",
                           title=f"share of failed rides per family{tag}")),
            str(plot_suite(record["results"], out / "robustness_mean_distance.png", "mean_distance",
                           title=f"mean distance (m) over the rides that did not fail{tag}"))]
    write_json(record, out / "robustness.json")
    return record


def run(args) -> int:
    from whipple_rl.evaluation.robustness import JOURNAL_NAME, format_table, read_journal
    from whipple_rl.evaluation.policies import split_policy_list

    from whipple_rl.trainers.collection import sigint

    try:
        with sigint(signal.default_int_handler, also=(signal.SIGTERM,)):   # SIGTERM stops like Ctrl-C
            policies = split_policy_list(args.policy)
            record = robustness(policies, args.out, quick=args.quick, families=args.families,
                                path_file=args.path, speeds=args.speeds, seed=args.seed, workers=args.workers,
                                settings=args.settings, figures=not args.no_figures,
                                progress=not args.no_progress, resume=args.resume)
    except (ValueError, FileNotFoundError, NotImplementedError, ImportError) as exc:
        return fail(str(exc))
    except KeyboardInterrupt:
        journal = f"{args.out}/{JOURNAL_NAME}"
        eprint(f"stopped: {len(read_journal(journal))} rides are kept in {journal}; the same command with "
               "--resume rides the rest")
        return 130   # whipple_rl.cli.EXIT_STOPPED
    if args.json:
        json.dump(to_jsonable({"results": record["results"], "wall_time_s": record["wall_time_s"],
                               "quick": record["quick"]}), sys.stdout, indent=1)
        sys.stdout.write("\n")
    else:
        print(format_table(record["results"]))
    reused = f", {record['reused_rides']} of them from {JOURNAL_NAME}" if record["reused_rides"] else ""
    eprint(f"wrote {args.out}/robustness.json ({len(record['rides'])} rides{reused}, {record['control_steps']} "
           f"control steps, {record['wall_time_s']:.1f} s)")
    return 0
