"""``mbsim campaign``: a packaged (or a user's) scenario's campaign from the command line.

::

    mbsim campaign NAME --runs N --workers W --seed S --out DIR [--backend B] [--quick]
    mbsim campaign --resume DIR [--workers W]

NAME is as for ``mbsim run`` (a packaged scenario, or a ``.py`` file); the scenario's
module-level ``CAMPAIGN`` (:class:`~mbsim.campaign.ScenarioCampaign`) gives the
dispersions, retained series and metrics. ``--scheduler ADDRESS`` runs on a Dask
cluster instead of the local process pool.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from mbsim.campaign.folder import CampaignFolder
from mbsim.campaign.runner import dask_executor, run_campaign
from mbsim.campaign.scenario import ScenarioCampaign
from mbsim.errors import CampaignError

__all__ = ["add_arguments", "main"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``mbsim campaign`` (and this module's docstring as its description)."""
    parser.description = __doc__
    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    parser.add_argument("name", nargs="?", help="a packaged scenario, or a scenario file (.py) "
                                                "with a module-level CAMPAIGN")
    parser.add_argument("--runs", type=int, help="number of runs (default 100)")
    parser.add_argument("--workers", type=int, default=None,
                        help="worker processes (default: the cores)")
    parser.add_argument("--seed", type=int, help="campaign seed (default 0)")
    parser.add_argument("--out", type=Path, help="the campaign's folder")
    parser.add_argument("--backend", choices=["mujoco", "pinocchio"],
                        help="multibody backend (default mujoco)")
    parser.add_argument("--quick", action="store_true", default=None,
                        help="the scenario's short runs")
    parser.add_argument("--resume", type=Path, metavar="DIR",
                        help="resume the campaign in DIR (runs only the runs not done)")
    parser.add_argument("--scheduler", metavar="ADDRESS",
                        help='run on the Dask cluster at ADDRESS (pip install "mbsim[cluster]")')


def main(args: argparse.Namespace) -> int:
    """Run or resume; prints the folder and the count of runs by status."""
    definition = {"NAME": args.name, "--out": args.out, "--runs": args.runs,
                  "--seed": args.seed, "--backend": args.backend, "--quick": args.quick}
    if args.resume is not None:
        given = [k for k, v in definition.items() if v is not None]
        if given:
            raise CampaignError(f"--resume DIR takes no {', '.join(given)}: the folder says "
                                "what it holds (--workers and --scheduler may change)")
        saved = CampaignFolder(args.resume).manifest().get("scenario")
        if not isinstance(saved, dict):
            raise CampaignError(f"{args.resume} was not made by mbsim campaign NAME: resume it "
                                "from Python with run_campaign(campaign, DIR, resume=True)")
        options: dict[str, Any] = {k: saved.get(k) for k in
                                   ("name", "runs", "seed", "backend", "quick")}
        out = args.resume
    else:
        if args.name is None or args.out is None:
            raise CampaignError("give a scenario NAME and --out DIR (or --resume DIR)")
        name = str(Path(args.name).resolve()) if args.name.endswith(".py") else args.name
        options = {"name": name, "runs": 100 if args.runs is None else args.runs,
                   "seed": 0 if args.seed is None else args.seed,
                   "backend": args.backend or "mujoco", "quick": bool(args.quick)}
        out = args.out
    from mbsim.cli import load_scenario

    module = load_scenario(str(options["name"]))
    defaults = getattr(module, "CAMPAIGN", None)
    if not isinstance(defaults, ScenarioCampaign) or not callable(getattr(module, "build", None)):
        raise CampaignError(f"{options['name']} declares no campaign: give it a build(backend, "
                            "...) and a module-level CAMPAIGN = mbsim.campaign.ScenarioCampaign"
                            "(...)")
    campaign = defaults.campaign(module.build, name=Path(str(options["name"])).stem,
                                 runs=options["runs"], seed=options["seed"],
                                 backend=options["backend"], quick=bool(options["quick"]))
    executor = dask_executor(args.scheduler) if args.scheduler else None
    folder = run_campaign(campaign, out, executor=executor, workers=args.workers,
                          resume=args.resume is not None, progress=True,
                          manifest_extra={"scenario": options})
    status = folder.summary_columns()["status"].tolist()
    counts = ", ".join(f"{status.count(s)} {s}" for s in sorted(set(status)))
    print(f"campaign {campaign.name}: {len(status)} runs ({counts}) in {folder.path}")
    print(f"summary: {folder.summary_path}")
    return 0
