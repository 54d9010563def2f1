"""The ``mbsim`` command line: run scenarios, render their videos, validate and inspect vehicles."""

from __future__ import annotations

import argparse
import importlib
import importlib.util
import json
import sys
from collections.abc import Sequence
from pathlib import Path
from types import ModuleType

from mbsim.errors import ConfigurationError, MbsimError
from mbsim.scenarios import SCENARIOS
from mbsim.video import options as video_options


def load_scenario(name: str) -> ModuleType:
    """The scenario module ``NAME`` of :mod:`mbsim.scenarios`, or the Python file at a path.

    A path is anything ending in ``.py``; its module is registered in
    ``sys.modules`` under ``mbsim_user_scenario_STEM`` (so that dataclasses and
    pickling in it work as in an imported module).
    """
    if name.endswith(".py"):
        path = Path(name).resolve()
        if not path.is_file():
            raise FileNotFoundError(f"scenario file {name} not found (from {Path.cwd()})")
        module_name = f"mbsim_user_scenario_{path.stem}"
        spec = importlib.util.spec_from_file_location(module_name, path)
        if spec is None or spec.loader is None:
            raise ImportError(f"cannot load {path} as a Python module", path=str(path))
        module = importlib.util.module_from_spec(spec)
        sys.modules[module_name] = module
        try:
            spec.loader.exec_module(module)
        except BaseException:
            del sys.modules[module_name]
            raise
        return module
    if name not in SCENARIOS:
        raise FileNotFoundError(f"unknown scenario {name!r}: give one of {', '.join(SCENARIOS)} "
                                "or the path of a Python file (ending in .py)")
    return importlib.import_module(f"mbsim.scenarios.{name}")


def _validate(args: argparse.Namespace) -> int:
    from mbsim.validate import (
        format_linearization_report,
        format_report,
        validate_linearization,
        validate_model,
    )

    check, report = ((validate_linearization, format_linearization_report) if args.linearization
                     else (validate_model, format_report))
    result = check(args.model, samples=args.samples, seed=args.seed)
    print(json.dumps(result, indent=2) if args.json else report(result))
    return 0 if result["passed"] else 1


def _info(args: argparse.Namespace) -> int:
    from mbsim.validate import describe_model

    print(describe_model(args.model))
    return 0


def _run(args: argparse.Namespace) -> int:
    module = load_scenario(args.name)
    if not callable(getattr(module, "main", None)):
        raise ConfigurationError(f"{args.name} has no main(argv): define one that calls "
                                 "mbsim.scenario.scenario_main (as mbsim/scenarios/*.py do)")
    from mbsim.compiled import jit

    if jit.cache_was_stale:
        print("mbsim: first run since install or update: compiling the kernels (about half a "
              "minute, included in this run's wall time; cached for later runs)", file=sys.stderr)
    return int(module.main(args.options) or 0)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="mbsim", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("validate", help="compare the MuJoCo and Pinocchio backends on a vehicle")
    p.add_argument("model", help="MJCF vehicle file")
    p.add_argument("--samples", type=int, default=20, help="random states (default 20)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--linearization", action="store_true",
                   help="compare scene.linearize's analytic and fd methods instead (A, B)")
    p = sub.add_parser("info", help="print a vehicle's bodies, joints, sites and actuators")
    p.add_argument("model", help="MJCF vehicle file")
    p = sub.add_parser("run", help="run a scenario (options after the name go to it; "
                                   "mbsim run NAME --help lists them)")
    p.add_argument("name", help=f"one of {', '.join(SCENARIOS)}, or the path of a scenario "
                                "file (.py) whose main(argv) calls mbsim.scenario.scenario_main")
    p.add_argument("options", nargs=argparse.REMAINDER,
                   help="the scenario's options: --backend, --out, --quick, --video")
    p = sub.add_parser("render", help="render a video of a saved run (OUT/NAME_video.parquet "
                                      "of mbsim run NAME --video) without re-running it")
    video_options.add_render_arguments(p)
    p = sub.add_parser("campaign", help="run (or --resume) a scenario's Monte Carlo campaign")
    from mbsim.campaign.command import add_arguments as add_campaign_arguments

    add_campaign_arguments(p)
    args = parser.parse_args(argv)
    try:
        if args.command == "campaign":
            from mbsim.campaign.command import main as campaign_main

            return campaign_main(args)
        if args.command == "validate":
            return _validate(args)
        if args.command == "info":
            return _info(args)
        if args.command == "render":
            return video_options.render_main(args)
        return _run(args)
    except (MbsimError, FileNotFoundError) as exc:
        print(f"mbsim {args.command}: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
