"""The ``whipple-rl`` command.

Each sub-command lives in its own module, which exposes ``add_arguments(parser)`` and
``run(args) -> int``. Only the module of the command being run is imported, so that
``whipple-rl --help`` and light commands start fast (torch is imported only where needed).
"""
from __future__ import annotations

import argparse
import importlib
import sys

#: exit code of a command stopped by Ctrl-C (``robustness`` also by SIGTERM): 128 + SIGINT, as a shell
EXIT_STOPPED = 130

# name -> (module, one-line help)
COMMANDS: dict[str, tuple[str, str]] = {
    "demo": ("whipple_rl.evaluation.demo", "ride the shipped agent around the benchmark path and plot"),
    "bench": ("whipple_rl.bench", "measure simulation, path and environment throughput"),
    "train": ("whipple_rl.trainers.cli", "train a SAC agent with the curriculum"),
    "sweep": ("whipple_rl.trainers.sweep", "train a grid of settings x seeds (local or Ray)"),
    "evaluate": ("whipple_rl.evaluation.cli_evaluate", "speed sweeps of policies on benchmark/random paths"),
    "ride": ("whipple_rl.evaluation.cli_ride", "one ride with figures (and optional animation)"),
    "select": ("whipple_rl.evaluation.cli_select", "rank candidate agents (e.g. train --keep-validated snapshots)"),
    "export": ("whipple_rl.explain.cli_export", "export a trained actor to a self-contained policy file"),
    "explain": ("whipple_rl.explain.cli_explain", "SHAP explanation of a policy on the benchmark slalom"),
    "robustness": ("whipple_rl.evaluation.cli_robustness", "failure rate and distance of policies under perturbations"),
}


def _top_parser() -> argparse.ArgumentParser:
    lines = "\n".join(f"  {name:<10} {help_}" for name, (_, help_) in COMMANDS.items())
    parser = argparse.ArgumentParser(
        prog="whipple-rl",
        description="Path following with the Whipple bicycle by reinforcement learning.",
        epilog="commands:\n" + lines + "\n\nRun 'whipple-rl COMMAND --help' for a command's options.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="store_true", help="print the library version")
    parser.add_argument("command", nargs="?", help="one of: " + ", ".join(COMMANDS))
    return parser


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    top = _top_parser()
    if not argv or argv[0] in ("-h", "--help"):
        top.print_help()
        return 0
    if argv[0] == "--version":
        from whipple_rl import __version__

        print(__version__)
        return 0
    name, rest = argv[0], argv[1:]
    if name not in COMMANDS:
        top.error(f"unknown command {name!r}; choose one of: {', '.join(COMMANDS)}")
    module_name, help_ = COMMANDS[name]
    module = importlib.import_module(module_name)
    parser = argparse.ArgumentParser(prog=f"whipple-rl {name}", description=help_)
    module.add_arguments(parser)
    args = parser.parse_args(rest)
    try:
        return int(module.run(args) or 0)
    except KeyboardInterrupt:   # Ctrl-C: a line instead of a traceback, and the shell's code for it
        print(f"whipple-rl {name}: stopped", file=sys.stderr)
        return EXIT_STOPPED


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
