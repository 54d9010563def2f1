"""The paper's scenarios, shipped with the package (``mbsim run NAME``).

Each module has ``build(backend, ...)``, the simulation with its scene and
recorders, whose keyword arguments (initial state, vehicle file, gains, ...;
SI units in its docstring) default to the paper's values, so that a dispersion
needs no edited file; ``run(backend, x, **parameters)``, the metrics and time
series of one run (``x`` sets its length; ``parameters`` go to ``build``);
``plot`` and ``main(argv)``, the command line (:func:`mbsim.scenario.scenario_main`);
``CAMPAIGN``, the dispersions, retained series and metrics of ``mbsim campaign NAME``
(:class:`mbsim.campaign.ScenarioCampaign`).
"""

#: The scenarios' module names, as ``mbsim run`` takes them.
SCENARIOS = ("branching_panels", "rw_attitude_control", "arm_thrusters", "docking",
             "momentum_dumping", "rw_lqr_attitude", "asteroid_landing")
