"""Evaluation plots (PNG, written atomically): perceived cues, leg lengths against the stroke,
washout parameters over time, and the OMCT plot (gain and phase against frequency per
channel, one line per agent).

Inputs are an evaluation's replayed :class:`~washout_gym.train.evaluation.evaluation.Trace` objects
and its OMCT rows; this module imports the evaluation's types, never the other way round."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from washout_gym.agents.io import atomic_save_figure
from washout_gym.envs.config.env import EnvConfig
from washout_gym.envs.physics.metrics import CHANNELS
from washout_gym.train.evaluation.evaluation import Trace
from washout_gym.train.evaluation.omct import CHANNEL_INDEX

_UNITS = ("m/s²", "m/s²", "m/s²", "deg/s", "deg/s", "deg/s")


def _plt() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _scale(c: int) -> float:
    return 1.0 if c < 3 else 180.0 / math.pi


def plot_cues(traces: Sequence[Trace], path: Path) -> Path:
    """Perceived cues per channel: aircraft (black) vs simulator for each agent."""
    plt = _plt()
    fig, axes = plt.subplots(6, 1, figsize=(9, 11), sharex=True)
    t0 = traces[0]
    for c, ax in enumerate(axes):
        ax.plot(t0.t, t0.perceived_ac[:, c] * _scale(c), color="k", lw=1.6, label="aircraft")
        for tr in traces:
            ax.plot(tr.t, tr.perceived_sim[:, c] * _scale(c), lw=1.0, label=f"sim: {tr.agent}")
        ax.set_ylabel(f"{CHANNELS[c]} [{_UNITS[c]}]")
        ax.grid(alpha=0.3)
    axes[0].legend(loc="upper right", fontsize=8, ncol=2)
    axes[0].set_title(f"Perceived cues, aircraft vs simulator: {t0.scenario}")
    axes[-1].set_xlabel("time [s]")
    atomic_save_figure(fig, path)
    plt.close(fig)
    return path


def plot_legs(traces: Sequence[Trace], cfg: EnvConfig, path: Path) -> Path | None:
    """Leg lengths against the stroke limits, one panel per agent (SPMS only)."""
    if not np.isfinite(traces[0].legs).all():
        return None
    g = cfg.sim.spms.geometry
    plt = _plt()
    fig, axes = plt.subplots(len(traces), 1, figsize=(9, 2.4 * len(traces) + 0.6), sharex=True,
                             squeeze=False)
    for ax, tr in zip(axes[:, 0], traces):
        for j in range(6):
            ax.plot(tr.t, tr.legs[:, j], lw=1.0, label=f"leg {j + 1}")
        for v in (g.leg_min, g.leg_max):
            ax.axhline(v, color="r", ls="--", lw=1.2)
        ax.set_ylabel("leg length [m]")
        margin = min(tr.legs.min() - g.leg_min, g.leg_max - tr.legs.max())
        ax.set_title(f"{tr.agent}: min margin {margin:.3f} m", fontsize=9)
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=7, ncol=6, loc="upper right")
    axes[-1, 0].set_xlabel(f"time [s] ({traces[0].scenario}; red: stroke limits)")
    atomic_save_figure(fig, path)
    plt.close(fig)
    return path


def plot_params(trace: Trace, cfg: EnvConfig, path: Path) -> Path:
    """The exposed washout parameters over time (SI units; frequencies on a log axis)."""
    from washout_gym.envs.config import PARAM_INDEX

    plt = _plt()
    n = len(cfg.action)
    cols = 3
    rows = int(math.ceil(n / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(11, 1.9 * rows + 0.6), sharex=True,
                             squeeze=False)
    for k, ap in enumerate(cfg.action):
        ax = axes[k // cols, k % cols]
        ax.plot(trace.t, trace.params[:, PARAM_INDEX[ap.name]], lw=1.2)
        ax.axhline(ap.reference, color="k", ls=":", lw=1)
        pad = 0.0 if ap.log else 0.02 * (ap.high - ap.low)
        ax.set_ylim(ap.low * (0.9 if ap.log else 1.0) - pad,
                    ap.high * (1.1 if ap.log else 1.0) + pad)
        if ap.log:
            ax.set_yscale("log")
        ax.set_title(ap.name, fontsize=9)
        ax.grid(alpha=0.3)
    for k in range(n, rows * cols):
        axes[k // cols, k % cols].axis("off")
    fig.suptitle(f"Washout parameters over time, {trace.agent} on {trace.scenario} "
                 f"(dotted: the set a = 0 maps to)")
    atomic_save_figure(fig, path)
    plt.close(fig)
    return path


def plot_omct(points: Sequence[dict[str, Any]], agents: Sequence[str], response: str,
              path: Path, title: str) -> Path | None:
    """The OMCT plot: gain (top) and phase (bottom) of ``response`` (``cue``, ``perceived``
    or ``error``, see :mod:`washout_gym.train.evaluation.omct`) against frequency, one column per
    input channel, one line per agent. ``points``: rows with ``agent``, ``channel``,
    ``omega_rad_s``, ``<response>_gain`` and ``<response>_phase_deg``."""
    if not points:
        return None
    plt = _plt()
    channels = [c for c in CHANNEL_INDEX if any(p["channel"] == c for p in points)]
    fig, axes = plt.subplots(2, len(channels), figsize=(3.1 * len(channels), 5.6),
                             sharex=True, squeeze=False)
    for j, ch in enumerate(channels):
        for name in agents:
            pts = sorted((p["omega_rad_s"], p[f"{response}_gain"], p[f"{response}_phase_deg"])
                         for p in points if p["agent"] == name and p["channel"] == ch)
            if not pts:
                continue
            w, g, ph = (np.array(v) for v in zip(*pts))
            ok = np.isfinite(ph)  # unwrapped along frequency, so a lag reads as one curve
            ph[ok] = np.degrees(np.unwrap(np.radians(ph[ok])))
            axes[0, j].plot(w, g, marker="o", ms=3, lw=1.2, label=name)
            axes[1, j].plot(w, ph, marker="o", ms=3, lw=1.2, label=name)
        axes[0, j].set_title(ch)
        axes[0, j].set_xscale("log")
        axes[0, j].set_xlim(0.07, 25.0)  # the OMCT range, 0.1-15.8 rad/s
        axes[1, j].set_xlabel("ω [rad/s]")
        for ax in axes[:, j]:
            ax.grid(alpha=0.3, which="both")
    axes[0, 0].set_ylabel("gain [-]")
    axes[1, 0].set_ylabel("phase [deg, unwrapped]")
    axes[0, -1].legend(fontsize=7, loc="best")
    fig.suptitle(title)
    fig.tight_layout()
    atomic_save_figure(fig, path)
    plt.close(fig)
    return path
