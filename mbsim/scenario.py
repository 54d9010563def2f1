"""The command line shared by the paper's scenario scripts in examples/."""

from __future__ import annotations

import argparse
import json
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

__all__ = ["scenario_main"]


def scenario_main(argv: Sequence[str] | None, *, name: str, doc: str | None,
                  run: Callable[[str, float], dict[str, Any]],
                  plot: Callable[[dict[str, Any], Path], list[Path]],
                  summary: Callable[[dict[str, Any]], str],
                  full: float, quick: float, quick_help: str) -> int:
    """Parse ``--backend``, ``--out`` and ``--quick``; run; write figures and metrics.

    ``run(backend, duration)`` returns a dict whose ``"series"`` entry holds the
    time histories (plotted, not written) and whose other entries are the
    metrics written to ``OUT/NAME.json`` (at least ``derivative_evaluations``,
    ``wall_s``, ``us_per_evaluation``); ``duration`` is ``full`` or ``quick``.
    """
    parser = argparse.ArgumentParser(prog=f"mbsim run {name}", description=doc,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--backend", default="mujoco", choices=["mujoco", "pinocchio"])
    parser.add_argument("--out", type=Path, default=Path("out"),
                        help="output folder (default out/)")
    parser.add_argument("--quick", action="store_true", help=quick_help)
    args = parser.parse_args(argv)
    result = run(args.backend, quick if args.quick else full)
    args.out.mkdir(parents=True, exist_ok=True)
    figures = plot(result, args.out)
    metrics = {k: v for k, v in result.items() if k != "series"}
    (args.out / f"{name}.json").write_text(json.dumps(metrics, indent=2))
    print(f"{name} ({args.backend}): {summary(metrics)}; {metrics['derivative_evaluations']} "
          f"evaluations, {metrics['wall_s']:.2f} s wall ({metrics['us_per_evaluation']:.1f} "
          "us/evaluation)")
    for path in figures:
        print(f"figure: {path}")
    return 0
