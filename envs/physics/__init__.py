"""The physics of the motion-cueing chain, batched, with no reinforcement-learning code.

One concept per module; every module keeps its per-member state and its constants as typed
records (numpy structured types, each field with its unit), and a batch is an array of them
(a batch of one is the single environment):

================  ===========================================================================
``jit``           numba plumbing: record types, argument types, numpy's summation order,
                  threads over member ranges
``frames``        the rotation T, Euler-rate transforms, specific force at a point
``filters``       batched discrete filters (Tustin on physical states) and their discretisation
``washout``       the FSAA classical washout (record ``WASHOUT``)
``hexapod``       SPMS inverse/forward kinematics, position-limit prediction (``KINEMATICS``)
``limiter``       parabolic position-velocity envelope, acceleration limit, the workspace
                  margin, stroke guard (``AXIS_LIMITS``, ``GUARD_SETTINGS``)
``motion_base``   the SPMS-emulation and FSAA motion bases and the cab cues (``BASE``,
                  ``BASE_MODEL``, ``CAB_CUES``)
``perception``    vestibular models (canals, otoliths; ``VESTIBULAR``)
``metrics``       cue-fidelity sums and metrics shared by the reward and the evaluation (``SUMS``)
``kernels``       the whole chain compiled: one member's sim step and interval (``CORE``)
``core``          the batch API: :class:`~.core.MotionCueingCore`, :func:`~.core.simulate`
================  ===========================================================================

Nothing here imports gymnasium; configuration comes from :mod:`washout_gym.envs.config`; the
physics is described in ``docs/physics.md`` (sections cited as §N).
"""
