"""One episode's result as a typed row: an agent on one scenario from one reset seed.

An evaluation (:func:`washout_gym.train.evaluation.evaluation.evaluate`), the checkpoint
selection of training and the context fit all produce these; ``results.csv`` holds one per
line. The identity (agent, kind, scenario, family, seed) and the flags are typed fields; the
metrics of docs/physics.md §6 are a read-only mapping by column name (per-channel ones as
``<metric>_<channel>`` over :data:`~washout_gym.envs.physics.metrics.CHANNELS`), with typed
properties for those the code reads by name. A row is also a read-only ``Mapping`` of its
columns (identity, metrics, ``terminated``), which is what the CSV writer and the per-metric
tables iterate over; it cannot be changed after it is made.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any

ID_FIELDS: tuple[str, ...] = ("agent", "kind", "scenario", "family", "seed")
"""The identity columns of a row, first in results.csv."""

REQUIRED_METRICS: tuple[str, ...] = (
    "perceived_error_rms", "envelope_hits", "guard_activations", "stroke_violations",
    "min_margin", "steps", "episode_return", "false_cues", "workspace_use")
"""Metrics every row carries (the typed properties below)."""


@dataclass(frozen=True, eq=False)
class EpisodeRow(Mapping[str, Any]):
    """One episode's result (module docstring).

    agent: the evaluated agent's name; kind: its kind (``reference``, ``static``, ``ppo``, ...);
    scenario, family: the scenario flown and its family; seed: the reset seed. metrics: the
    episode's metrics by column name (SI or normalised as docs/physics.md §6 defines them:
    ``perceived_error_rms`` [-], counts of sim steps, ``min_margin`` [m], ``workspace_use``
    [-], ``episode_return`` [-]). terminated: the episode ended on a termination event (not
    at its end or the step limit).
    """

    agent: str
    kind: str
    scenario: str
    family: str
    seed: int
    metrics: Mapping[str, float]
    terminated: bool = False

    def __post_init__(self) -> None:
        missing = [k for k in REQUIRED_METRICS if k not in self.metrics]
        if missing:
            raise ValueError(f"episode row of {self.agent!r} on {self.scenario!r}: metrics "
                             f"{missing} missing; a row carries {list(REQUIRED_METRICS)}")
        clash = [k for k in self.metrics if k in ID_FIELDS or k == "terminated"]
        if clash:
            raise ValueError(f"episode row: metric names {clash} are column names of the row")
        object.__setattr__(self, "metrics", MappingProxyType(
            {str(k): float(v) for k, v in self.metrics.items()}))

    # -- the metrics read by name ------------------------------------------------------------
    @property
    def perceived_error_rms(self) -> float:
        """The episode's RMS perceived error over the six channels [-] (the headline's)."""
        return self.metrics["perceived_error_rms"]

    @property
    def envelope_hits(self) -> float:
        """Sim steps with an envelope (position / velocity / acceleration) limit active."""
        return self.metrics["envelope_hits"]

    @property
    def guard_activations(self) -> float:
        """Sim steps in which the stroke guard scaled the motion back."""
        return self.metrics["guard_activations"]

    @property
    def stroke_violations(self) -> float:
        """Sim steps with a leg outside its stroke."""
        return self.metrics["stroke_violations"]

    @property
    def steps(self) -> float:
        """Sim steps flown."""
        return self.metrics["steps"]

    @property
    def workspace_use(self) -> float:
        """1 - the episode's minimum leg margin / the neutral pose's [-] (NaN if undefined)."""
        return self.metrics["workspace_use"]

    # -- a read-only mapping of the columns --------------------------------------------------
    def __getitem__(self, key: str) -> Any:
        if key in ID_FIELDS or key == "terminated":
            return getattr(self, key)
        return self.metrics[key]

    def __iter__(self) -> Iterator[str]:
        yield from ID_FIELDS
        yield from self.metrics
        yield "terminated"

    def __len__(self) -> int:
        return len(ID_FIELDS) + len(self.metrics) + 1

    def __repr__(self) -> str:
        return (f"EpisodeRow(agent={self.agent!r}, scenario={self.scenario!r}, "
                f"seed={self.seed}, perceived_error_rms={self.perceived_error_rms:.6g})")
