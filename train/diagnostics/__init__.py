"""washout_gym.train.diagnostics: checks of the physics and the code, not results.

Throughput against CartPole and per-stage cost of the compiled step (``benchmark``,
``stage_profile``), the long soak of random actions (``soak``), the seed report's numbers
recomputed (``seed_check``), the washout's identity check (``identity``) and the SPMS
kinematics report (``kinematics_report``). May import every layer below it (learning, for the
PPO env-share measurement).
"""
