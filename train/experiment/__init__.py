"""washout_gym.train.experiment: the end-to-end pipeline behind ``washout-gym experiment``.

Tune, fit the context agent, run the policy search and train the learners over seeds, then
evaluate them all on the held-out split (``pipeline``); the experiment's agents folder, the
copies of what it evaluated (``copies``). May import every layer below it; only the
commands import it.
"""
