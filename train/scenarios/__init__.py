"""washout_gym.train.scenarios: scenario sets as files and reports.

Reading and writing scenario files and recordings (``scenario_files``), the per-scenario
description printed by ``washout-gym scenarios`` and the evaluation (``scenario_report``),
and flying JSBSim aircraft into recordings (``fly_recordings``). May import
:mod:`washout_gym.train.common`, ``envs`` and ``agents``.
"""
