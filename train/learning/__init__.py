"""washout_gym.train.learning: agents that learn from the env.

Stable-Baselines3 training with checkpoints and selection on the validation split
(``training``), the context agent's fit (``context``) and the single-file CleanRL-style PPO
that shows the env works without SB3 (``cleanrl_ppo``). May import the evaluation (to select
checkpoints on validation), tuning, scenarios and common.
"""
