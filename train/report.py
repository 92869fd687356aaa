"""Summary statistics and the Markdown report of an evaluation (``report.md``)."""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from typing import Any

import numpy as np

from washout_gym.envs.physics.metrics import CHANNELS

HEADLINE: tuple[str, ...] = ("perceived_error_rms", "envelope_hits", "guard_activations",
                             "stroke_violations", "false_cues", "workspace_use",
                             "episode_return")
"""Columns of the headline table (besides the relative change of perceived-error RMS)."""

ID_COLUMNS = ("agent", "kind", "scenario", "family", "seed", "terminated", "omct_channel")

# two-sided 95 % Student t quantiles, df = 1..30 (beyond: the normal 1.96)
_T95 = (12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179,
        2.160, 2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064,
        2.060, 2.056, 2.052, 2.048, 2.045, 2.042)


def mean_ci(x: Sequence[float]) -> tuple[float, float, int]:
    """(mean, half-width of the 95 % t confidence interval, n) of the finite values."""
    a = np.asarray([v for v in x if v is not None and math.isfinite(v)], dtype=np.float64)
    n = a.size
    if n == 0:
        return math.nan, math.nan, 0
    if n == 1:
        return float(a[0]), math.nan, 1
    t = _T95[n - 2] if n - 1 <= len(_T95) else 1.96
    return float(a.mean()), float(t * a.std(ddof=1) / math.sqrt(n)), n


def metric_columns(rows: Sequence[dict[str, Any]]) -> list[str]:
    cols: dict[str, None] = {}
    for r in rows:
        for k, v in r.items():
            if k not in ID_COLUMNS and isinstance(v, (int, float)) and not isinstance(v, bool):
                cols.setdefault(k, None)
    return list(cols)


def _fmt(m: float, h: float) -> str:
    if not math.isfinite(m):
        return "n/a"
    s = f"{m:.4g}"
    return s if not math.isfinite(h) else f"{s} ± {h:.2g}"


def groups_of(rows: Sequence[dict[str, Any]]) -> dict[str, list[dict[str, Any]]]:
    """Rows per agent, in first-seen order; plus a pooled group ``<stem> (all N seeds)`` for
    agents named ``<stem>_s<seed>`` (one training config run with several seeds)."""
    out: dict[str, list[dict[str, Any]]] = {}
    for r in rows:
        out.setdefault(r["agent"], []).append(r)
    series: dict[str, list[str]] = {}
    for name in out:
        series.setdefault(re.sub(r"_s\d+$", "", name), []).append(name)
    for stem, names in series.items():
        if len(names) > 1:
            out[f"{stem} (all {len(names)} seeds)"] = [r for n in names for r in out[n]]
    return out


def relative_change(rows: list[dict[str, Any]], ref: list[dict[str, Any]],
                    key: str = "perceived_error_rms") -> tuple[float, float, float]:
    """(change of the mean, mean of the paired per-episode change, its CI half-width), as
    fractions: (agent - reference) / reference, pairing episodes by (scenario, seed)."""
    rm = mean_ci([r[key] for r in ref])[0]
    am = mean_ci([r[key] for r in rows])[0]
    by = {(r["scenario"], r["seed"]): r[key] for r in ref}
    paired = [r[key] / by[(r["scenario"], r["seed"])] - 1.0 for r in rows
              if (r["scenario"], r["seed"]) in by and by[(r["scenario"], r["seed"])] > 0]
    pm, ph, _ = mean_ci(paired)
    return (am / rm - 1.0 if rm else math.nan), pm, ph


def headline_table(rows: Sequence[dict[str, Any]], reference: str = "reference") -> str:
    """The Markdown headline table: per agent, mean ± 95 % CI of :data:`HEADLINE` and the
    relative change of perceived-error RMS against the reference drive."""
    groups = groups_of(rows)
    ref = groups.get(reference, [])
    head = ["agent", "episodes", "perceived error RMS", "change vs reference (of mean)",
            "change vs reference (paired)", "envelope hits", "guard activations",
            "stroke violations (total)", "false cues", "workspace use", "episode return"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for name, rs in groups.items():
        cells = [name, str(len(rs))]
        m, h, _ = mean_ci([r["perceived_error_rms"] for r in rs])
        cells.append(_fmt(m, h))
        if ref:
            dm, pm, ph = relative_change(rs, ref)
            cells += [f"{100 * dm:+.1f} %",
                      f"{100 * pm:+.1f} %" + (f" ± {100 * ph:.1f}" if math.isfinite(ph) else "")]
        else:
            cells += ["n/a", "n/a"]
        for key in ("envelope_hits", "guard_activations"):
            cells.append(_fmt(*mean_ci([r[key] for r in rs])[:2]))
        cells.append(f"{int(sum(r['stroke_violations'] for r in rs))}")
        for key in ("false_cues", "workspace_use", "episode_return"):
            cells.append(_fmt(*mean_ci([r[key] for r in rs])[:2]))
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def full_table(rows: Sequence[dict[str, Any]]) -> str:
    """Every metric (rows) by agent (columns): mean ± 95 % CI half-width."""
    groups = groups_of(rows)
    cols = [c for c in metric_columns(rows) if c not in ("seed", "omct_omega", "omct_gain",
                                                          "omct_phase_deg")]
    lines = ["| metric | " + " | ".join(groups) + " |", "|---|" + "---|" * len(groups)]
    for c in cols:
        cells = [_fmt(*mean_ci([r.get(c, math.nan) for r in rs])[:2]) for rs in groups.values()]
        lines.append(f"| {c} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def family_table(rows: Sequence[dict[str, Any]]) -> str:
    """Mean perceived-error RMS per scenario family (rows) and agent (columns)."""
    agents = list(dict.fromkeys(r["agent"] for r in rows))
    fams = list(dict.fromkeys(r["family"] for r in rows))
    lines = ["| family | episodes | " + " | ".join(agents) + " |",
             "|---|---|" + "---|" * len(agents)]
    for f in fams:
        n = len([r for r in rows if r["family"] == f and r["agent"] == agents[0]])
        cells = [f"{mean_ci([r['perceived_error_rms'] for r in rows if r['family'] == f and r['agent'] == a])[0]:.4g}"  # noqa: E501
                 for a in agents]
        lines.append(f"| {f} | {n} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def render_report(rows: Sequence[dict[str, Any]], meta: dict[str, Any],
                  plots: Sequence[str]) -> str:
    """The whole ``report.md``."""
    out = [f"# Evaluation: {', '.join(meta['agents'])}", ""]
    out.append(f"Split **{meta['split']}** ({meta['n_scenarios']} scenarios) x reset seeds "
               f"{meta['seeds']}; env config `{meta['env']}`; every agent ran on the same "
               f"scenarios and seeds. Means with 95 % confidence intervals (Student t over "
               f"episodes). Perceived-error RMS is threshold-normalised (1 = just noticeable), "
               f"the RMS over the six channels {list(CHANNELS)}; change vs reference is "
               f"(agent - reference) / reference, of the means and paired per episode. "
               f"Envelope hits and guard activations are counts of sim steps per episode; "
               f"workspace use is 1 - minimum leg margin / neutral margin.")
    out += ["", f"Command: `{meta['command']}`", "", "## Headline", "",
            headline_table(rows), "", "## Perceived-error RMS by scenario family", "",
            family_table(rows), "", "## Every metric", "", full_table(rows), ""]
    if plots:
        out += ["## Plots", ""]
        out += [f"![{p}]({p})" for p in plots]
        out.append("")
    return "\n".join(out)
