"""``whipple-rl bench``: throughput of the simulation, the path queries and the environment.

Each package contributes one section (a ``run(quick: bool) -> dict`` function in its ``bench``
module); the sections are merged into one flat JSON object. Ratios are measured in the same run.
"""
from __future__ import annotations

import argparse
import importlib
import json
import logging
import os
import sys

SECTIONS = ("whipple_rl.bicycle.bench", "whipple_rl.paths.bench", "whipple_rl.envs.bench",
            "whipple_rl.trainers.bench")


def collect(quick: bool = False, sections: tuple[str, ...] = SECTIONS) -> dict:
    """Run every benchmark section and merge the results into one dict."""
    out: dict = {}
    for name in sections:
        try:
            module = importlib.import_module(name)
        except ModuleNotFoundError as exc:  # a package not built yet
            if exc.name and name.startswith(exc.name):
                continue
            raise
        out.update(module.run(quick=quick, context=out))
    return out


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--json", action="store_true", help="print one JSON object only")
    parser.add_argument("--quick", action="store_true", help="short measurements (for tests)")


def run(args: argparse.Namespace) -> int:
    if args.json:  # TorchRL logs INFO lines (e.g. a replay buffer's storage) to stdout: keep it one JSON object
        # RL_LOGGING_LEVEL is read when torchrl is first imported (here or in a worker process)
        os.environ.setdefault("RL_LOGGING_LEVEL", "WARNING")
        logging.getLogger("torchrl").setLevel(logging.WARNING)
    result = collect(quick=args.quick)
    if args.json:
        json.dump(result, sys.stdout)
        sys.stdout.write("\n")
    else:
        width = max((len(k) for k in result), default=0)
        for key, value in result.items():
            print(f"{key:<{width}}  {value:.6g}" if isinstance(value, float) else f"{key:<{width}}  {value}")
    return 0
