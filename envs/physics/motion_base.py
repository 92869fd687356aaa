"""Motion bases: command limiting, servo response and integration to the cab pose, and the
cab's cues at the pilot's head (docs/physics.md §3 and §5; seed sections 2, 5, Figure 10).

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
(docs/physics.md §4), so the limiter, not the washout, has the last word on velocity; a stroke-guard
scale-back sets the servo velocity to the velocity actually flown, and the next acceleration
limit starts from it.

Compiled path: a base's constants are one typed record (:data:`BASE_MODEL`), a member's state
another (:data:`BASE`: pose, servo velocity, last command and the kinematics of the pose — its
rotation, the cosines and sines of its angles, leg vectors and lengths — computed once when the
pose is reached and reused by the next step's limit prediction, the stroke check, the cab cues
and the washout). :func:`base_step_1` advances one member by one sim step in compiled code,
the stroke guard (:func:`~.limiter.guard_1`, or for its common case of a step stopped where it
stands :func:`_guard_stops`, after which the next step keeps the limits it predicted) included,
for either base; the cab cues are
:func:`cab_cues_step_1` (record :data:`CAB_CUES`). The classes below are the batch API over the
same code.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from washout_gym.envs.config import SimConfig
from washout_gym.envs.physics.frames import body_rates_cs, rotation_cs, specific_force_1
from washout_gym.envs.physics.hexapod import (
    KINEMATICS,
    LIMIT_SCRATCH,
    Hexapod,
    leg_lengths_1,
    leg_limits_1,
    leg_vectors_1,
)
from washout_gym.envs.physics.jit import A2, I1, Record, kernel, records, struct
from washout_gym.envs.physics.limiter import (
    AXIS_LIMITS,
    GUARD_SCRATCH,
    GUARD_SETTINGS,
    VIOLATION_TOL,
    StrokeGuard,
    acceleration_limit_1,
    axis_margin,
    closed_form_alpha_1,
    guard_1,
    lower_acceleration_limits,
    parabolic_limit_1,
    workspace_margin,
)

Array = NDArray[np.float64]
Index = NDArray[np.bool_] | NDArray[np.intp] | None

# Where a base step writes into a member's step record (core.STEP), relative to the first of
# the columns it is given: the limits it used, the margins of the new pose, its events as 0/1.
L_NEG, L_POS, L_MARGINS, L_ENVELOPE, L_GUARD, L_VIOLATION = range(6)

BASE_MODEL = struct([("spms", np.bool_), ("seed_method", np.bool_), ("guard", np.bool_),
                     ("servo_alpha", np.float64), ("dt", np.float64), ("limits", AXIS_LIMITS),
                     ("kinematics", KINEMATICS), ("guard_settings", GUARD_SETTINGS)])
"""A motion base's constants (record type). spms: the SPMS emulation (else the FSAA on its own
limits). seed_method: the seed's limit prediction (longest/shortest leg) instead of the exact
one. guard: the stroke guard (FSAA: end stop) is on. servo_alpha: the servo's ZOH coefficient
1 - exp(-bandwidth dt) [-]. dt: sim step [s]. limits: position (absolute; Table 2 / Table 1),
velocity and acceleration limits. kinematics: the SPMS hexapod (unused by the FSAA).
guard_settings: the guard's angle limits, standoff, iterations."""

BASE = struct([("pose", np.float64, (6,)), ("velocity", np.float64, (6,)),
               ("command", np.float64, (6,)), ("rotation", np.float64, (3, 3)),
               ("trig", np.float64, (6,)), ("legs_vec", np.float64, (6, 3)),
               ("legs", np.float64, (6,)), ("pose0", np.float64, (6,)),
               ("legs_vec0", np.float64, (6, 3)), ("trig0", np.float64, (6,)),
               ("rotation0", np.float64, (3, 3)), ("legs0", np.float64, (6,)),
               ("step", np.float64, (6,)), ("len2", np.float64, (LIMIT_SCRATCH,)),
               ("guard_scratch", np.float64, (GUARD_SCRATCH,)),
               ("limits_kept", np.bool_)])
"""One member's motion base (record type), advanced in place by :func:`base_step_1`. pose [m,
rad; S frame]; velocity: the servo (actual) velocity [m/s, rad/s]; command: the last limited
velocity command; rotation: T of the pose; trig: cos phi, sin phi, cos theta, sin theta, cos psi,
sin psi of the pose; legs_vec: the pose's leg vectors [m, fixed frame]; legs: their lengths [m]
(NaN on the FSAA); pose0, legs_vec0, trig0, rotation0, legs0, step, len2, guard_scratch: work
space of a step (the start pose and its kinematics, which a step the stroke guard stops where it
stands keeps; the step [m, rad], the limit prediction's (squared leg lengths [m²] first), the
stroke guard's); limits_kept:
the pose has not moved since the last step's limits were written to its step record (the
stroke guard stopped that step where it stood), so the next step takes them as they are."""

CAB_CUES = struct([("prev_velocity", np.float64, (6,)), ("prev_rate", np.float64, (3,))])
"""One member's cab cues (record type): the servo velocity [m/s, rad/s] and body rate [rad/s,
body axes] of the last step."""

CAB_CUES_MODEL = struct([("head", np.float64, (3,)), ("g", np.float64), ("dt", np.float64)])
"""The cab cues' constants (record type): the pilot's head [m, cab body axes], g [m/s²], dt [s]."""

_MODELS, _BASES = records(BASE_MODEL), records(BASE)


@kernel()
def pose_kinematics_1(m: Record, s: Record) -> None:  # pragma: no cover - compiled
    """The kinematics of a member's pose into its record: trig, rotation and, on the SPMS, leg
    vectors and lengths."""
    p, tr = s.pose, s.trig
    s.limits_kept = False               # a pose that moved (or was set) has limits of its own
    for i in range(3):
        tr[2 * i] = np.cos(p[3 + i])
        tr[2 * i + 1] = np.sin(p[3 + i])
    rotation_cs(tr[0], tr[1], tr[2], tr[3], tr[4], tr[5], s.rotation)
    if m.spms:
        leg_vectors_1(p, s.rotation, m.kinematics, s.legs_vec)
        leg_lengths_1(s.legs_vec, s.legs)
    else:
        for i in range(6):
            s.legs[i] = np.nan


@kernel()
def margin_1(m: Record, s: Record, out: Array, col: int) -> float:  # pragma: no cover
    """The margins of a member's pose into ``out[col:col + 6]`` — legs to the stroke [m]
    (SPMS, whose angles count in the returned value) or axes to the position limits [m, rad]
    (FSAA) — and the smallest of them (negative = outside)."""
    if m.spms:
        return workspace_margin(s.pose, s.legs, m.kinematics, m.guard_settings.angle_limits,
                                out, col)
    lo = np.inf
    for a in range(6):
        v = axis_margin(s.pose[a], m.limits.position[a])
        out[col + a] = v
        lo = min(lo, v)
    return lo


@kernel()
def limits_1(m: Record, s: Record, out: Array, cn: int, cp: int) -> None:  # pragma: no cover
    """The position limits a step from a member's pose uses, into ``out[cn:cn + 6]`` (neg)
    and ``out[cp:cp + 6]`` (pos) [m, rad; S frame]: translations predicted from the legs
    (SPMS), otherwise and for the angles the absolute limits."""
    lim = m.limits.position
    if m.spms:
        leg_limits_1(s.pose, s.legs_vec, m.seed_method, m.kinematics, lim, out, cn, cp, s.len2)
    for a in range(6):
        if a >= 3 or not m.spms:
            out[cn + a] = -lim[a]
            out[cp + a] = lim[a]


@kernel()
def _limit_axes(m: Record, s: Record, v_des: Array, vc: int, out: Array, cn: int,
                cp: int) -> bool:  # pragma: no cover - compiled
    """Position limits (into ``out``; where the last step left the pose where it stood, the
    limits it wrote there, which are this pose's bit for bit), parabolic and acceleration
    limits, servo: the new command and velocity in the record, the step and the start pose
    in its scratch. Returns whether a limit clipped a command. ``out`` is the member's step
    record, the same array at every step."""
    lim = m.limits
    if not s.limits_kept:               # else out holds this pose's limits (_guard_stops)
        limits_1(m, s, out, cn, cp)
    hit = False
    for a in range(6):
        vd = v_des[vc + a]
        vp = parabolic_limit_1(s.pose[a], vd, out[cn + a], out[cp + a], lim.velocity[a],
                               lim.acceleration[a])
        va = acceleration_limit_1(vp, s.command[a], lim.acceleration[a], m.dt)
        hit = hit or vp != vd or va != vp
        s.command[a] = va
        vs = s.velocity[a] + m.servo_alpha * (va - s.velocity[a])
        s.velocity[a] = vs
        s.pose0[a] = s.pose[a]
        s.step[a] = vs * m.dt
    if m.spms and m.guard:
        s.legs_vec0[:, :] = s.legs_vec      # the start pose's, which the guard needs
        s.trig0[:] = s.trig                 # and the rest of its kinematics (_guard_stops)
        s.rotation0[:, :] = s.rotation
        s.legs0[:] = s.legs
    return hit


@kernel()
def _take_step(m: Record, s: Record, scaled: bool) -> None:  # pragma: no cover - compiled
    """Pose := pose at the start + step; where the guard ``scaled`` it, the servo velocity and
    the command become the velocity actually flown."""
    for a in range(6):
        st = s.step[a]
        if scaled:
            v = st / m.dt
            s.velocity[a] = v
            s.command[a] = v
        s.pose[a] = s.pose0[a] + st


@kernel()
def _guard_stops(m: Record, s: Record) -> bool:  # pragma: no cover - compiled
    """The stroke guard's common case, taken without :func:`~.limiter.guard_1`'s search: the
    start pose lies inside and the closed form (:func:`~.limiter.closed_form_alpha_1`) of
    the step that would leave the stroke is exactly 0 (in the steady state of random
    actions about 99 % of the guard's activations: the pose stands at a stroke end, within
    the standoff, and the step heads out). Then ``guard_1`` computes, bit for bit, a step
    scaled by that 0 (its first trial is the start pose itself, inside; its bracket's first
    closed form is the same call, so it has converged; the start pose is inside, so the
    scale stays): this function scales the step so, takes it (:func:`_take_step`) and gives
    the pose the start pose's kinematics, which the step kept (``trig0`` ...; the pose is the
    start pose bit for bit: each coordinate plus a signed zero). Returns False, with nothing
    changed, where the case does not hold, or where a coordinate of the start pose is -0.0 or
    a step not finite (the sum could then differ in the sign of a zero), for the caller to
    run ``guard_1``. ``tests/test_motion_base.py`` checks it against ``guard_1``."""
    g = m.guard_settings
    alpha = closed_form_alpha_1(s.pose0, s.step, s.legs_vec0, s.legs_vec, m.kinematics,
                                g.angle_limits, g.standoff)
    if alpha != 0.0:
        return False
    for a in range(6):
        x = s.pose0[a]
        if not np.isfinite(s.step[a]) or (x == 0.0 and np.signbit(x)):
            return False
    if not workspace_margin(s.pose0, s.legs0, m.kinematics, g.angle_limits,
                            s.guard_scratch, 0) >= 0.0:
        return False
    for a in range(6):
        s.step[a] = alpha * s.step[a]
    _take_step(m, s, True)
    s.trig[:] = s.trig0
    s.rotation[:, :] = s.rotation0
    s.legs_vec[:, :] = s.legs_vec0
    s.legs[:] = s.legs0
    s.limits_kept = True
    return True


@kernel()
def _end_stop(m: Record, s: Record) -> bool:  # pragma: no cover - compiled
    """The FSAA's guard: the step is cut so that no axis passes its position limit."""
    p = m.limits.position
    hit = False
    for a in range(6):
        x0 = s.pose0[a]
        target = x0 + s.step[a]
        clipped = min(max(target, -p[a]), p[a])
        hit = hit or clipped != target
        s.step[a] = clipped - x0
    return hit


@kernel()
def base_step_1(m: Record, s: Record, v_des: Array, vc: int, out: Array,
                col: int) -> None:  # pragma: no cover - compiled
    """One sim step of one member (its :data:`BASE` record ``s``; constants ``m``) under the
    washout's desired velocity ``v_des[vc:vc + 6]`` (limits, servo, guard, stroke check;
    module docstring).

    Writes into ``out`` from column ``col`` on (:data:`L_NEG` ...): the position limits used
    (6 + 6) [m, rad; S frame], the new pose's margins (6) and the events (envelope hit,
    guard, violation as 0/1).
    """
    cn, cp, cm = col + 6 * L_NEG, col + 6 * L_POS, col + 6 * L_MARGINS
    ce = col + 6 * L_MARGINS + 6
    hit = _limit_axes(m, s, v_des, vc, out, cn, cp)
    guarded = False
    if m.spms:
        _take_step(m, s, False)
        pose_kinematics_1(m, s)
        low = margin_1(m, s, out, cm)
        if m.guard and not low >= 0.0:
            guarded = True
            if not _guard_stops(m, s):
                guard_1(s.pose0, s.step, s.legs_vec0, s.legs_vec, m.kinematics,
                        m.guard_settings, s.guard_scratch)
                _take_step(m, s, True)
                pose_kinematics_1(m, s)
            low = margin_1(m, s, out, cm)
    else:
        if m.guard:
            guarded = _end_stop(m, s)
        _take_step(m, s, guarded)
        pose_kinematics_1(m, s)
        low = margin_1(m, s, out, cm)
    out[ce] = 1.0 if hit else 0.0
    out[ce + 1] = 1.0 if guarded else 0.0
    out[ce + 2] = 1.0 if low < -VIOLATION_TOL else 0.0


@kernel()
def cab_cues_step_1(c: Record, cm: Record, s: Record, out: Array,
                    col: int) -> None:  # pragma: no cover - compiled
    """The cab's cues at the pilot's head for one member after its base step (:data:`BASE`
    record ``s``): specific force [m/s², cab body axes] and body rate [rad/s] into
    ``out[col:col + 6]``. The cab's acceleration is the finite difference of the servo
    velocity over the step, its angular acceleration that of the body rate; ``c`` (its
    :data:`CAB_CUES` record) is advanced in place; ``cm`` the :data:`CAB_CUES_MODEL`."""
    inv_dt = 1.0 / cm.dt
    v, pv = s.velocity, c.prev_velocity
    # servo acceleration [m/s², fixed frame, z down]: S is z up
    a0 = (v[0] - pv[0]) * inv_dt
    a1 = (v[1] - pv[1]) * inv_dt
    a2 = (v[2] - pv[2]) * -inv_dt
    tr = s.trig
    w0, w1, w2 = body_rates_cs(tr[0], tr[1], tr[2], tr[3], v[3], v[4], v[5])
    pr = c.prev_rate
    al0 = (w0 - pr[0]) / cm.dt
    al1 = (w1 - pr[1]) / cm.dt
    al2 = (w2 - pr[2]) / cm.dt
    pr[0], pr[1], pr[2] = w0, w1, w2
    out[col], out[col + 1], out[col + 2] = specific_force_1(
        s.rotation, a0, a1, a2, w0, w1, w2, al0, al1, al2, cm.head, cm.g)
    out[col + 3], out[col + 4], out[col + 5] = w0, w1, w2
    for i in range(6):
        pv[i] = v[i]


_COLS = 21   # the batch API's output row: limits (12), margins (6), events (3)


@kernel((_MODELS, _BASES, I1, A2))
def _margins_batch(m: np.ndarray, s: np.ndarray, members: NDArray[np.int64],
                   out: Array) -> None:  # pragma: no cover - compiled
    """The limits a step from each member's pose would use, its margins and violation."""
    for i in range(members.shape[0]):
        b = members[i]
        limits_1(m[0], s[b], out[i], 0, 6)
        low = margin_1(m[0], s[b], out[i], 12)
        out[i, 20] = 1.0 if low < -VIOLATION_TOL else 0.0


@kernel((_MODELS, _BASES, I1))
def _kinematics_batch(m: np.ndarray, s: np.ndarray,
                      members: NDArray[np.int64]) -> None:  # pragma: no cover - compiled
    for i in range(members.shape[0]):
        pose_kinematics_1(m[0], s[members[i]])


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
    """A motion base for ``batch`` members: its :data:`BASE_MODEL` record, its members'
    :data:`BASE` records (which the core's compiled step advances, :func:`base_step_1`) and
    their batch API: pose, limits, margins.

    ``state``: an array of ``batch`` :data:`BASE` records to work in (a field of a larger
    record, e.g. the core's); default: its own.
    """

    def __init__(self, batch: int, sim: SimConfig, spms: bool, vel_limits: Array,
                 acc_limits: Array, pos_limits: Array, state: np.ndarray | None = None) -> None:
        self.batch = batch
        self.dt = sim.dt
        self.v_l = np.ascontiguousarray(vel_limits, dtype=np.float64)     # (6,)
        self.a_l = np.ascontiguousarray(acc_limits, dtype=np.float64)     # (6,)
        self.p_l = np.ascontiguousarray(pos_limits, dtype=np.float64)     # (6,) absolute
        self.servo_alpha = 1.0 - np.exp(-sim.servo_bandwidth * sim.dt)
        self.hexapod = Hexapod(sim.spms.geometry, np.asarray(sim.spms.limits.position[:3]))
        self.stroke_guard = StrokeGuard(self.hexapod, angle_limits=self.p_l[3:].copy())
        m = np.zeros(1, dtype=BASE_MODEL)
        m["spms"], m["seed_method"] = spms, sim.limit_method == "seed"
        m["guard"], m["servo_alpha"], m["dt"] = bool(sim.stroke_guard), self.servo_alpha, sim.dt
        m["limits"]["position"], m["limits"]["velocity"] = self.p_l, self.v_l
        m["limits"]["acceleration"] = self.a_l
        m["kinematics"] = self.hexapod.kinematics
        m["guard_settings"] = self.stroke_guard.settings
        self.model = m
        """``(1,)`` the :data:`BASE_MODEL` record."""
        self.state = np.zeros(batch, dtype=BASE) if state is None else state
        if self.state.shape != (batch,) or self.state.dtype != BASE:
            raise ValueError(f"state must be ({batch},) records of BASE")
        self.reset()

    @property
    def pose(self) -> Array:
        """``(B, 6)`` the current pose [m, rad; S frame] (a view of the records)."""
        return self.state["pose"]

    @property
    def velocity(self) -> Array:
        """``(B, 6)`` the servo velocity [m/s, rad/s] (a view of the records)."""
        return self.state["velocity"]

    @property
    def command(self) -> Array:
        """``(B, 6)`` the last limited velocity command [m/s, rad/s] (a view)."""
        return self.state["command"]

    @property
    def rotation(self) -> Array:
        """``(B, 3, 3)`` T of the current pose (cab body axes -> fixed frame), a view."""
        return self.state["rotation"]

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
        self.state["pose"][members] = pose
        _kinematics_batch(self.model, self.state, members)

    def reset(self, idx: Index = None) -> None:
        """Members ``idx`` (None = all) to neutral, at rest."""
        sel = slice(None) if idx is None else idx
        self.state["velocity"][sel] = 0.0
        self.state["command"][sel] = 0.0
        self.set_pose(np.zeros(6), idx)

    def position_limits(self, pose: Array | None = None,
                        idx: Index = None) -> tuple[Array, Array]:
        """``(neg, pos)`` ``(B, 6)`` (or of members ``idx``): the position limits a step from
        the current pose uses [m, rad; S frame] (``pose``: None, or the current pose)."""
        self._only_current(pose)
        out = self._limits_and_margins(idx)
        return out[:, 0:6], out[:, 6:12]

    def check(self, pose: Array | None = None,
              idx: Index = None) -> tuple[Array, NDArray[np.bool_], Array]:
        """``(margins, violation, legs)`` of the current pose (of members ``idx``; ``pose``:
        None, or the current pose): margins [m or rad], violation, leg lengths [m]."""
        self._only_current(pose)
        out = self._limits_and_margins(idx)
        legs = self.state["legs"] if idx is None else self.state["legs"][idx]
        return out[:, 12:18], out[:, 20] != 0.0, np.array(legs)

    def _only_current(self, pose: Array | None) -> None:
        if pose is not None and not np.array_equal(pose, self.state["pose"]):
            raise ValueError("only of the current pose: set_pose first")

    def _limits_and_margins(self, idx: Index) -> Array:
        members = np.arange(self.batch, dtype=np.int64)
        if idx is not None:
            members = np.ascontiguousarray(members[idx])
        out = np.zeros((members.size, _COLS))
        _margins_batch(self.model, self.state, members, out)
        return out


class SPMSEmulationBase(MotionBase):
    """The SPMS emulated on the FSAA (the seed's scheme): limits predicted from the leg
    lengths, rotational limits of seed Table 2, accelerations within the lower of the two
    bases' capabilities, and the stroke guard."""

    def __init__(self, batch: int, sim: SimConfig, state: np.ndarray | None = None) -> None:
        spms = sim.spms
        p, v, _ = spms.limits.arrays()
        a = lower_acceleration_limits(spms.limits, sim.fsaa.limits)
        self.method = sim.limit_method
        super().__init__(batch, sim, True, v, a, p, state)

    @property
    def margin_scale(self) -> Array:
        """``(6,)`` the half stroke (L_max - L_min) / 2 [m] of every leg."""
        g = self.hexapod
        return np.full(6, 0.5 * (g.leg_max - g.leg_min))


class FSAABase(MotionBase):
    """The FSAA on its own per-axis limits (provisional seed Table 1); its guard is the end
    stop (a step is cut at the position limits); it has no legs (NaN)."""

    def __init__(self, batch: int, sim: SimConfig, state: np.ndarray | None = None) -> None:
        p, v, a = sim.fsaa.limits.arrays()
        super().__init__(batch, sim, False, v, a, p, state)

    @property
    def margin_scale(self) -> Array:
        """``(6,)`` the axis position limits [m, rad]."""
        return self.p_l.copy()


def make_base(batch: int, sim: SimConfig, state: np.ndarray | None = None) -> MotionBase:
    """The base named by ``sim.base`` ('spms' or 'fsaa'), in ``state`` if given."""
    if sim.base == "spms":
        return SPMSEmulationBase(batch, sim, state)
    return FSAABase(batch, sim, state)


class CabCues:
    """The cab's cues at the pilot's head: specific force (gravity through the attitude) and
    angular rate, in cab body axes (docs/physics.md §3): the records the core's compiled step
    advances (:func:`cab_cues_step_1`).

    ``state``: an array of ``batch`` :data:`CAB_CUES` records to work in; default: its own.

    Attributes:
        state: the ``(B,)`` :data:`CAB_CUES` records. model: ``(1,)`` the
            :data:`CAB_CUES_MODEL` record.
    """

    def __init__(self, batch: int, sim: SimConfig, state: np.ndarray | None = None) -> None:
        self.dt = sim.dt
        self.g = sim.g
        self.head = np.ascontiguousarray(sim.pilot_head, dtype=np.float64)
        self.model = np.zeros(1, dtype=CAB_CUES_MODEL)
        self.model["head"], self.model["g"], self.model["dt"] = self.head, sim.g, sim.dt
        self.state = np.zeros(batch, dtype=CAB_CUES) if state is None else state
        if self.state.shape != (batch,) or self.state.dtype != CAB_CUES:
            raise ValueError(f"state must be ({batch},) records of CAB_CUES")
        self.reset()

    def reset(self, idx: Index = None) -> None:
        """Members ``idx`` (None = all) at rest."""
        sel = slice(None) if idx is None else idx
        self.state["prev_velocity"][sel] = 0.0
        self.state["prev_rate"][sel] = 0.0
