"""washout_gym.train.tuning: searches that set the washout offline.

The static tuner (CMA-ES over one parameter vector, the limit-use Pareto front: ``static``),
the per-scenario oracle that bounds what any tuning could reach (``oracle``) and the
closed-loop policy search over a feedback policy on the native vector env
(``policy_search``). May import :mod:`washout_gym.train.common` and
:mod:`washout_gym.train.scenarios`; never the evaluation, which scores their results.
"""
