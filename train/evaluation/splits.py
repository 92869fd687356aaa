"""Which scenarios an evaluation flies: a split of the env config's library, explicit scenario
names, and users' recording files (``washout-gym evaluate --split / --scenarios /
--recordings``, any combination), and the env spec whose library holds them all.

Recordings are added through a scenarios config written into the results folder
(:func:`~washout_gym.train.scenarios.scenario_files.library_with_recordings`): the env config's
library plus one entry per file, each file one episode with its family from its ``# family:`` header
(default ``recordings``). Every environment of the evaluation reads that config, so a
recording is flown, scored, reported and plotted exactly like a library scenario.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

from washout_gym.envs.util.errors import ScenarioError
from washout_gym.train.common.run_config import EnvSpec

DEFAULT_SPLIT = "heldout"
"""The split evaluated when neither a split, nor names, nor recordings are given."""


@dataclass(frozen=True)
class EvalScenarios:
    """The scenarios of one evaluation: ``names`` (in order, no repeats), their
    ``families``, the ``label`` of the selection (e.g. ``heldout+recordings``) and the env
    ``spec`` whose scenario library holds every name."""

    spec: EnvSpec
    names: list[str]
    families: dict[str, str]
    label: str
    recordings_config: Path | None = None
    parts: dict[str, list[str]] = field(default_factory=dict)


def select_scenarios(spec: EnvSpec, split: str | None = None,
                     scenarios: Sequence[str] | None = None,
                     recordings: Sequence[str | Path] = (), output: str | Path = ".",
                     ) -> EvalScenarios:
    """The scenarios of ``split``, then the names ``scenarios``, then the recording files
    ``recordings`` (their library config written into ``output``). With none of the three,
    the :data:`DEFAULT_SPLIT`. Unknown names and empty selections are a
    :class:`ScenarioError`."""
    from washout_gym.envs.scenarios import ScenarioLibrary

    base = spec.build()
    lib = ScenarioLibrary.from_config(base.scenario_config)
    if split is None and not scenarios and not recordings:
        split = DEFAULT_SPLIT
    parts: dict[str, list[str]] = {}
    if split is not None:
        parts[split] = list(lib.names(split))
        if not parts[split]:
            raise ScenarioError(f"split {split!r} of {lib.source} has no scenarios")
    if scenarios:
        explicit = list(dict.fromkeys(scenarios))
        unknown = [n for n in explicit if n not in lib]
        if unknown:
            raise ScenarioError(f"unknown scenario(s) {unknown} in {lib.source}; see "
                                f"`washout-gym scenarios list`")
        parts["explicit"] = explicit
    families = {n: lib.entry(n).family for p in parts.values() for n in p}
    rec_config = None
    if recordings:
        from washout_gym.train.scenarios.scenario_files import library_with_recordings

        rl = library_with_recordings(base.scenario_config, recordings, output)
        rec_config = rl.config
        parts["recordings"] = list(rl.names)
        families.update(rl.families)
        block = dict(spec.overrides.get("scenarios") or {})
        block["config"] = str(rec_config)
        spec = EnvSpec(spec.config, {**spec.overrides, "scenarios": block})
    names = list(dict.fromkeys(n for p in parts.values() for n in p))
    return EvalScenarios(spec, names, families, "+".join(parts), rec_config, parts)
