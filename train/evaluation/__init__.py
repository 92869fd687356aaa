"""washout_gym.train.evaluation: one evaluation of every agent on the same flights.

Which scenarios an evaluation flies (``splits``), flying each agent and its intervals
(``evaluation``), limit use and the comparison at matched use (``limit_use``), the OMCT
frequency response (``omct``), plots (``plots``), the report (``report``) and the headroom
table (``headroom``). May import the tuning layer (the oracle), ``scenarios`` and ``common``;
never the learners or the commands.
"""
