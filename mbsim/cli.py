"""The ``mbsim`` command line: run the paper's scenarios, validate and inspect vehicles."""

from __future__ import annotations

import argparse
import importlib.util
import json
import sys
from collections.abc import Sequence
from pathlib import Path
from types import ModuleType

from mbsim.errors import MbsimError

# The paper's scenarios, as files in the repository's examples/ folder.
SCENARIOS = ("branching_panels", "rw_attitude_control", "arm_thrusters")


def load_scenario(name: str) -> ModuleType:
    """Import examples/NAME.py from the repository (beside the package) or the current folder."""
    candidates = [Path(__file__).resolve().parents[1] / "examples", Path.cwd() / "examples"]
    for folder in candidates:
        path = folder / f"{name}.py"
        if path.is_file():
            spec = importlib.util.spec_from_file_location(f"mbsim_example_{name}", path)
            if spec is None or spec.loader is None:
                raise ImportError(f"cannot load {path} as a Python module", path=str(path))
            module = importlib.util.module_from_spec(spec)
            spec.loader.exec_module(module)
            return module
    raise FileNotFoundError(f"examples/{name}.py not found in {', '.join(map(str, candidates))}: "
                            "run mbsim from a checkout of the repository")


def _validate(args: argparse.Namespace) -> int:
    from mbsim.validate import format_report, validate_model

    result = validate_model(args.model, samples=args.samples, seed=args.seed)
    print(json.dumps(result, indent=2) if args.json else format_report(result))
    return 0 if result["passed"] else 1


def _info(args: argparse.Namespace) -> int:
    from mbsim.validate import describe_model

    print(describe_model(args.model))
    return 0


def _run(args: argparse.Namespace, rest: list[str]) -> int:
    if args.name not in SCENARIOS:
        print(f"mbsim run: unknown scenario {args.name!r}; available: {', '.join(SCENARIOS)}",
              file=sys.stderr)
        return 2
    from mbsim.compiled import jit

    if jit.cache_was_stale:
        print("mbsim: first run since install or update: compiling the kernels (about half a "
              "minute, included in this run's wall time; cached for later runs)", file=sys.stderr)
    return int(load_scenario(args.name).main(rest) or 0)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="mbsim", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("validate", help="compare the MuJoCo and Pinocchio backends on a vehicle")
    p.add_argument("model", help="MJCF vehicle file")
    p.add_argument("--samples", type=int, default=20, help="random states (default 20)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p = sub.add_parser("info", help="print a vehicle's bodies, joints, sites and actuators")
    p.add_argument("model", help="MJCF vehicle file")
    p = sub.add_parser("run", help="run a paper scenario (options after the name go to it)")
    p.add_argument("name", help=", ".join(SCENARIOS))
    args, rest = parser.parse_known_args(argv)
    if args.command != "run" and rest:
        parser.error(f"unrecognized arguments: {' '.join(rest)}")
    try:
        if args.command == "validate":
            return _validate(args)
        if args.command == "info":
            return _info(args)
        return _run(args, rest)
    except (MbsimError, FileNotFoundError) as exc:
        print(f"mbsim {args.command}: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
