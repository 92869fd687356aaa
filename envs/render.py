"""Rendering: the hexapod in 3-D with its legs coloured by stroke margin, and traces of the
perceived cues, aircraft vs simulator (matplotlib, off-screen for ``rgb_array``)."""

from __future__ import annotations

from typing import Any

import numpy as np

from washout_gym.envs.config.env import EnvConfig
from washout_gym.envs.physics.metrics import CHANNELS


class HexapodRenderer:
    """Draws one member of an :class:`~washout_gym.envs.episodes.EpisodeBatch`."""

    def __init__(self, cfg: EnvConfig, human: bool = False) -> None:
        import matplotlib

        if not human:
            matplotlib.use("Agg", force=False)
        import matplotlib.pyplot as plt
        from matplotlib.backends.backend_agg import FigureCanvasAgg

        self.cfg = cfg
        self.human = human and matplotlib.get_backend().lower() != "agg"
        self.plt = plt
        if self.human:
            self.fig = plt.figure(figsize=(9, 4.5))
        else:
            from matplotlib.figure import Figure

            self.fig = Figure(figsize=(9, 4.5), dpi=80)
            FigureCanvasAgg(self.fig)
        self.ax3d = self.fig.add_subplot(1, 2, 1, projection="3d")
        self.axes = [self.fig.add_subplot(6, 2, 2 * i + 2) for i in range(6)]
        self.cmap = matplotlib.colormaps["RdYlGn"]

    def draw(self, batch: Any, i: int, history: list[np.ndarray]) -> np.ndarray:
        """Draw member ``i`` of ``batch`` (an :class:`~washout_gym.envs.episodes.EpisodeBatch`)
        with the perceived-cue ``history`` rows ``[t, 6 aircraft, 6 simulator]``; returns the
        frame ``(H, W, 3)`` uint8."""
        cfg = self.cfg
        ax = self.ax3d
        ax.cla()
        base = batch.core.base
        hexapod = base.hexapod
        pose = np.array(base.pose[i: i + 1])
        legs = hexapod.leg_vectors(pose)[0]          # l_i = T A_i,m - B_i + R [m, fixed frame]
        lower = np.asarray(hexapod.lower)
        upper = lower + legs
        half = 0.5 * (hexapod.leg_max - hexapod.leg_min)
        if cfg.sim.base == "spms":
            margin = hexapod.margins(base.state["legs"][i])   # the pose's leg lengths [m]
        else:
            margin = np.full(6, half)
        for k in range(6):
            c = self.cmap(float(np.clip(margin[k] / half, 0.0, 1.0)))
            ax.plot(*[[lower[k, j], upper[k, j]] for j in range(3)], color=c, lw=3)
        for pts, col in ((lower, "0.4"), (upper, "tab:blue")):
            loop = np.vstack([pts, pts[:1]])
            ax.plot(loop[:, 0], loop[:, 1], loop[:, 2], color=col)
        ax.set_xlim(-3, 3)
        ax.set_ylim(-3, 3)
        ax.set_zlim(-4.5, 0.5)
        ax.invert_zaxis()
        ax.set_title(f"{cfg.name}  t = {batch.k[i] * cfg.sim.dt:5.1f} s", fontsize=9)
        h: np.ndarray = np.array(history) if history else np.zeros((1, 13))
        for ch, axc in enumerate(self.axes):
            axc.cla()
            axc.plot(h[:, 0], h[:, 1 + ch], color="k", lw=1, label="aircraft")
            axc.plot(h[:, 0], h[:, 7 + ch], color="tab:red", lw=1, label="simulator")
            axc.set_ylabel(CHANNELS[ch], fontsize=7)
            axc.tick_params(labelsize=6)
        self.axes[0].legend(fontsize=6, loc="upper right")
        self.axes[0].set_title("perceived cues", fontsize=9)
        self.fig.canvas.draw()
        if self.human:
            self.plt.pause(0.001)
        buf = np.asarray(self.fig.canvas.buffer_rgba())  # type: ignore[attr-defined]
        return np.array(buf[:, :, :3])

    def close(self) -> None:
        """Close the window (human mode)."""
        if self.human:
            self.plt.close(self.fig)
