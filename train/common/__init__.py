"""washout_gym.train.common: what every workflow of ``train`` shares.

One episode's result as a typed row (``episode_row``), the cue-fidelity headline and its
log-ratio score (``headline``), a run's validated setup:
env config, overrides, the scenario split and seeds (``run_config``), and the check of the
optional packages a command needs (``prerequisites``). May import :mod:`washout_gym.envs`
and :mod:`washout_gym.agents`; nothing else of ``train``.
"""
