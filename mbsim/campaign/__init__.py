"""Monte Carlo and parameter-sweep campaigns: seeded, resumable, fault-isolated.

A :class:`Campaign` is a build function, the dispersions of its parameters, what to
retain, metrics, a seed and N; :func:`run_campaign` runs it on any executor into a
folder (:mod:`mbsim.campaign.folder`) and resumes it there::

    from mbsim.campaign import Campaign, Retain, Uniform, UniformAttitude, run_campaign
    from mbsim.scenarios import rw_attitude_control as rw

    campaign = Campaign(rw.build, duration=600.0, runs=100, seed=1,
                        dispersions={"sigma_BN": UniformAttitude(max_angle=1.0),
                                     "u_max": Uniform(0.15, 0.25)},
                        retain=[Retain("recorders.guidance.msg", ("sigma_BR",), period=1.0)],
                        metrics=rw.CAMPAIGN.metrics)
    folder = run_campaign(campaign, "out/rw")   # a local process pool over the cores
    folder.summary()                            # one row per run (pandas)

``mbsim campaign NAME --runs N --workers W --seed S --out DIR`` does this for a
packaged scenario with the dispersions it declares (:class:`ScenarioCampaign`).
"""

from mbsim.campaign.campaign import Campaign, Retain
from mbsim.campaign.dispersions import (
    Distribution,
    Elements,
    Inertia,
    KeyedOffsets,
    Normal,
    TruncatedNormal,
    Uniform,
    UniformAttitude,
)
from mbsim.campaign.folder import CampaignFolder
from mbsim.campaign.one_run import RunResult
from mbsim.campaign.runner import SerialExecutor, dask_executor, local_pool, run_campaign
from mbsim.campaign.scenario import ScenarioCampaign

__all__ = ["Campaign", "CampaignFolder", "Distribution", "Elements", "Inertia", "KeyedOffsets",
           "Normal",
           "Retain", "RunResult", "ScenarioCampaign", "SerialExecutor", "TruncatedNormal",
           "Uniform", "UniformAttitude", "dask_executor", "local_pool", "run_campaign"]
