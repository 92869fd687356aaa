"""The observation: one table of blocks that drives the observation space, the observation
itself and the table in the env's docstring (a test checks that docstring against
:func:`markdown_table`).

Each agent step the env's compiled step writes, per member, a row of *signals* (:data:`SIGNALS`:
named quantities in SI units — the aircraft cues now, the last sim step's perceived cue, the
cab's pose and velocity, margins, predicted limits, the action in force, the last interval's
errors, the multi-timescale features of the aircraft cues); a :class:`Block` shows one signal
to the agent, divided by its scale. An env config's ``observation.blocks`` chooses which
blocks the observation holds (default: all).
The scales come from the configuration and the motion base (:class:`Scales`), not from code:
gravity, the perception thresholds, the base's position and velocity limits and what its
margins are measured against; the choices of this table (:data:`FORCE_SCALE`,
:data:`CUE_SCALE`, the typical aircraft body rate :data:`RATE_SCALE`, the error's
:data:`ERROR_SCALE` and the features' :data:`FEATURE_SCALE`) are named here. The blocks an env
config may choose are named in :data:`~washout_gym.envs.config.observation.BLOCK_NAMES`.

Adding a block: a row in :data:`BLOCKS` naming an existing signal, or a new signal in
:data:`SIGNALS` computed by the env's compiled step (:func:`washout_gym.envs.episodes.signals_1`)
— a quantity of the interval, or one kept per member and updated every sim step there (e.g.
filters of the aircraft cues).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from gymnasium import spaces
from numpy.typing import ArrayLike, NDArray

from washout_gym.envs.config.action import MAX_ACTIONS
from washout_gym.envs.config.observation import BLOCK_NAMES
from washout_gym.envs.cue_features import N_FEATURES
from washout_gym.envs.physics.jit import A2, F4_2, Record, kernel, records, struct

Array = NDArray[np.float64]

OBS_BOUND = 10.0
"""Observations are clipped to [-OBS_BOUND, OBS_BOUND] (finite Box bounds)."""

RATE_SCALE = 0.35
"""A brisk aircraft body rate [rad/s] (20 deg/s): the aircraft-rate block's scale."""

FORCE_SCALE = 0.5
"""The aircraft-force block's scale [g]: half a g of specific force (beyond upright 1 g) reads 1."""

CUE_SCALE = 10.0
"""The perceived-cue block's scale [thresholds]: a cue at 10 perception thresholds reads 1."""

ERROR_SCALE = 5.0
"""The error block's scale: an RMS perceived error of 5 thresholds reads 1."""

FEATURE_SCALE = 3.0
"""The cue features' scale: a band at e^3 - 1 = 19 thresholds RMS reads 1."""

SIGNALS: tuple[tuple[str, int | None], ...] = (
    ("aircraft_f", 3),       # aircraft specific force now + (0, 0, g) [m/s², body axes]
    ("aircraft_omega", 3),   # aircraft body rate now [rad/s, body axes]
    ("perceived_ac", 6),     # the last sim step's perceived aircraft cue (metrics.CHANNELS)
    ("perceived_sim", 6),    # the last sim step's perceived simulator cue
    ("pose", 6),             # cab pose [m, rad; S frame]
    ("velocity", 6),         # servo velocity [m/s, rad/s]
    ("margins", 6),          # leg (FSAA: axis) margins of the pose [m, rad]
    ("limits", 6),           # predicted translational limits x-, y-, z-, x+, y+, z+ [m, S]
    ("error_rms", 6),        # last interval's RMS perceived error / threshold [-]
    ("cue_features", N_FEATURES),   # multi-timescale features of the aircraft cues [-]
    ("action", None),        # the action in force, d entries [-]
)
"""The per-member signals of the env's compiled step, in row order (None: the action size)."""


def signal_slices(n_act: int) -> dict[str, slice]:
    """``{signal: slice}`` of a signals row for ``n_act`` action entries."""
    out, at = {}, 0
    for name, n in SIGNALS:
        k = n_act if n is None else n
        out[name] = slice(at, at + k)
        at += k
    return out


def n_signals(n_act: int) -> int:
    """The length of a signals row for ``n_act`` action entries."""
    return signal_slices(n_act)["action"].stop


@dataclass(frozen=True)
class Scales:
    """What the blocks are divided by, from the configuration and the motion base (SI).

    g: gravity [m/s²]. thresholds: ``(6,)`` perception thresholds [m/s² x3, rad/s x3].
    position_limits, velocity_limits: ``(6,)`` the base's [m, rad; m/s, rad/s].
    margin_scale: ``(6,)`` what the base's margins are measured against [m or rad]
    (:attr:`~washout_gym.envs.physics.motion_base.MotionBase.margin_scale`).
    """

    g: float
    thresholds: Array
    position_limits: Array
    velocity_limits: Array
    margin_scale: Array


@dataclass(frozen=True)
class Block:
    """One block of the observation: ``signal`` (a name of :data:`SIGNALS`) divided by
    ``scale(scales)`` (a scalar or one value per entry). ``meaning``, ``unit`` and
    ``normalisation`` are the docstring table's columns."""

    signal: str
    meaning: str
    unit: str
    normalisation: str
    scale: Callable[[Scales], ArrayLike]


BLOCKS: tuple[Block, ...] = (
    Block("aircraft_f", "aircraft specific force now, minus upright 1 g (x, y, z)", "m/s²",
          f"/ ({FORCE_SCALE:g} g)", lambda s: FORCE_SCALE * s.g),
    Block("aircraft_omega", "aircraft body rate now (p, q, r)", "rad/s", f"/ {RATE_SCALE:g}",
          lambda s: RATE_SCALE),
    Block("perceived_ac", "perceived aircraft cue (fx, fy, fz, p, q, r)", "SI",
          f"/ ({CUE_SCALE:g} x threshold)", lambda s: CUE_SCALE * s.thresholds),
    Block("pose", "cab pose x, y, z (S frame, z up), phi, theta, psi", "m, rad",
          "/ position limit", lambda s: s.position_limits),
    Block("velocity", "cab velocity (S frame), Euler rates", "m/s, rad/s", "/ velocity limit",
          lambda s: s.velocity_limits),
    Block("margins", "leg margins to the stroke (FSAA: axis margins)", "m",
          "/ half stroke (limit)", lambda s: s.margin_scale),
    Block("limits", "predicted translational limits: x-, y-, z-, x+, y+, z+", "m",
          "/ Table 2 limit", lambda s: np.tile(s.position_limits[:3], 2)),
    Block("action", "current washout parameters as actions", "-", "in [-1, 1]",
          lambda s: 1.0),
    Block("error_rms", "last interval's RMS perceived error per channel", "-",
          f"/ ({ERROR_SCALE:g} x threshold)", lambda s: ERROR_SCALE),
    Block("cue_features", "aircraft-cue context per channel (fx..r): levels of 4 bands "
          "(periods < 3 s .. ~3 min) and the sustained level (envs/cue_features.py)", "-",
          "log(1 + rms / threshold), asinh(level / threshold), / 3", lambda s: FEATURE_SCALE),
)
"""The observation, in order (the default: every block). Nothing in it depends on the future
of the flight (docs/physics.md, addendum): not the scenario's length, end, family or name."""



def select_blocks(names: tuple[str, ...] | None) -> tuple[Block, ...]:
    """The blocks named ``names`` in :data:`BLOCKS` order (None: all); a ``ValueError``
    naming an unknown one and what is allowed."""
    if names is None:
        return BLOCKS
    unknown = [n for n in names if n not in BLOCK_NAMES]
    if unknown:
        raise ValueError(f"unknown observation block(s) {unknown}; allowed: {list(BLOCK_NAMES)}")
    return tuple(b for b in BLOCKS if b.signal in names)


def block_slices(n_act: int, blocks: tuple[Block, ...] = BLOCKS) -> dict[str, slice]:
    """Where each block (by its signal's name) sits in an observation of ``blocks`` with an
    action of ``n_act`` entries: the one layout :class:`ObservationMap` and agents that read a
    block (the context agent's cue features) share."""
    sizes = dict(SIGNALS)
    out: dict[str, slice] = {}
    at = 0
    for blk in blocks:
        n = sizes[blk.signal]
        n = n_act if n is None else n
        out[blk.signal] = slice(at, at + n)
        at += n
    return out


class ObservationMap:
    """The observation of an env: for each entry, the signal column it shows and the factor
    (1 / scale) it is multiplied by (a :data:`OBS_MAP` record the compiled step takes); the
    Box; ``observe``.

    Args:
        n_act: the action size d. scales: the :class:`Scales` of the env.
    """

    def __init__(self, n_act: int, scales: Scales, blocks: tuple[Block, ...] = BLOCKS) -> None:
        sl = signal_slices(n_act)
        src: list[int] = []
        factor: list[float] = []
        self.slices = block_slices(n_act, blocks)   # block (by signal) -> its entries
        for blk in blocks:
            cols = np.arange(sl[blk.signal].start, sl[blk.signal].stop)
            scale = np.broadcast_to(np.asarray(blk.scale(scales), dtype=np.float64), cols.shape)
            src.extend(cols.tolist())
            factor.extend((1.0 / scale).tolist())
        self.size = len(src)
        if self.size > MAX_OBS:
            raise ValueError(f"an observation of {self.size} entries; the record holds "
                             f"{MAX_OBS}")
        r = np.zeros(1, dtype=OBS_MAP)
        r["src"][0, :self.size], r["factor"][0, :self.size] = src, factor
        r["size"], r["bound"] = self.size, OBS_BOUND
        self.record = r
        """``(1,)`` the :data:`OBS_MAP` record."""
        self.n_signals = n_signals(n_act)
        self.space = spaces.Box(-OBS_BOUND, OBS_BOUND, shape=(self.size,), dtype=np.float32)

    def observe(self, signals: Array) -> NDArray[np.float32]:
        """A fresh ``(B, D)`` float32 observation of signal rows ``(B, S)``."""
        out = np.empty((signals.shape[0], self.size), dtype=np.float32)
        _observe_batch(np.ascontiguousarray(signals), self.record, out)
        return out


MAX_SIGNALS = n_signals(MAX_ACTIONS)
"""The longest signals row (all parameters exposed)."""


def fixed_size(blocks: tuple[Block, ...] = BLOCKS) -> int:
    """The observation size without the action entries (it is this + d)."""
    sizes = dict(SIGNALS)
    return sum(n for n in (sizes[b.signal] for b in blocks) if n is not None)


MAX_OBS = 2 * MAX_SIGNALS
"""The longest observation a :data:`OBS_MAP` record holds (room for blocks added later)."""

OBS_MAP = struct([("src", np.int64, (MAX_OBS,)), ("factor", np.float64, (MAX_OBS,)),
                  ("size", np.int64), ("bound", np.float64)])
"""An :class:`ObservationMap` as the compiled code takes it (record type): for each of the
``size`` entries, the signal column ``src`` and the ``factor`` (1 / scale); the clip bound."""

_OBS_MAPS = records(OBS_MAP)


@kernel()
def observe_1(sig: Array, om: Record, out: NDArray[np.float32]) -> None:  # pragma: no cover
    """One member's observation from its signals ``sig``: ``out[i] = clip(sig[src[i]] *
    factor[i], +-bound)`` as float32 (NaN stays NaN)."""
    bound = om.bound
    for i in range(om.size):
        v = sig[om.src[i]] * om.factor[i]
        if v > bound:
            v = bound
        elif v < -bound:
            v = -bound
        out[i] = np.float32(v)


@kernel((A2, _OBS_MAPS, F4_2))
def _observe_batch(sig: Array, om: np.ndarray,
                   out: NDArray[np.float32]) -> None:  # pragma: no cover - compiled
    for b in range(sig.shape[0]):
        observe_1(sig[b], om[0], out[b])


def _index_text(start: tuple[int, int], size: tuple[int, int]) -> str:
    """Index range as the docstring writes it: ``0-2``, ``36 .. 35+d``, ``42+d``."""
    def term(c: int, d: int) -> str:
        if d == 0:
            return str(c)
        dd = "d" if d == 1 else f"{d}d"
        return dd if c == 0 else f"{c}+{dd}"

    end = (start[0] + size[0] - 1, start[1] + size[1])
    if size == (1, 0):
        return term(*start)
    if start[1] == 0 and end[1] == 0:
        return f"{term(*start)}-{term(*end)}"
    return f"{term(*start)} .. {term(*end)}"


def table_rows(blocks: tuple[Block, ...] = BLOCKS) -> list[tuple[str, str, str, str]]:
    """``(index, meaning, unit, normalisation)`` of each block, d symbolic."""
    sizes = dict(SIGNALS)
    rows, at = [], (0, 0)
    for blk in blocks:
        n = sizes[blk.signal]
        size = (0, 1) if n is None else (n, 0)
        rows.append((_index_text(at, size), blk.meaning, blk.unit, blk.normalisation))
        at = (at[0] + size[0], at[1] + size[1])
    return rows


def markdown_table(blocks: tuple[Block, ...] = BLOCKS) -> str:
    """The observation table as the env's docstring shows it (Markdown)."""
    head = ["| index | meaning | unit | normalisation |", "|---|---|---|---|"]
    return "\n".join(head + [f"| {i} | {m} | {u} | {n} |" for i, m, u, n in table_rows(blocks)])
