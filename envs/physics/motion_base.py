"""Motion bases: command limiting, servo response and integration to the cab pose, and the
cab's cues at the pilot's head (SPEC sections 3 and 5; seed sections 2, 5, Figure 10).

Two bases share one compiled step (:func:`base_step_1`):

- the SPMS emulation (:class:`SPMSEmulationBase`) — the seed's scheme: the FSAA driven so that
  it moves like the synergistic six-post system (SPMS). Translational position limits are
  predicted every step from the leg lengths (seed Appendix A, or the exact all-legs method);
  rotational limits are fixed (seed Table 2); velocities are limited on the parabolic envelope
  (Appendix B) and then in acceleration with the lower of the two bases' limits (seed section
  5); the stroke guard (beyond the seed) scales a step back so that no leg leaves its stroke.
- the FSAA on its own (:class:`FSAABase`), provisional, per-axis limits (seed Table 1); its
  "guard" is the hardware end stop: a step is scaled back so no axis passes its position limit.

Pose and velocity layout, ``(B, 6)``: x, y, z [m, m/s; simulator frame S: x fwd, y right,
z UP] and phi, theta, psi [rad, rad/s Euler rates]. The commanded velocities come from the
washout (:mod:`washout_gym.envs.physics.washout`).

Servo: each axis follows its (limited) velocity command through a first-order velocity loop of
bandwidth ``servo_bandwidth`` [rad/s], discretised exactly (ZOH): the FSAA is a velocity-command
system (seed section 2). Position integrates the servo velocity (forward Euler, then the guard).

Order of operations, and why: drift compensation is applied by the washout *before* limiting
(SPEC section 4), so the limiter, not the washout, has the last word on velocity; a stroke-guard
scale-back sets the servo velocity to the velocity actually flown, and the next acceleration
limit starts from it.

Compiled path: the base's constants are one typed record (:class:`BaseModel`), its state
another (:class:`BaseState`: pose, servo velocity, last command and the kinematics of the pose
— its rotation, the cosines and sines of its angles, leg vectors and lengths — computed once
when the pose is reached and reused by the next step's limit prediction, the stroke check, the
cab cues and the washout). :func:`base_step_1` advances one member by one sim step in compiled
code, the stroke guard (:func:`~.limiter.guard_1`) included, for either base; the cab cues are
:func:`cab_cues_step_1`. The classes below are the batch API over the same code.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numba
import numpy as np
from numpy.typing import NDArray

from washout_gym.envs.config import SimConfig
from washout_gym.envs.physics.frames import body_rates_cs, rotation_cs, specific_force_1
from washout_gym.envs.physics.hexapod import (
    KINEMATICS,
    Hexapod,
    Kinematics,
    leg_lengths_1,
    leg_limits_1,
    leg_vectors_1,
)
from washout_gym.envs.physics.jit import A1, A2, A3, B1, F8, record
from washout_gym.envs.physics.limiter import (
    AXIS_LIMITS,
    GUARD_SETTINGS,
    VIOLATION_TOL,
    AxisLimitArrays,
    GuardSettings,
    StrokeGuard,
    acceleration_limit_1,
    axis_margin,
    guard_1,
    lower_acceleration_limits,
    parabolic_limit_1,
    workspace_margin,
)

Array = NDArray[np.float64]
Index = NDArray[np.bool_] | NDArray[np.intp] | None

# Columns of the base's per-member scratch (B, W_SIZE): squared leg lengths of the limit
# prediction, the pose at the start of the step and the step (for the guard).
W_LEN2, W_POSE0, W_STEP, W_SIZE = 0, 6, 12, 18

# Columns a base step writes into a member's row of the step record (core.STEP): the limits it
# used, the margins of the new pose, and its events as 0/1.
L_NEG, L_POS, L_MARGINS, L_ENVELOPE, L_GUARD, L_VIOLATION = range(6)


class BaseModel(NamedTuple):
    """A motion base's constants as the compiled step takes them.

    spms: True for the SPMS emulation, False for the FSAA on its own limits. limits: the
    per-axis position (absolute, Table 2 / Table 1), velocity and acceleration limits.
    kinematics: the SPMS hexapod (also held by the FSAA base, unused there). seed_method: the
    seed's limit prediction (longest/shortest leg) instead of the exact one. guard: the stroke
    guard (FSAA: end stop) is on. guard_settings: its angle limits, standoff, iterations.
    servo_alpha: the servo's ZOH coefficient 1 - exp(-bandwidth dt) [-]. dt: sim step [s].
    """

    spms: bool
    limits: AxisLimitArrays
    kinematics: Kinematics
    seed_method: bool
    guard: bool
    guard_settings: GuardSettings
    servo_alpha: float
    dt: float


BASE_MODEL = record(BaseModel, B1, AXIS_LIMITS, KINEMATICS, B1, B1, GUARD_SETTINGS, F8, F8)
"""The numba type of :class:`BaseModel`."""


class BaseState(NamedTuple):
    """A motion base's state for ``B`` members, advanced in place by :func:`base_step_1`.

    pose: ``(B, 6)`` [m, rad; S frame]. velocity: ``(B, 6)`` the servo (actual) velocity.
    command: ``(B, 6)`` the last limited velocity command [m/s, rad/s]. rotation: ``(B, 3, 3)``
    T of the pose. trig: ``(B, 6)`` cos phi, sin phi, cos theta, sin theta, cos psi, sin psi of
    the pose. legs_vec: ``(B, 6, 3)`` the pose's leg vectors [m, fixed frame]. legs: ``(B, 6)``
    their lengths [m] (NaN on the FSAA). work: ``(B, W_SIZE)`` per-member scratch.
    """

    pose: Array
    velocity: Array
    command: Array
    rotation: Array
    trig: Array
    legs_vec: Array
    legs: Array
    work: Array


BASE_STATE = record(BaseState, A2, A2, A2, A3, A2, A3, A2, A2)
"""The numba type of :class:`BaseState`."""


class CabCuesState(NamedTuple):
    """The cab cues' state and constants: ``prev_velocity`` ``(B, 6)``, ``prev_rate``
    ``(B, 3)`` [rad/s, body axes] of the last step; ``head`` ``(3,)`` the pilot's head [m, cab
    body axes]; ``g`` [m/s²]; ``dt`` [s]."""

    prev_velocity: Array
    prev_rate: Array
    head: Array
    g: float
    dt: float


CAB_CUES_STATE = record(CabCuesState, A2, A2, A1, F8, F8)
"""The numba type of :class:`CabCuesState`."""


@numba.njit(cache=True)
def pose_kinematics_1(m: BaseModel, s: BaseState, b: int) -> None:  # pragma: no cover
    """The kinematics of member ``b``'s pose into its state: trig, rotation and, on the SPMS,
    leg vectors and lengths."""
    p, tr = s.pose, s.trig
    for i in range(3):
        tr[b, 2 * i] = np.cos(p[b, 3 + i])
        tr[b, 2 * i + 1] = np.sin(p[b, 3 + i])
    rotation_cs(tr[b, 0], tr[b, 1], tr[b, 2], tr[b, 3], tr[b, 4], tr[b, 5], s.rotation, b)
    if m.spms:
        leg_vectors_1(p, b, s.rotation, m.kinematics, s.legs_vec)
        leg_lengths_1(s.legs_vec, b, s.legs)
    else:
        for i in range(6):
            s.legs[b, i] = np.nan


@numba.njit(cache=True)
def margin_1(m: BaseModel, s: BaseState, b: int, out: Array,
             col: int) -> float:  # pragma: no cover - compiled
    """The margins of member ``b``'s pose into ``out[b, col:col + 6]`` — legs to the stroke
    [m] (SPMS, whose angles count in the returned value) or axes to the position limits [m,
    rad] (FSAA) — and the smallest of them (negative = outside)."""
    if m.spms:
        return workspace_margin(s.pose, b, s.legs, m.kinematics, m.guard_settings.angle_limits,
                                out, col)
    lo = np.inf
    for a in range(6):
        v = axis_margin(s.pose[b, a], m.limits.position[a])
        out[b, col + a] = v
        lo = min(lo, v)
    return lo


@numba.njit(cache=True)
def _limit_axes(m: BaseModel, s: BaseState, b: int, v_des: Array, vc: int, out: Array,
                cols: NDArray[np.int64]) -> bool:  # pragma: no cover - compiled
    """Position limits (into ``out``), parabolic and acceleration limits, servo: the new
    command and velocity in the state, the step ``work[b, W_STEP..]`` and the pose at the start
    ``work[b, W_POSE0..]``. Returns whether a limit clipped a command."""
    lim, w = m.limits, s.work
    cn, cp = cols[L_NEG], cols[L_POS]
    if m.spms:
        leg_limits_1(s.pose, b, s.legs_vec, m.seed_method, m.kinematics, lim.position, out,
                     cn, cp, w)
    hit = False
    for a in range(6):
        if a >= 3 or not m.spms:
            out[b, cn + a] = -lim.position[a]
            out[b, cp + a] = lim.position[a]
        vd = v_des[b, vc + a]
        vp = parabolic_limit_1(s.pose[b, a], vd, out[b, cn + a], out[b, cp + a],
                               lim.velocity[a], lim.acceleration[a])
        va = acceleration_limit_1(vp, s.command[b, a], lim.acceleration[a], m.dt)
        hit = hit or vp != vd or va != vp
        s.command[b, a] = va
        vs = s.velocity[b, a] + m.servo_alpha * (va - s.velocity[b, a])
        s.velocity[b, a] = vs
        w[b, W_POSE0 + a] = s.pose[b, a]
        w[b, W_STEP + a] = vs * m.dt
    return hit


@numba.njit(cache=True)
def _take_step(m: BaseModel, s: BaseState, b: int, scaled: bool) -> None:  # pragma: no cover
    """Pose := pose at the start + step; where the guard ``scaled`` it, the servo velocity and
    the command become the velocity actually flown."""
    w = s.work
    for a in range(6):
        st = w[b, W_STEP + a]
        if scaled:
            v = st / m.dt
            s.velocity[b, a] = v
            s.command[b, a] = v
        s.pose[b, a] = w[b, W_POSE0 + a] + st


@numba.njit(cache=True)
def _end_stop(m: BaseModel, s: BaseState, b: int) -> bool:  # pragma: no cover - compiled
    """The FSAA's guard: the step is cut so that no axis passes its position limit."""
    w, p = s.work, m.limits.position
    hit = False
    for a in range(6):
        x0 = w[b, W_POSE0 + a]
        target = x0 + w[b, W_STEP + a]
        clipped = min(max(target, -p[a]), p[a])
        hit = hit or clipped != target
        w[b, W_STEP + a] = clipped - x0
    return hit


@numba.njit(cache=True)
def base_step_1(m: BaseModel, s: BaseState, b: int, v_des: Array, vc: int, out: Array,
                cols: NDArray[np.int64]) -> None:  # pragma: no cover - compiled
    """One sim step of member ``b`` under the washout's desired velocity
    ``v_des[b, vc:vc + 6]`` (limits, servo, guard, stroke check; module docstring).

    Writes into ``out[b]`` at the columns ``cols`` (:data:`L_NEG` ...): the position limits
    used (6 + 6) [m, rad; S frame], the new pose's margins (6) and the events (envelope hit,
    guard, violation as 0/1). Advances ``s`` in place.
    """
    hit = _limit_axes(m, s, b, v_des, vc, out, cols)
    guarded = False
    if m.spms:
        _take_step(m, s, b, False)
        pose_kinematics_1(m, s, b)
        low = margin_1(m, s, b, out, cols[L_MARGINS])
        if m.guard and not low >= 0.0:
            guarded = guard_1(s.work, b, W_POSE0, W_STEP, m.kinematics, m.guard_settings)
            _take_step(m, s, b, guarded)
            pose_kinematics_1(m, s, b)
            low = margin_1(m, s, b, out, cols[L_MARGINS])
    else:
        if m.guard:
            guarded = _end_stop(m, s, b)
        _take_step(m, s, b, guarded)
        pose_kinematics_1(m, s, b)
        low = margin_1(m, s, b, out, cols[L_MARGINS])
    out[b, cols[L_ENVELOPE]] = 1.0 if hit else 0.0
    out[b, cols[L_GUARD]] = 1.0 if guarded else 0.0
    out[b, cols[L_VIOLATION]] = 1.0 if low < -VIOLATION_TOL else 0.0


@numba.njit(cache=True)
def cab_cues_step_1(c: CabCuesState, s: BaseState, b: int, out: Array,
                    col: int) -> None:  # pragma: no cover - compiled
    """The cab's cues at the pilot's head for member ``b`` after its base step: specific force
    [m/s², cab body axes] and body rate [rad/s] into ``out[b, col:col + 6]``. The cab's
    acceleration is the finite difference of the servo velocity over the step, its angular
    acceleration that of the body rate; ``c`` is advanced in place."""
    inv_dt = 1.0 / c.dt
    v, pv = s.velocity, c.prev_velocity
    # servo acceleration [m/s², fixed frame, z down]: S is z up
    a0 = (v[b, 0] - pv[b, 0]) * inv_dt
    a1 = (v[b, 1] - pv[b, 1]) * inv_dt
    a2 = (v[b, 2] - pv[b, 2]) * -inv_dt
    tr = s.trig
    w0, w1, w2 = body_rates_cs(tr[b, 0], tr[b, 1], tr[b, 2], tr[b, 3], v[b, 3], v[b, 4],
                               v[b, 5])
    pr = c.prev_rate
    al0 = (w0 - pr[b, 0]) / c.dt
    al1 = (w1 - pr[b, 1]) / c.dt
    al2 = (w2 - pr[b, 2]) / c.dt
    pr[b, 0], pr[b, 1], pr[b, 2] = w0, w1, w2
    out[b, col], out[b, col + 1], out[b, col + 2] = specific_force_1(
        s.rotation, b, a0, a1, a2, w0, w1, w2, al0, al1, al2, c.head, c.g)
    out[b, col + 3], out[b, col + 4], out[b, col + 5] = w0, w1, w2
    for i in range(6):
        pv[b, i] = v[b, i]


_BATCH_COLS = np.array([0, 6, 12, 18, 19, 20], dtype=np.int64)
""":data:`L_NEG` ... columns of the batch API's output rows (:meth:`MotionBase.step`)."""


@numba.njit((BASE_MODEL, BASE_STATE, A2, A2, numba.int64[::1]), cache=True)
def _step_batch(m: BaseModel, s: BaseState, v_des: Array, out: Array,
                cols: NDArray[np.int64]) -> None:  # pragma: no cover - compiled
    for b in range(v_des.shape[0]):
        base_step_1(m, s, b, v_des, 0, out, cols)


@numba.njit((BASE_MODEL, BASE_STATE, A2, numba.int64[::1]), cache=True)
def _margins_batch(m: BaseModel, s: BaseState, out: Array,
                   cols: NDArray[np.int64]) -> None:  # pragma: no cover - compiled
    """The state's limits (at its pose, as the next step will use them) and margins."""
    for b in range(s.pose.shape[0]):
        if m.spms:
            leg_limits_1(s.pose, b, s.legs_vec, m.seed_method, m.kinematics, m.limits.position,
                         out, cols[L_NEG], cols[L_POS], s.work)
        for a in range(6):
            if a >= 3 or not m.spms:
                out[b, cols[L_NEG] + a] = -m.limits.position[a]
                out[b, cols[L_POS] + a] = m.limits.position[a]
        low = margin_1(m, s, b, out, cols[L_MARGINS])
        out[b, cols[L_VIOLATION]] = 1.0 if low < -VIOLATION_TOL else 0.0


@numba.njit((BASE_MODEL, BASE_STATE, numba.int64[::1]), cache=True)
def _kinematics_batch(m: BaseModel, s: BaseState,
                      members: NDArray[np.int64]) -> None:  # pragma: no cover - compiled
    for i in range(members.shape[0]):
        pose_kinematics_1(m, s, members[i])


@dataclass(frozen=True)
class BaseStep:
    """What one base step did, per batch member.

    pose, velocity: ``(B, 6)`` after the step (layout of the module docstring).
    limits_neg, limits_pos: ``(B, 6)`` position limits used this step [m, rad] (S frame).
    margins: ``(B, 6)`` leg margins to the stroke [m] (SPMS) or axis margins to the position
        limits [m, rad] (FSAA); negative = violated.
    envelope_hit: ``(B,)`` the parabolic/velocity envelope or the acceleration limit clipped a
        command on some axis. guard: ``(B,)`` the stroke guard (or end stop) scaled the step.
    violation: ``(B,)`` a leg left its stroke or an axis passed a hardware limit.
    legs: ``(B, 6)`` leg lengths [m] (SPMS; NaN for the FSAA).
    """

    pose: Array
    velocity: Array
    limits_neg: Array
    limits_pos: Array
    margins: Array
    envelope_hit: NDArray[np.bool_]
    guard: NDArray[np.bool_]
    violation: NDArray[np.bool_]
    legs: Array


class MotionBase:
    """A motion base for ``batch`` members: its :class:`BaseModel` and :class:`BaseState`
    records and the batch API over the compiled step (:func:`base_step_1`)."""

    def __init__(self, batch: int, sim: SimConfig, spms: bool, vel_limits: Array,
                 acc_limits: Array, pos_limits: Array) -> None:
        self.batch = batch
        self.dt = sim.dt
        self.v_l = np.ascontiguousarray(vel_limits, dtype=np.float64)     # (6,)
        self.a_l = np.ascontiguousarray(acc_limits, dtype=np.float64)     # (6,)
        self.p_l = np.ascontiguousarray(pos_limits, dtype=np.float64)     # (6,) absolute
        self.servo_alpha = 1.0 - np.exp(-sim.servo_bandwidth * sim.dt)
        self.guard_enabled = sim.stroke_guard
        self.hexapod = Hexapod(sim.spms.geometry, np.asarray(sim.spms.limits.position[:3]))
        self.stroke_guard = StrokeGuard(self.hexapod, angle_limits=self.p_l[3:].copy())
        self.model = BaseModel(spms, AxisLimitArrays(self.p_l, self.v_l, self.a_l),
                               self.hexapod.kinematics, sim.limit_method == "seed",
                               bool(sim.stroke_guard), self.stroke_guard.settings,
                               float(self.servo_alpha), float(sim.dt))
        B = batch
        self.state = BaseState(np.zeros((B, 6)), np.zeros((B, 6)), np.zeros((B, 6)),
                               np.zeros((B, 3, 3)), np.zeros((B, 6)), np.zeros((B, 6, 3)),
                               np.zeros((B, 6)), np.zeros((B, W_SIZE)))
        self.reset()

    @property
    def pose(self) -> Array:
        """``(B, 6)`` the current pose [m, rad; S frame] (the state's array)."""
        return self.state.pose

    @property
    def velocity(self) -> Array:
        """``(B, 6)`` the servo velocity [m/s, rad/s] (the state's array)."""
        return self.state.velocity

    @property
    def command(self) -> Array:
        """``(B, 6)`` the last limited velocity command [m/s, rad/s] (the state's array)."""
        return self.state.command

    @property
    def rotation(self) -> Array:
        """``(B, 3, 3)`` T of the current pose (cab body axes -> fixed frame)."""
        return self.state.rotation

    @property
    def margin_scale(self) -> Array:
        """``(6,)`` what a margin is measured against for normalisation [m or rad]: the half
        stroke (SPMS) or the axis position limits (FSAA)."""
        raise NotImplementedError

    def set_pose(self, pose: Array, idx: Index = None) -> None:
        """Put members ``idx`` (None = all) at ``pose`` [m, rad; S frame] (the kinematics of
        the pose follow); velocity and command are left as they are."""
        members = np.arange(self.batch, dtype=np.int64)
        if idx is not None:
            members = members[idx]
        self.state.pose[members] = pose
        _kinematics_batch(self.model, self.state, members)

    def reset(self, idx: Index = None) -> None:
        """Members ``idx`` (None = all) to neutral, at rest."""
        sel = slice(None) if idx is None else idx
        self.state.velocity[sel] = 0.0
        self.state.command[sel] = 0.0
        self.set_pose(np.zeros(6), idx)

    def step(self, v_desired: Array) -> BaseStep:
        """Advance one sim step under the desired velocity ``(B, 6)`` from the washout."""
        out = np.empty((self.batch, 21))
        _step_batch(self.model, self.state, np.ascontiguousarray(v_desired, dtype=np.float64),
                    out, _BATCH_COLS)
        s = self.state
        return BaseStep(s.pose.copy(), s.velocity.copy(), out[:, 0:6], out[:, 6:12],
                        out[:, 12:18], out[:, 18] != 0.0, out[:, 19] != 0.0,
                        out[:, 20] != 0.0, s.legs.copy())

    def position_limits(self, pose: Array | None = None) -> tuple[Array, Array]:
        """``(neg, pos)`` ``(B, 6)``: the position limits a step from the current pose uses
        [m, rad; S frame] (``pose`` must be None or the current pose)."""
        if pose is not None and pose is not self.state.pose:
            raise ValueError("position_limits: only of the current pose (set_pose first)")
        out = self._limits_and_margins()
        return out[:, 0:6], out[:, 6:12]

    def check(self, pose: Array | None = None) -> tuple[Array, NDArray[np.bool_], Array]:
        """``(margins, violation, legs)`` of the current pose (``pose`` must be None or it):
        ``(B, 6)`` margins [m or rad], ``(B,)`` violation, ``(B, 6)`` leg lengths [m]."""
        if pose is not None and pose is not self.state.pose:
            raise ValueError("check: only of the current pose (set_pose first)")
        out = self._limits_and_margins()
        return out[:, 12:18], out[:, 20] != 0.0, self.state.legs.copy()

    def _limits_and_margins(self) -> Array:
        out = np.zeros((self.batch, 21))
        _margins_batch(self.model, self.state, out, _BATCH_COLS)
        return out


class SPMSEmulationBase(MotionBase):
    """The SPMS emulated on the FSAA (the seed's scheme): limits predicted from the leg
    lengths, rotational limits of seed Table 2, accelerations within the lower of the two
    bases' capabilities, and the stroke guard."""

    def __init__(self, batch: int, sim: SimConfig) -> None:
        spms = sim.spms
        p, v, _ = spms.limits.arrays()
        a = lower_acceleration_limits(spms.limits, sim.fsaa.limits)
        self.method = sim.limit_method
        super().__init__(batch, sim, True, v, a, p)

    @property
    def margin_scale(self) -> Array:
        """``(6,)`` the half stroke (L_max - L_min) / 2 [m] of every leg."""
        g = self.hexapod
        return np.full(6, 0.5 * (g.leg_max - g.leg_min))


class FSAABase(MotionBase):
    """The FSAA on its own per-axis limits (provisional seed Table 1); its guard is the end
    stop (a step is cut at the position limits); it has no legs (NaN)."""

    def __init__(self, batch: int, sim: SimConfig) -> None:
        p, v, a = sim.fsaa.limits.arrays()
        super().__init__(batch, sim, False, v, a, p)

    @property
    def margin_scale(self) -> Array:
        """``(6,)`` the axis position limits [m, rad]."""
        return self.p_l.copy()


def make_base(batch: int, sim: SimConfig) -> MotionBase:
    """The base named by ``sim.base`` ('spms' or 'fsaa')."""
    if sim.base == "spms":
        return SPMSEmulationBase(batch, sim)
    return FSAABase(batch, sim)


@numba.njit((CAB_CUES_STATE, BASE_STATE, A2), cache=True)
def _cues_batch(c: CabCuesState, s: BaseState, out: Array) -> None:  # pragma: no cover
    for b in range(out.shape[0]):
        cab_cues_step_1(c, s, b, out, 0)


class CabCues:
    """The cab's cues at the pilot's head: specific force (gravity through the attitude) and
    angular rate, in cab body axes (SPEC section 3). Compiled: :func:`cab_cues_step_1`.

    Attributes:
        state: the :class:`CabCuesState` record.
    """

    def __init__(self, batch: int, sim: SimConfig) -> None:
        self.dt = sim.dt
        self.g = sim.g
        self.head = np.ascontiguousarray(sim.pilot_head, dtype=np.float64)
        self.state = CabCuesState(np.zeros((batch, 6)), np.zeros((batch, 3)), self.head,
                                  float(sim.g), float(sim.dt))

    def reset(self, idx: Index = None) -> None:
        """Members ``idx`` (None = all) at rest."""
        sel = slice(None) if idx is None else idx
        self.state.prev_velocity[sel] = 0.0
        self.state.prev_rate[sel] = 0.0

    def step(self, base: MotionBase) -> tuple[Array, Array]:
        """The cues of the base's current pose and velocity (after its step): ``(f_sim [m/s²,
        cab body axes], omega_sim [rad/s, cab body axes])``, each ``(B, 3)``."""
        out = np.empty((base.batch, 6))
        _cues_batch(self.state, base.state, out)
        return out[:, :3], out[:, 3:]
