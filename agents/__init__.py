"""Agents: everything that chooses washout parameters, behind one interface.

* :class:`~washout_gym.agents.reference.ReferenceAgent` - the reference drive (a = 0);
* :class:`~washout_gym.agents.static.StaticAgent` - a tuned static vector (``washout-gym tune``);
* :class:`~washout_gym.agents.static.StillAgent` - the cab held still (anchor ``still``);
* :class:`~washout_gym.agents.static.OracleAgent` - a vector per scenario, tuned on it (anchor
  ``oracle``, an upper bound);
* :class:`~washout_gym.agents.context.ContextAgent` - a bank vector chosen from the cue features
  every step (``washout-gym fit-context``);
* :class:`~washout_gym.agents.policy.PolicyAgent` - a linear feedback policy found by the
  closed-loop policy search (``washout-gym tune --policy``);
* :class:`~washout_gym.agents.sb3.SB3Agent` - trained PPO / SAC / TD3 models;
* :class:`~washout_gym.agents.mpc.MPCAgent` - model-predictive cueing through the direct
  motion-command mode: ``mpc`` (causal) and ``mpc_preview`` (knows the aircraft cue over its
  horizon: an upper bound); ``mpc[:SETTINGS.yaml]``, the path optional.

:func:`load_agent` turns a command-line spec (``reference``, ``tuned:PATH``, ``ppo:PATH``,
optionally prefixed ``NAME=``) into an agent. SB3 is imported only for SB3 agents.
"""

from __future__ import annotations

from washout_gym.agents.base import Agent
from washout_gym.agents.reference import ReferenceAgent
from washout_gym.agents.static import OracleAgent, StaticAgent, StillAgent
from washout_gym.envs.util.errors import CheckpointError
from washout_gym.envs.util.text import check_name, quote

AGENT_KINDS: tuple[str, ...] = ("reference", "still", "tuned", "static", "oracle", "context",
                                "policy", "ppo", "sac", "td3", "mpc", "mpc_preview")
"""Kinds accepted by :func:`load_agent` (``tuned`` and ``static`` are the same thing;
``reference`` and ``still`` take no path; ``mpc`` and ``mpc_preview`` an optional settings
file)."""

OPTIONAL_PATH_KINDS: tuple[str, ...] = ("mpc", "mpc_preview")
"""Kinds whose path (a settings file) is optional."""


def parse_agent_spec(spec: str) -> tuple[str, str, str | None]:
    """``[NAME=]KIND[:PATH]`` -> (name, kind, path)."""
    if not isinstance(spec, str):
        raise CheckpointError(f"agent spec must be a string, got {quote(spec)}")
    name = None
    body = spec
    if "=" in spec.split(":", 1)[0]:
        name, body = spec.split("=", 1)
        try:
            check_name(name, "agent name")
        except ValueError as exc:
            raise CheckpointError(f"agent spec {quote(spec)}: {exc}") from None
    kind, _, path = body.partition(":")
    kind = kind.strip().lower()
    if kind not in AGENT_KINDS:
        raise CheckpointError(f"agent spec {quote(spec)}: unknown kind {quote(kind)}; allowed: "
                              f"{list(AGENT_KINDS)} (e.g. 'reference', 'tuned:PATH', "
                              f"'ppo:PATH', 'name=sac:PATH')")
    if kind in ("reference", "still"):
        if path:
            raise CheckpointError(f"agent spec {quote(spec)}: {kind!r} takes no path")
        return name or kind, kind, None
    if kind in OPTIONAL_PATH_KINDS:
        return name or kind, kind, path or None
    if not path:
        raise CheckpointError(f"agent spec {quote(spec)}: kind {kind!r} needs a path "
                              f"('{kind}:PATH')")
    return name or kind, kind, path


def load_agent(spec: str, trust_checkpoint: bool = False) -> Agent:
    """Load an agent from ``[NAME=]KIND[:PATH]`` (see :data:`AGENT_KINDS`). Nothing in the
    file runs as code; ``trust_checkpoint`` allows pickled content (an older run's
    statistics, SB3 fields that cannot be rebuilt as data) for files you trust like code."""
    name, kind, path = parse_agent_spec(spec)
    if kind == "reference":
        return ReferenceAgent(name)
    if kind == "still":
        return StillAgent(name)
    if kind in OPTIONAL_PATH_KINDS:
        from washout_gym.agents.mpc import MPCAgent

        preview = kind == "mpc_preview"
        if path is None:
            return MPCAgent(name, preview=preview)
        return MPCAgent.load(path, name=name, preview=preview)
    assert path is not None
    if kind in ("tuned", "static"):
        return StaticAgent.load(path, name=name, trust=trust_checkpoint)
    if kind == "oracle":
        return OracleAgent.load(path, name=name, trust=trust_checkpoint)
    if kind == "context":
        from washout_gym.agents.context import ContextAgent

        return ContextAgent.load(path, name=name, trust=trust_checkpoint)
    if kind == "policy":
        from washout_gym.agents.policy import PolicyAgent

        return PolicyAgent.load(path, name=name, trust=trust_checkpoint)
    from washout_gym.agents.sb3 import SB3Agent

    return SB3Agent.load(path, name=name, algo=kind, trust=trust_checkpoint)


__all__ = ["AGENT_KINDS", "Agent", "OracleAgent", "ReferenceAgent", "StaticAgent",
           "StillAgent", "load_agent", "parse_agent_spec"]
