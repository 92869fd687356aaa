"""Limit use in an evaluation, and the comparison with the static Pareto front at matched use.

Per episode (a result row, flown in the env config ``cfg`` its agent ran in; dt its sim step):

* ``envelope_hits_per_min`` -- sim steps with an envelope or acceleration clip per minute of
  flight, ``envelope_hits / (steps * dt / 60 s)`` [1/min];
* ``guarded_steps_per_min`` -- sim steps the stroke guard scaled back (``guard_activations``,
  docs/physics.md §5.9) per minute of flight [1/min];
* ``limit_use`` -- L, the reward's own limit-hit term per agent step
  (:class:`~washout_gym.envs.limits.LimitPenalty`, the one definition the reward, the tuner,
  the oracle and the context fit share) [-, a weighted fraction of sim steps].

An agent's value of each is the macro mean over families of the mean over each family's
episodes (as the headline averages its log-ratios), with a 95 % percentile bootstrap
interval from the headline's own resamples (:func:`~washout_gym.train.common.headline.family_draws`:
episodes drawn with replacement within every family, same generator and seed).

**The front.** The static agents named ``front_w<weight>`` (``washout-gym tune --front``,
:data:`~washout_gym.train.tuning.static.FRONT_PREFIX`) and the ``tuned`` anchor (the front's point
at the tuner's default weight) are the static Pareto front: headline H (log scale) against
limit use L. Its line is the non-dominated points in order of L (each one with a lower H than
every point of less use). The front's headline at use L is the line's linear interpolation;
above its largest use, the headline of that point (more use than the unpenalised tuner chose
does not help a static vector); below its least use, undefined (n/a).

**Matched use.** For every other non-anchor agent A (learned, a static vector, any new kind):
``D = headline(A) - headline_front(L_A)`` in headline points (100 x the difference of
exp(H) - 1), negative when A has less error than the front at its own limit use. Its
interval is a paired bootstrap: the evaluated episodes (scenario, reset seed) are resampled
within families, the same draws for A and every front point (an agent pooled over training
seeds counts each episode as the mean over its seeds), and in every resample A's H and L,
each front point's H and L and the interpolation are recomputed. The same resamples give
A's envelope hits and guarded steps per minute as ratios to the tuned vector's.

**Against the front's best point.** ``D_best = headline(A) - min over the front's line of its
headline`` (the best static vector at any limit use), with the same paired interval (in every
resample the best of all the evaluated front points in that resample, dominated ones
included: a point dominated on the whole sample can be the best in a draw). It is the
stricter comparison, and the only one for an agent that uses the limits less than the front's
least-use point (where D is n/a): the
front's headline only worsens as its use falls.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from washout_gym.envs.config.env import EnvConfig
from washout_gym.envs.limits import LimitPenalty, agent_substeps
from washout_gym.envs.util.text import md_text
from washout_gym.train.common.headline import (
    BOOTSTRAP_RESAMPLES,
    BOOTSTRAP_SEED,
    family_draws,
    family_index,
    log_ratio,
)

Array = NDArray[np.float64]

LIMIT_METRICS: tuple[tuple[str, str], ...] = (
    ("envelope_hits_per_min", "envelope hits / min"),
    ("guarded_steps_per_min", "guarded sim steps / min"),
    ("limit_use", "limit use L [%]"),
)
"""The per-episode limit metrics (key, column label), module docstring."""

FRONT_PREFIX = "front_w"
"""Static agents so named are points of the front (as :mod:`washout_gym.train.tuning.static` names
them)."""

ANCHOR_ROLES = ("still", "reference", "tuned", "oracle")


@dataclass(frozen=True)
class Estimate:
    """A point value and its 95 % bootstrap interval (nan where undefined)."""

    value: float
    low: float
    high: float

    def text(self, scale: float = 1.0, digits: int = 3) -> str:
        """``12.3 [10.1, 14.2]`` (values times ``scale``, ``digits`` significant digits)."""
        if not math.isfinite(self.value):
            return "n/a"
        v = f"{scale * self.value:.{digits}g}"
        if not (math.isfinite(self.low) and math.isfinite(self.high)):
            return v
        return f"{v} [{scale * self.low:.{digits}g}, {scale * self.high:.{digits}g}]"


def _estimate(point: float, values: Array) -> Estimate:
    v = np.asarray(values, dtype=np.float64)
    v = v[np.isfinite(v)]
    if not math.isfinite(point) or v.size == 0:
        return Estimate(point, math.nan, math.nan)
    lo, hi = (float(x) for x in np.percentile(v, [2.5, 97.5]))
    return Estimate(point, lo, hi)


def episode_limits(row: Mapping[str, Any], cfg: EnvConfig) -> dict[str, float]:
    """The :data:`LIMIT_METRICS` of one result row flown in ``cfg``."""
    steps = max(float(row["steps"]), 1.0)
    minutes = steps * cfg.sim.dt / 60.0
    use = LimitPenalty.of(cfg.reward).use_of(row, agent_substeps(cfg))
    return {"envelope_hits_per_min": float(row["envelope_hits"]) / minutes,
            "guarded_steps_per_min": float(row["guard_activations"]) / minutes,
            "limit_use": float(use)}


@dataclass(frozen=True)
class LimitSummary:
    """One reported agent's limit use: each metric's macro mean with its interval, and per
    family (family -> metric -> estimate)."""

    agent: str
    episodes: int
    metrics: dict[str, Estimate]
    per_family: dict[str, dict[str, Estimate]]


def summarize_limits(agent: str, rows: Sequence[Mapping[str, Any]],
                     cfg_of: Mapping[str, EnvConfig], resamples: int = BOOTSTRAP_RESAMPLES,
                     seed: int = BOOTSTRAP_SEED) -> LimitSummary:
    """The :class:`LimitSummary` of one (pooled) agent's rows; ``cfg_of``: the env config
    each evaluated agent (a row's ``agent``) ran in."""
    if not rows:
        raise ValueError(f"agent {agent!r} has no episodes")
    vals = np.array([[episode_limits(r, cfg_of[r["agent"]])[k] for k, _ in LIMIT_METRICS]
                     for r in rows])
    names, idx = family_index([str(r["family"]) for r in rows])
    draws = family_draws(idx, len(names), resamples, seed)
    fam_means = [vals[idx == f].mean(axis=0) for f in range(len(names))]
    fam_boot = [vals[d].mean(axis=1) for d in draws]  # (R, metrics) per family
    macro = np.mean(fam_means, axis=0)
    macro_boot = np.asarray(np.sum(fam_boot, axis=0) / len(names))
    metrics = {k: _estimate(float(macro[j]), macro_boot[:, j])
               for j, (k, _) in enumerate(LIMIT_METRICS)}
    per_family = {name: {k: _estimate(float(fam_means[f][j]), fam_boot[f][:, j])
                         for j, (k, _) in enumerate(LIMIT_METRICS)}
                  for f, name in enumerate(names)}
    return LimitSummary(agent, len(rows), metrics, per_family)


# ---------------------------------------------------------------------------------------------
# The front and the comparison at matched limit use
# ---------------------------------------------------------------------------------------------


def front_names(names: Sequence[str], role: Mapping[str, str]) -> list[str]:
    """The reported agents that are points of the front (module docstring)."""
    return [p for p in names if role[p] == "tuned" or
            (role[p] == "static" and p.startswith(FRONT_PREFIX))]


def compared_names(names: Sequence[str], role: Mapping[str, str]) -> list[str]:
    """The reported agents compared with the front: every one that is neither an anchor nor
    a point of the front (learned agents, other static vectors, any further kind)."""
    front = set(front_names(names, role))
    return [p for p in names if role[p] not in ANCHOR_ROLES and p not in front]


def front_line(use: Array, headline: Array) -> NDArray[np.intp]:
    """Indices of the non-dominated points in order of increasing limit use: each has a
    lower headline (log scale, lower is better) than every point of less or equal use."""
    order = np.lexsort((headline, use))
    keep: list[int] = []
    best = math.inf
    for i in (int(j) for j in order):
        if headline[i] < best:
            keep.append(i)
            best = float(headline[i])
    return np.array(keep, dtype=np.intp)


def front_at(use: Array, headline: Array, at: float) -> float:
    """The front's headline at limit use ``at``: linear interpolation between the points
    ``(use, headline)`` (a front line, any order), the last point's headline above their
    largest use, nan below their least."""
    if use.size == 0 or not math.isfinite(at):
        return math.nan
    o = np.argsort(use, kind="stable")
    u, h = use[o], headline[o]
    if at < u[0]:
        return math.nan
    if at >= u[-1]:
        return float(h[-1])
    return float(np.interp(at, u, h))


@dataclass(frozen=True)
class FrontPoint:
    """One point of the front as evaluated: agent name, headline (log scale H and
    exp(H) - 1, with interval), limit use L (with interval), on the front's line or
    dominated."""

    agent: str
    headline: Estimate
    headline_log: float
    limit_use: Estimate
    on_line: bool


@dataclass(frozen=True)
class MatchedComparison:
    """One agent against the front at its own limit use (module docstring): its headline
    (exp(H) - 1) and limit use, the front's headline there, the difference D in headline
    points with its paired interval, and its envelope hits and guarded steps per minute as
    ratios to the tuned vector's (nan without a tuned anchor); and the difference from the
    front's best point at any use (``best_difference_points``, nan without a front)."""

    agent: str
    headline: Estimate
    limit_use: Estimate
    front_headline: Estimate
    difference_points: Estimate
    envelope_ratio_to_tuned: Estimate
    guarded_ratio_to_tuned: Estimate
    best_difference_points: Estimate


@dataclass(frozen=True)
class MatchedResult:
    """The front's points (by agent) and the comparison of every compared agent."""

    points: tuple[FrontPoint, ...]
    comparisons: tuple[MatchedComparison, ...]


def _per_episode(rows: Sequence[Mapping[str, Any]], keys: Mapping[tuple[str, int], int],
                 ref_err: Array, cfg_of: Mapping[str, EnvConfig]) -> Array:
    """``(episodes, 4)``: per evaluated episode (``keys`` order), the mean over the agent's rows
    on it of log-ratio, limit use, envelope hits / min, guarded steps / min."""
    acc = np.zeros((len(keys), 4))
    n = np.zeros(len(keys))
    for r in rows:
        k = keys.get((str(r["scenario"]), int(r["seed"])))
        if k is None:
            raise ValueError(f"agent {r['agent']!r} flew scenario {r['scenario']!r} (seed "
                             f"{r['seed']}), which the reference did not")
        lim = episode_limits(r, cfg_of[r["agent"]])
        acc[k] += (float(log_ratio(r["perceived_error_rms"], ref_err[k])), lim["limit_use"],
                   lim["envelope_hits_per_min"], lim["guarded_steps_per_min"])
        n[k] += 1
    if (n == 0).any():
        missing = [s for s, i in keys.items() if n[i] == 0][:3]
        raise ValueError(f"agent {rows[0]['agent']!r} has no episode on {missing}: the matched "
                         f"comparison pairs every evaluated episode")
    return acc / n[:, None]


def matched_use(rows_of: Mapping[str, Sequence[Mapping[str, Any]]], role: Mapping[str, str],
                names: Sequence[str], cfg_of: Mapping[str, EnvConfig],
                resamples: int = BOOTSTRAP_RESAMPLES, seed: int = BOOTSTRAP_SEED
                ) -> MatchedResult:
    """The front's points and every compared agent at matched use (module docstring).
    ``rows_of``: each reported (pooled) agent's result rows, the ``reference`` among them;
    ``role``: its role; ``names``: report order; ``cfg_of``: evaluated agent -> env config."""
    ref = list(rows_of["reference"])
    keys = {(str(r["scenario"]), int(r["seed"])): i for i, r in enumerate(ref)}
    ref_err = np.array([float(r["perceived_error_rms"]) for r in ref])
    fam_names, idx = family_index([str(r["family"]) for r in ref])
    draws = family_draws(idx, len(fam_names), resamples, seed)
    n_fam = len(fam_names)

    def macro(v: Array) -> Array:
        return np.asarray(np.mean([v[idx == f].mean(axis=0) for f in range(n_fam)], axis=0))

    def boot(v: Array) -> Array:  # (R, 4)
        return np.asarray(np.sum([v[d].mean(axis=1) for d in draws], axis=0) / n_fam)

    front = front_names(names, role)
    compared = compared_names(names, role)
    per = {p: _per_episode(rows_of[p], keys, ref_err, cfg_of) for p in front + compared}
    point = {p: macro(per[p]) for p in per}
    rs = {p: boot(per[p]) for p in per}
    fu = np.array([point[p][1] for p in front])
    fh = np.array([point[p][0] for p in front])
    line = front_line(fu, fh) if front else np.zeros(0, dtype=np.intp)
    on_line = {front[i] for i in line}
    points = tuple(FrontPoint(p, _estimate(math.expm1(point[p][0]), np.expm1(rs[p][:, 0])),
                              float(point[p][0]), _estimate(point[p][1], rs[p][:, 1]),
                              p in on_line) for p in front)
    line_names = [front[i] for i in line]
    tuned = next((p for p in front if role[p] == "tuned"), None)
    out = []
    for p in compared:
        h_a, u_a = point[p][0], point[p][1]
        hf = front_at(fu[line], fh[line], u_a) if line.size else math.nan
        boot_f = np.full(resamples, np.nan)
        best, boot_best = math.nan, np.full(resamples, np.nan)
        if line.size:
            bu = np.stack([rs[q][:, 1] for q in line_names], axis=1)
            bh = np.stack([rs[q][:, 0] for q in line_names], axis=1)
            for b in range(resamples):
                boot_f[b] = front_at(bu[b], bh[b], float(rs[p][b, 1]))
            best = 100.0 * (math.expm1(h_a) - math.expm1(float(fh[line].min())))
            # every front point: one dominated on the whole sample can be the best in a draw
            every = np.stack([rs[q][:, 0] for q in front], axis=1)
            boot_best = 100.0 * (np.expm1(rs[p][:, 0]) - np.expm1(every.min(axis=1)))
        diff = 100.0 * (math.expm1(h_a) - math.expm1(hf)) if math.isfinite(hf) else math.nan
        boot_d = 100.0 * (np.expm1(rs[p][:, 0]) - np.expm1(boot_f))
        ratios = []
        for j in (2, 3):
            if tuned is None or point[tuned][j] <= 0:
                ratios.append(Estimate(math.nan, math.nan, math.nan))
                continue
            with np.errstate(divide="ignore", invalid="ignore"):
                rb = rs[p][:, j] / rs[tuned][:, j]
            ratios.append(_estimate(float(point[p][j] / point[tuned][j]), rb))
        out.append(MatchedComparison(
            p, _estimate(math.expm1(h_a), np.expm1(rs[p][:, 0])),
            _estimate(u_a, rs[p][:, 1]),
            _estimate(math.expm1(hf) if math.isfinite(hf) else math.nan, np.expm1(boot_f)),
            _estimate(diff, boot_d), ratios[0], ratios[1], _estimate(best, boot_best)))
    return MatchedResult(points, tuple(out))


# ---------------------------------------------------------------------------------------------
# Report pieces
# ---------------------------------------------------------------------------------------------


def limit_table(names: Sequence[str], labels: Mapping[str, str],
                summ: Mapping[str, LimitSummary]) -> str:
    """Markdown: per reported agent, each limit metric with its interval."""
    head = ["agent", "episodes"] + [lab for _, lab in LIMIT_METRICS]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for p in names:
        s = summ[p]
        lines.append("| " + " | ".join(
            [labels[p], str(s.episodes)] +
            [s.metrics[k].text(100.0 if k == "limit_use" else 1.0) for k, _ in LIMIT_METRICS])
            + " |")
    return "\n".join(lines)


def family_limit_table(names: Sequence[str], labels: Mapping[str, str],
                       summ: Mapping[str, LimitSummary]) -> str:
    """Markdown: per family (rows) and agent (columns), envelope hits / guarded sim steps per
    minute (family means)."""
    fams = list(dict.fromkeys(f for p in names for f in summ[p].per_family))
    lines = ["| family | " + " | ".join(labels[p] for p in names) + " |",
             "|---|" + "---|" * len(names)]
    for f in fams:
        cells = []
        for p in names:
            m = summ[p].per_family.get(f)
            cells.append("n/a" if m is None else
                         f"{m['envelope_hits_per_min'].value:.3g} / "
                         f"{m['guarded_steps_per_min'].value:.3g}")
        lines.append(f"| {md_text(f)} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def front_table(res: MatchedResult, labels: Mapping[str, str]) -> str:
    """Markdown: the front's points, in order of limit use."""
    lines = ["| point | headline | limit use L [%] | on the front's line |", "|---|---|---|---|"]
    for pt in sorted(res.points, key=lambda x: x.limit_use.value):
        lines.append(f"| {labels[pt.agent]} | {_pct(pt.headline)} | "
                     f"{pt.limit_use.text(100.0)} | {'yes' if pt.on_line else 'no (dominated)'} |")
    return "\n".join(lines)


def _pct(e: Estimate) -> str:
    if not math.isfinite(e.value):
        return "n/a"
    ci = f" [{100 * e.low:+.1f}, {100 * e.high:+.1f}]" if math.isfinite(e.low) else ""
    return f"{100 * e.value:+.1f} %{ci}"


def _pp(e: Estimate) -> str:
    if not math.isfinite(e.value):
        return "n/a"
    ci = f" [{e.low:+.1f}, {e.high:+.1f}]" if math.isfinite(e.low) else ""
    return f"{e.value:+.1f} pt{ci}"


def matched_table(res: MatchedResult, labels: Mapping[str, str]) -> str:
    """Markdown: every compared agent against the front at its own limit use."""
    head = ["agent", "headline", "limit use L [%]", "front's headline at that use",
            "difference (headline points)", "vs the front's best point (any use)",
            "envelope hits / min vs tuned", "guarded steps / min vs tuned"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for c in res.comparisons:
        lines.append("| " + " | ".join([
            f"**{labels[c.agent]}**", _pct(c.headline), c.limit_use.text(100.0),
            _pct(c.front_headline), _pp(c.difference_points), _pp(c.best_difference_points),
            c.envelope_ratio_to_tuned.text(digits=3), c.guarded_ratio_to_tuned.text(digits=3)])
            + " |")
    return "\n".join(lines)


def summary_columns(s: LimitSummary, m: MatchedComparison | None) -> dict[str, float]:
    """The summary.csv columns of one agent: each limit metric with its interval and, for a
    compared agent, the front's headline at its use and the difference (nan otherwise)."""
    out: dict[str, float] = {}
    for k, _ in LIMIT_METRICS:
        own = s.metrics[k]
        out.update({k: own.value, f"{k}_low": own.low, f"{k}_high": own.high})
    for key, e in (("front_headline_at_use", None if m is None else m.front_headline),
                   ("matched_difference_points", None if m is None else m.difference_points),
                   ("front_best_difference_points",
                    None if m is None else m.best_difference_points),
                   ("envelope_ratio_to_tuned", None if m is None else m.envelope_ratio_to_tuned),
                   ("guarded_ratio_to_tuned", None if m is None else m.guarded_ratio_to_tuned)):
        out.update({key: math.nan if e is None else e.value,
                    f"{key}_low": math.nan if e is None else e.low,
                    f"{key}_high": math.nan if e is None else e.high})
    return out


def family_columns(s: LimitSummary, family: str) -> dict[str, float]:
    """The families.csv columns of one agent and family (nan where it has no episode)."""
    out: dict[str, float] = {}
    m = s.per_family.get(family)
    for k, _ in LIMIT_METRICS:
        e = None if m is None else m[k]
        out.update({k: math.nan if e is None else e.value,
                    f"{k}_low": math.nan if e is None else e.low,
                    f"{k}_high": math.nan if e is None else e.high})
    return out


def plot_front(res: MatchedResult, summ: Mapping[str, LimitSummary],
               headlines: Mapping[str, Any], names: Sequence[str],
               labels: Mapping[str, str], path: Path) -> Path:
    """PNG: headline (exp(H) - 1, %) against limit use L (%): the front as a line through its
    non-dominated points, every reported agent as a point with its intervals on both axes
    (``headlines``: agent -> :class:`~washout_gym.train.common.headline.Change`)."""
    from washout_gym.agents.io import atomic_save_figure
    from washout_gym.train.evaluation.plots import _plt

    plt = _plt()
    fig, ax = plt.subplots(figsize=(7.8, 5.2))
    line = sorted((p for p in res.points if p.on_line), key=lambda x: x.limit_use.value)
    front = {p.agent for p in res.points}
    first = True
    right = 0.0
    for p in names:
        h, u = headlines[p], summ[p].metrics["limit_use"]
        if not (math.isfinite(h.value) and math.isfinite(u.value)):
            continue
        x, y = 100 * u.value, 100 * h.value
        right = max(right, 100 * u.high if math.isfinite(u.high) else x)
        xerr = [[x - 100 * u.low], [100 * u.high - x]] if math.isfinite(u.low) else None
        yerr = [[y - 100 * h.low], [100 * h.high - y]] if math.isfinite(h.low) else None
        if p in front:
            ax.errorbar(x, y, xerr=xerr, yerr=yerr, ls="none", capsize=2, zorder=2,
                        marker="s", ms=4, color="0.35", alpha=0.8,
                        label="front points (static, one per limit weight)" if first else None)
            ax.annotate(labels[p], (x, y), textcoords="offset points", xytext=(4, 4),
                        fontsize=7, color="0.25")
            first = False
        else:
            ax.errorbar(x, y, xerr=xerr, yerr=yerr, ls="none", capsize=2, zorder=3,
                        marker="o", ms=6, label=labels[p])
    if line:
        xs = [100 * p.limit_use.value for p in line]
        ys = [100 * p.headline.value for p in line]
        ax.plot(xs, ys, color="0.2", lw=1.8, zorder=1,
                label="static Pareto front (non-dominated points)")
        ax.plot([xs[-1], max(right, xs[-1])], [ys[-1], ys[-1]], color="0.2", lw=1.0, ls=":",
                zorder=1, label="front beyond its largest use (flat)")
    ax.set_xlabel("limit use L [% of sim steps, weighted as the reward's limit-hit term]")
    ax.set_ylabel("headline: error vs the reference drive [%]")
    ax.set_title("Cue fidelity against use of the motion base's limits")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    atomic_save_figure(fig, path)
    plt.close(fig)
    return path


def section(names: Sequence[str], labels: Mapping[str, str], summ: Mapping[str, LimitSummary],
            res: MatchedResult, plot: str | None) -> list[str]:
    """The report's lines of the limit-use and matched-use sections (agent names are user
    text: escaped for Markdown here)."""
    labels = {p: md_text(v) for p, v in labels.items()}
    out = ["## Limit use", "", limit_table(names, labels, summ), "",
           "Per minute of flight: sim steps in which the envelope or the acceleration limit "
           "changed the command (**envelope hits**) and in which the stroke guard scaled the "
           "step back (**guarded sim steps**, the guard activations of docs/physics.md §5.9). "
           "**Limit use L**: the reward's own limit-hit term per agent step "
           "(envs/limits.py: w_env x envelope-hit share + w_guard x guarded share + w_viol x "
           "violations per agent step), as a percentage. Each is the macro mean over families "
           "of the episodes' values, with the headline's stratified bootstrap interval.", "",
           "### By family: envelope hits / guarded sim steps per minute", "",
           family_limit_table(names, labels, summ), ""]
    out += ["## At matched limit use", ""]
    if not res.points:
        out += ["No point of the static Pareto front was evaluated (static agents named "
                f"`{FRONT_PREFIX}<weight>`, `washout-gym tune --front`, beside `tuned`).", ""]
    else:
        out += ["The static Pareto front: the vector tuned on the training split for each "
                "limit-use penalty weight (`tune --front`), with `tuned` its point at weight 0, "
                "evaluated here.", "", front_table(res, labels), ""]
    if res.comparisons:
        out += [matched_table(res, labels), "",
                "**front's headline at that use**: the front's line (its non-dominated points) "
                "interpolated at the agent's limit use L (flat above its largest use, n/a "
                "below its least). **difference**: the agent's headline minus the front's, in "
                "headline points (negative: less error than static tuning at the same use of "
                "the limits), with a paired bootstrap interval (episodes resampled within "
                "families, the same draws for the agent and every front point). **vs the "
                "front's best point**: the agent's headline minus that of the front's best "
                "static vector at any limit use, same interval (the stricter comparison; the "
                "only one below the front's least use). **vs tuned**: "
                "the agent's rate over the tuned vector's (1 = the same use).", ""]
    if plot:
        out += [f"![{plot}]({plot})", ""]
    return out
