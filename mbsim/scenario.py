"""The command line shared by scenarios: the paper's (:mod:`mbsim.scenarios`) and a user's.

A scenario is a Python module whose ``main(argv)`` calls :func:`scenario_main`;
``mbsim run NAME`` runs one of the paper's, ``mbsim run path/to/file.py`` a user's.
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

from mbsim import timeseries
from mbsim.errors import ConfigurationError
from mbsim.video import options as video

__all__ = ["scenario_main"]

# The metrics every run reports; the command line prints them.
_REQUIRED_METRICS = ("derivative_evaluations", "wall_s", "us_per_evaluation")


def scenario_main(argv: Sequence[str] | None, *, name: str, doc: str | None,
                  run: Callable[[str, float], dict[str, Any]],
                  units: Mapping[str, str],
                  plot: Callable[[dict[str, Any], Path], list[Path]] | None = None,
                  summary: Callable[[dict[str, Any]], str] | None = None,
                  full: float, quick: float, quick_help: str) -> int:
    """Parse ``--backend``, ``--out``, ``--quick`` and the video options
    (:mod:`mbsim.video.options`); run; write data, figures, metrics and the video.

    ``run(backend, x)`` (``x`` is ``full`` or, with ``--quick``, ``quick``: a duration in
    s, or whatever single quantity sets the scenario's length) returns a dict whose
    ``"series"`` entry holds the time histories, ``{"t": (n,) s, name: (n, ...)}``, and
    whose other entries are the metrics, at least ``derivative_evaluations``,
    ``wall_s`` and ``us_per_evaluation``. Written to ``OUT``:

    - ``NAME.parquet``: the series, one column per component (:mod:`mbsim.timeseries`),
      ``units`` (one per series but ``t``) in its metadata;
    - ``NAME.json``: the metrics;
    - the figures ``plot(result, OUT)`` returns (none without ``plot``).

    ``summary(metrics)`` is the line printed after the run (none without ``summary``).
    """
    parser = argparse.ArgumentParser(prog=f"mbsim run {name}", description=doc,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--backend", default="mujoco", choices=["mujoco", "pinocchio"],
                        help="multibody backend (default mujoco)")
    parser.add_argument("--out", type=Path, default=Path("out"),
                        help="output folder (default out/)")
    parser.add_argument("--quick", action="store_true", help=quick_help)
    video.add_run_arguments(parser)
    args = parser.parse_args(argv)
    with video.capture_for(args) as captured:
        result = run(args.backend, quick if args.quick else full)
    missing = [k for k in ("series", *_REQUIRED_METRICS) if k not in result]
    if missing:
        raise ConfigurationError(f"scenario {name}: run() returned no {', '.join(missing)}; "
                                 "add them to the dict it returns")
    args.out.mkdir(parents=True, exist_ok=True)
    data = timeseries.write_parquet(args.out / f"{name}.parquet", result["series"], units)
    figures = plot(result, args.out) if plot is not None else []
    metrics = {k: v for k, v in result.items() if k != "series"}
    (args.out / f"{name}.json").write_text(json.dumps(metrics, indent=2))
    line = f"{name} ({args.backend}): "
    if summary is not None:
        line += f"{summary(metrics)}; "
    print(f"{line}{metrics['derivative_evaluations']} evaluations, {metrics['wall_s']:.2f} s "
          f"wall ({metrics['us_per_evaluation']:.1f} us/evaluation)")
    print(f"data: {data}")
    for path in figures:
        print(f"figure: {path}")
    if captured is not None:
        for path in video.write_video(captured, args, result["series"], units, name, args.out):
            print(f"video: {path}")
    return 0
