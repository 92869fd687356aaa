"""washout_gym.envs.util: the utilities every other part uses, and nothing of the RL or physics.

The error classes (``errors``), strict reading of user files with limits on size, depth and
numbers (``reading``), atomic writes and run folders (``io``), text safe to print
(``text``), the progress heartbeat of long work (``progress``) and unit conversions with
their names (``units``). Imports the standard library, numpy, PyYAML and tqdm, and no other
module of washout_gym.
"""
