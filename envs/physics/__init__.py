"""The physics of the motion-cueing chain, batched, with no reinforcement-learning code.

One concept per module; every state array has a leading batch axis (a batch of one is the
single environment):

================  ===========================================================================
``jit``           numba plumbing: argument types, argument normalisation
``frames``        the rotation T, Euler-rate transforms, specific force at a point
``filters``       batched discrete filters (Tustin on physical states)
``washout``       the FSAA classical washout
``hexapod``       SPMS inverse/forward kinematics and position-limit prediction
``limiter``       parabolic position-velocity envelope, acceleration limit, stroke guard
``motion_base``   the SPMS-emulation and FSAA motion bases, servo, cab cues
``perception``    vestibular models (canals, otoliths)
``metrics``       cue-fidelity metrics shared by the reward and the evaluation
``core``          the whole chain, one sim step (:class:`~.core.MotionCueingCore`)
``kernels``       the fused compiled sim step
================  ===========================================================================

Nothing here imports gymnasium; configuration comes from :mod:`washout_gym.envs.config`.
"""
