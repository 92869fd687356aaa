"""What a scenario library holds, for people: one row per scenario (name, family, source, split,
duration, peaks), a text summary of one scenario and a time-history plot
(``washout-gym scenarios list`` / ``show``).

Units: specific force [m/s², aircraft body axes x fwd y right z down, gravity included], rates
[deg/s] in rows and text (SI inside), durations [s].
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from washout_gym.envs.scenarios import Scenario, ScenarioLibrary
from washout_gym.envs.scenarios.recordings import TIME_BASE_KEY
from washout_gym.envs.util.units import G0


def scenario_row(lib: ScenarioLibrary, name: str) -> dict[str, Any]:
    """One scenario as a JSON-ready row. A validation scenario is reported as split ``train``
    with ``validation: true`` (it belongs to a training family)."""
    sc = lib.get(name)
    split = lib.split_of(name)
    s = sc.summary()
    return {
        "name": name, "family": sc.family, "source": sc.source,
        "split": "train" if split == "validation" else split,
        "validation": split == "validation",
        "duration_s": s["duration_s"], "dt_s": s["dt_s"],
        "peak_specific_force_dev_m_s2": s["peak_specific_force_dev_m_s2"],
        "peak_rate_deg_s": s["peak_rate_deg_s"],
    }


def _split_label(row: dict[str, Any]) -> str:
    return "validation" if row["validation"] else str(row["split"])


def format_rows(rows: list[dict[str, Any]]) -> str:
    """Rows of :func:`scenario_row` as a fixed-width table with a count per split."""
    head = (f"{'name':32s} {'family':26s} {'source':9s} {'split':10s} {'dur[s]':>7s} "
            f"{'|df|max[m/s2]':>14s} {'|w|max[deg/s]':>14s}")
    lines = [head, "-" * len(head)]
    counts: dict[str, int] = {}
    for r in rows:
        split = _split_label(r)
        counts[split] = counts.get(split, 0) + 1
        lines.append(f"{r['name']:32s} {r['family']:26s} {r['source']:9s} {split:10s} "
                     f"{r['duration_s']:7.1f} {max(r['peak_specific_force_dev_m_s2']):14.3f} "
                     f"{max(r['peak_rate_deg_s']):14.2f}")
    lines.append("")
    lines.append(f"{len(rows)} scenarios: " + ", ".join(f"{k} {v}" for k, v in
                                                        sorted(counts.items())))
    return "\n".join(lines)


def describe_time_base(sc: Scenario) -> str | None:
    """One line on how a recording's irregular time base was made regular, or None if it was
    regular (``params['time_base']``, written by
    :func:`~washout_gym.envs.scenarios.recordings.regular_time_base`)."""
    tb = sc.params.get(TIME_BASE_KEY)
    if not isinstance(tb, dict):
        return None
    return (f"irregular ({tb['samples_read']} samples, intervals "
            f"{tb['interval_min_s']:.4g}..{tb['interval_max_s']:.4g} s, about "
            f"{tb['dropped_samples_est']} dropped samples), resampled to a regular "
            f"{tb['resampled_to_dt_s']:.6g} s grid ({tb['samples']} samples; {tb['method']})")


def format_summary(sc: Scenario) -> str:
    """A few indented lines: samples, duration, specific-force range, peaks, optional groups
    and the params (cut at 600 characters)."""
    s = sc.summary()
    lines = [
        f"  {s['samples']} samples, dt {s['dt_s']:g} s, duration {s['duration_s']:g} s",
        f"  specific force [m/s², body x fwd y right z down, gravity included]: mean "
        f"{np.round(sc.specific_force.mean(axis=0), 3).tolist()}, min "
        f"{np.round(sc.specific_force.min(axis=0), 3).tolist()}, max "
        f"{np.round(sc.specific_force.max(axis=0), 3).tolist()}",
        f"  peak |f - (0,0,-g)| per axis [m/s²]: {s['peak_specific_force_dev_m_s2']}",
        f"  peak |p|,|q|,|r| [deg/s]: {s['peak_rate_deg_s']}",
        f"  angular accel: {'yes' if s['has_angular_accel'] else 'no'}, attitude: "
        f"{'yes' if s['has_attitude'] else 'no'}",
    ]
    tb = describe_time_base(sc)
    if tb:
        lines.append(f"  time base: {tb}")
    if sc.params:
        text = json.dumps(dict(sc.params), sort_keys=True)
        lines.append(f"  params: {text[:600]}{' ...' if len(text) > 600 else ''}")
    return "\n".join(lines)


def plot_scenario(sc: Scenario, path: Path) -> Path:
    """Time histories of specific force, rates and (if present) attitude, to a PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from washout_gym.agents.io import atomic_save_figure

    rows = 3 if sc.attitude is not None else 2
    fig, axes = plt.subplots(rows, 1, figsize=(9, 2.6 * rows), sharex=True)
    for j, lab in enumerate(("f_x", "f_y", "f_z + g")):
        v = sc.specific_force[:, j] + (G0 if j == 2 else 0.0)
        axes[0].plot(sc.t, v, label=lab)
    axes[0].set_ylabel("specific force\n[m/s², body]")
    for j, lab in enumerate(("p", "q", "r")):
        axes[1].plot(sc.t, np.degrees(sc.angular_rate[:, j]), label=lab)
    axes[1].set_ylabel("body rate [deg/s]")
    if sc.attitude is not None:
        for j, lab in enumerate(("phi", "theta", "psi")):
            axes[2].plot(sc.t, np.degrees(sc.attitude[:, j]), label=lab)
        axes[2].set_ylabel("attitude [deg]")
    for ax in axes:
        ax.grid(True, alpha=0.3)
        ax.legend(loc="upper right", fontsize=8, ncol=3)
    axes[-1].set_xlabel("t [s]")
    fig.suptitle(f"{sc.name} ({sc.family}, {sc.source})")
    fig.tight_layout()
    atomic_save_figure(fig, path, dpi=100)
    plt.close(fig)
    return path
