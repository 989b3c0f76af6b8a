"""Design studies: many runs of one scenario with some fields varied (issue 12).

A study spec (:mod:`~kdmr_core.study.spec`) names scenario fields by path
(:mod:`~kdmr_core.study.paths`) and metrics by their registry names; its designs
(:mod:`~kdmr_core.study.designs`) are the members' parameter values; a member is one
:func:`kdmr_core.run.run_scenario` reduced to its scalar metrics
(:mod:`~kdmr_core.study.members`, the code a Dask worker runs); goals
(:mod:`~kdmr_core.study.goals`) and statistics (:mod:`~kdmr_core.study.stats`) read the
member table. Orchestration (Dask, optuna, the store) lives in ``server/studies``.
"""
