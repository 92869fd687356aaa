"""The results folder of an evaluation: CSV tables, ``report.md``, ``meta.json`` and plots.

:func:`write` takes an :class:`~washout_gym.train.evaluation.evaluation.EvaluationResult` and writes
(atomically):

* ``results.csv`` -- one row per agent x scenario x seed (``agent`` as evaluated, ``pooled``
  the name it is reported under, ``role``, ``family``, every metric, and ``log_ratio`` =
  log(perceived-error RMS / the reference's on the same episode));
* ``summary.csv`` -- per reported agent: the headline and episode mean with their intervals,
  the headroom closed, limit events, the limit use per minute of flight with intervals and,
  for agents compared with the static Pareto front, the front's headline at their limit use
  and the difference (:mod:`washout_gym.train.evaluation.limit_use`);
* ``families.csv`` -- per reported agent and family: the same per family;
* ``front.csv`` and ``front.png`` -- the static Pareto front's points (when evaluated) and
  headline against limit use for every agent;
* ``omct.csv`` -- per reported agent, OMCT channel and frequency: gain and phase of the cab's
  cue, the perceived cue and the perceived error (averaged as complex ratios over seeds);
* ``report.md`` and the PNG plots; ``meta.json`` (agents, split, seeds, env, command).

Agents named ``<name>_s<seed>`` are reported pooled over their seeds as ``<name>``
(:mod:`washout_gym.train.common.headline`), each seed also in its own table.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from washout_gym.agents.io import atomic_write_csv, atomic_write_json, atomic_write_text
from washout_gym.envs.physics.metrics import CHANNELS
from washout_gym.envs.util.text import md_code, md_text
from washout_gym.train.common.episode_row import EpisodeRow
from washout_gym.train.common.headline import (
    BOOTSTRAP_RESAMPLES,
    BOOTSTRAP_SEED,
    HeadlineSummary,
    log_ratio,
    summarize,
)
from washout_gym.train.evaluation.evaluation import ANCHOR_ORDER, EvaluationResult, slug
from washout_gym.train.evaluation.omct import CHANNEL_INDEX, RESPONSES

ID_COLUMNS = ("agent", "pooled", "role", "kind", "scenario", "family", "seed", "terminated")

FIRST_COLUMNS = ("agent", "pooled", "role", "kind", "scenario", "family", "seed",
                 "perceived_error_rms", "log_ratio", "envelope_hits", "guard_activations",
                 "stroke_violations", "false_cues", "episode_return", "workspace_use",
                 "min_margin")

ROLE_LABEL = {"still": "anchor: cab still (all gains 0, no tilt)",
              "reference": "anchor: the reference drive",
              "tuned": "anchor: static vector tuned on the training split",
              "oracle": "UPPER BOUND: a vector per scenario, tuned on these scenarios",
              "mpc_preview": "UPPER BOUND: model-predictive cueing that knows the aircraft "
                             "cue over its horizon",
              "mpc": "model-predictive cueing, causal (the cue ahead predicted from the cues "
                     "so far)",
              "static": "static vector", "learned": "learned"}


def mean_ci(x: Sequence[float]) -> tuple[float, float, int]:
    """(mean, half-width of the 95 % normal-approximation interval, n) of the finite
    values (for the secondary metrics; the headline has its bootstrap)."""
    a = np.asarray([v for v in x if v is not None and math.isfinite(v)], dtype=np.float64)
    n = a.size
    if n == 0:
        return math.nan, math.nan, 0
    if n == 1:
        return float(a[0]), math.nan, 1
    return float(a.mean()), float(1.96 * a.std(ddof=1) / math.sqrt(n)), n


def _fmt(m: float, h: float = math.nan) -> str:
    if not math.isfinite(m):
        return "n/a"
    s = f"{m:.4g}"
    return s if not math.isfinite(h) else f"{s} ± {h:.2g}"


def _pct(x: float) -> str:
    return "n/a" if not math.isfinite(x) else f"{100 * x:.0f} %"


class Groups:
    """The reported agents of a result: pooled names in report order (anchors first, in
    :data:`ANCHOR_ORDER`, then the rest as evaluated), their rows, roles and members."""

    def __init__(self, result: EvaluationResult) -> None:
        self.result = result
        order: dict[str, None] = {}
        for role in ANCHOR_ORDER:
            for a in result.agents:
                if a.role == role:
                    order.setdefault(a.pooled, None)
        for a in result.agents:
            order.setdefault(a.pooled, None)
        self.names = list(order)
        self.members = {p: [a.name for a in result.agents if a.pooled == p] for p in self.names}
        self.role = {a.pooled: a.role for a in result.agents}
        by_agent: dict[str, list[EpisodeRow]] = {}
        for r in result.rows:
            by_agent.setdefault(r.agent, []).append(r)
        self.by_agent = by_agent
        self.rows = {p: [r for m in self.members[p] for r in by_agent.get(m, [])]
                     for p in self.names}

    def label(self, pooled: str) -> str:
        """The column label of pooled agent ``pooled``: its name, with the seed count when it
        pools seeds."""
        n = len(self.members[pooled])
        return pooled if n == 1 and self.members[pooled][0] == pooled else \
            f"{pooled} ({n} seed{'s' if n > 1 else ''})"


def summaries(result: EvaluationResult, groups: Groups | None = None
              ) -> dict[str, HeadlineSummary]:
    """The headline summary of every reported agent (pooled) against the reference."""
    g = groups or Groups(result)
    ref = g.rows["reference"]
    return {p: summarize(p, g.rows[p], ref) for p in g.names}


def _oracle(g: Groups, summ: dict[str, HeadlineSummary]) -> HeadlineSummary | None:
    names = [p for p in g.names if g.role[p] == "oracle"]
    return summ[names[0]] if names else None


def headline_table(result: EvaluationResult, summ: dict[str, HeadlineSummary] | None = None,
                   groups: Groups | None = None) -> str:
    """The Markdown headline table (one row per reported agent)."""
    g = groups or Groups(result)
    summ = summ or summaries(result, g)
    oracle = _oracle(g, summ)
    head = ["agent", "role", "episodes", "headline: macro mean log-ratio vs reference",
            "episode mean vs reference", "perceived error RMS (mean)",
            "headroom closed (log / mean)", "stroke violations", "guard activations",
            "false cues"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for p in g.names:
        s, rs = summ[p], g.rows[p]
        ref = p == "reference"
        hl, hm = s.headroom(oracle) if oracle is not None and not ref else (math.nan, math.nan)
        lines.append("| " + " | ".join([
            f"**{md_text(g.label(p))}**" if g.role[p] == "learned" else md_text(g.label(p)),
            ROLE_LABEL[g.role[p]], str(s.episodes),
            "—" if ref else s.headline.text(), "—" if ref else s.episode_mean.text(),
            _fmt(*mean_ci([r["perceived_error_rms"] for r in rs])[:2]),
            "—" if ref or g.role[p] == "oracle" else f"{_pct(hl)} / {_pct(hm)}",
            str(int(sum(r["stroke_violations"] for r in rs))),
            _fmt(*mean_ci([r["guard_activations"] for r in rs])[:2]),
            _fmt(*mean_ci([r["false_cues"] for r in rs])[:2])]) + " |")
    return "\n".join(lines)


def family_table(result: EvaluationResult, summ: dict[str, HeadlineSummary],
                 groups: Groups) -> str:
    """Per family (rows) and reported agent (columns): the family's mean log-ratio as a
    change vs the reference, with its interval; the reference's mean error beside."""
    g = groups
    others = [p for p in g.names if p != "reference"]
    ref = summ["reference"]
    lines = ["| family | episodes | reference error | " + " | ".join(
        md_text(g.label(p)) for p in others) + " |", "|---|---|---|" + "---|" * len(others)]
    for fc in ref.per_family:
        cells = []
        for p in others:
            f = {x.family: x for x in summ[p].per_family}.get(fc.family)
            cells.append("n/a" if f is None else f.headline.text())
        lines.append(f"| {md_text(fc.family)} | {fc.episodes} | {fc.reference_error:.4g} | " +
                     " | ".join(cells) + " |")
    return "\n".join(lines)


def seed_table(result: EvaluationResult, groups: Groups) -> str | None:
    """Each seed of a pooled agent on its own (None when no agent has several)."""
    pooled = [p for p in groups.names if len(groups.members[p]) > 1]
    if not pooled:
        return None
    ref = groups.rows["reference"]
    lines = ["| agent | pooled as | headline | episode mean |", "|---|---|---|---|"]
    for p in pooled:
        for m in groups.members[p]:
            s = summarize(m, groups.by_agent[m], ref)
            lines.append(f"| {md_text(m)} | {md_text(p)} | {s.headline.text()} | "
                         f"{s.episode_mean.text()} |")
    return "\n".join(lines)


def metric_columns(rows: Sequence[Mapping[str, Any]]) -> list[str]:
    """The numeric columns of ``rows`` other than :data:`ID_COLUMNS` (booleans excluded), in
    first-seen order."""
    cols: dict[str, None] = {}
    for r in rows:
        for k, v in r.items():
            if k not in ID_COLUMNS and isinstance(v, (int, float)) and not isinstance(v, bool):
                cols.setdefault(k, None)
    return list(cols)


def full_table(result: EvaluationResult, groups: Groups) -> str:
    """Every metric (rows) by reported agent (columns): mean ± 95 % half-width."""
    g = groups
    cols = metric_columns(result.rows)
    lines = ["| metric | " + " | ".join(md_text(g.label(p)) for p in g.names) + " |",
             "|---|" + "---|" * len(g.names)]
    for c in cols:
        if c == "seed":
            continue
        cells = [_fmt(*mean_ci([r.get(c, math.nan) for r in g.rows[p]])[:2]) for p in g.names]
        lines.append(f"| {md_text(c)} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def omct_points(result: EvaluationResult, groups: Groups) -> list[dict[str, Any]]:
    """OMCT responses per reported agent, channel and frequency: the complex ratios averaged
    over the agent's seeds and evaluation seeds."""
    member_of = {m: p for p in groups.names for m in groups.members[p]}
    acc: dict[tuple[str, str, int], list[dict[str, Any]]] = {}
    for r in result.omct:
        acc.setdefault((member_of[r["agent"]], r["channel"], r["k"]), []).append(r)
    out = []
    for p in groups.names:
        for (q, ch, k), rs in sorted(((key, v) for key, v in acc.items() if key[0] == p),
                                     key=lambda kv: (CHANNEL_INDEX[kv[0][1]],
                                                     kv[0][2])):
            row: dict[str, Any] = {"agent": q, "channel": ch, "k": k,
                                   "omega_rad_s": rs[0]["omega_rad_s"], "n": len(rs)}
            for name in RESPONSES:
                h = np.mean([x[f"{name}_gain"] * np.exp(1j * np.radians(
                    np.nan_to_num(x[f"{name}_phase_deg"]))) for x in rs])
                row[f"{name}_gain"] = float(abs(h))
                row[f"{name}_phase_deg"] = (float(np.degrees(np.angle(h))) if abs(h) > 1e-12
                                            else math.nan)
            out.append(row)
    return out



def omct_table(points: Sequence[dict[str, Any]], agents: Sequence[str]) -> str:
    """Markdown: per channel and frequency, each agent's perceived-cue gain / phase and
    perceived-error gain / phase."""
    head = ["channel", "ω [rad/s]"]
    for a in agents:
        head += [f"{md_text(a)}: perceived gain / phase", f"{md_text(a)}: error gain / phase"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    keys = sorted({(p["channel"], p["k"]) for p in points},
                  key=lambda x: (CHANNEL_INDEX[x[0]], x[1]))
    by = {(p["agent"], p["channel"], p["k"]): p for p in points}
    for ch, k in keys:
        om = next(p["omega_rad_s"] for p in points if p["channel"] == ch and p["k"] == k)
        cells = [ch, f"{om:.3g}"]
        for a in agents:
            p = by.get((a, ch, k))
            cells += (["n/a", "n/a"] if p is None else
                      [_gain_phase(p["perceived_gain"], p["perceived_phase_deg"]),
                       _gain_phase(p["error_gain"], p["error_phase_deg"])])
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _gain_phase(g: float, ph: float) -> str:
    return f"{g:.2f} / " + ("—" if not math.isfinite(ph) else f"{ph:+.0f}°")


def _result_rows(result: EvaluationResult, groups: Groups) -> list[dict[str, Any]]:
    info = {a.name: a for a in result.agents}
    ref = {(r.scenario, r.seed): r.perceived_error_rms for r in groups.by_agent["reference"]}
    out = []
    for r in result.rows:
        a = info[r.agent]
        e, er = r.perceived_error_rms, ref.get((r.scenario, r.seed), math.nan)
        lr = float(log_ratio(e, er)) if math.isfinite(er) else math.nan
        out.append({**r, "pooled": a.pooled, "role": a.role, "log_ratio": lr})
    return out


def _columns(rows: Sequence[dict[str, Any]]) -> list[str]:
    rest: dict[str, None] = {}
    for r in rows:
        for k in r:
            if k not in FIRST_COLUMNS:
                rest.setdefault(k, None)
    return list(FIRST_COLUMNS) + list(rest)


def _summary_rows(groups: Groups, summ: dict[str, HeadlineSummary]) -> list[dict[str, Any]]:
    oracle = _oracle(groups, summ)
    out = []
    for p in groups.names:
        s, rs = summ[p], groups.rows[p]
        hl, hm = s.headroom(oracle)
        out.append({
            "agent": p, "role": groups.role[p], "members": " ".join(groups.members[p]),
            "episodes": s.episodes, "families": s.families,
            "headline": s.headline.value, "headline_low": s.headline.low,
            "headline_high": s.headline.high, "headline_log": s.headline.log,
            "episode_mean": s.episode_mean.value, "episode_mean_low": s.episode_mean.low,
            "episode_mean_high": s.episode_mean.high, "perceived_error_rms": s.error,
            "reference_perceived_error_rms": s.reference_error,
            "headroom_closed_log": hl, "headroom_closed_mean": hm,
            "stroke_violations": int(sum(r["stroke_violations"] for r in rs)),
            "guard_activations_mean": mean_ci([r["guard_activations"] for r in rs])[0],
            "false_cues_mean": mean_ci([r["false_cues"] for r in rs])[0]})
    return out


def _family_rows(groups: Groups, summ: dict[str, HeadlineSummary]) -> list[dict[str, Any]]:
    return [{"agent": p, "family": f.family, "episodes": f.episodes,
             "perceived_error_rms": f.error, "reference_perceived_error_rms": f.reference_error,
             "headline": f.headline.value, "headline_low": f.headline.low,
             "headline_high": f.headline.high, "episode_mean": f.episode_mean.value,
             "episode_mean_low": f.episode_mean.low, "episode_mean_high": f.episode_mean.high}
            for p in groups.names for f in summ[p].per_family]


def write_plots(result: EvaluationResult, groups: Groups, points: Sequence[dict[str, Any]],
                out: Path) -> list[str]:
    """The PNG plots into ``out``; returns their file names."""
    from washout_gym.train.evaluation import plots

    files: list[str] = []
    if result.traces:
        traces = list(result.traces)
        files.append(plots.plot_cues(traces, out / "cues.png").name)
        legs = plots.plot_legs(traces, result.configs[traces[0].agent], out / "legs.png")
        if legs is not None:
            files.append(legs.name)
        role = {a.name: a.role for a in result.agents}
        for tr in traces:
            if role[tr.agent] not in ("reference", "still"):
                files.append(plots.plot_params(tr, result.configs[tr.agent],
                                               out / f"params_{slug(tr.agent)}.png").name)
    for response, title in (("perceived", "OMCT: perceived cab cue / perceived aircraft cue"),
                            ("error", "OMCT: perceived error / perceived aircraft cue"),
                            ("cue", "OMCT: cab motion cue / aircraft cue")):
        name = "omct.png" if response == "perceived" else f"omct_{response}.png"
        p = plots.plot_omct(points, groups.names, response, out / name, title)
        if p is not None:
            files.append(p.name)
    return files


@dataclass
class LimitReport:
    """The limit-use part of a results folder (:mod:`washout_gym.train.evaluation.limit_use`): per
    reported agent its summary, the comparison at matched use, the report's lines, extra
    summary.csv / families.csv columns and the front's table rows."""

    summaries: dict[str, Any]
    matched: Any
    lines: list[str]
    summary_columns: dict[str, dict[str, float]]
    front_rows: list[dict[str, Any]]


def limit_report(result: EvaluationResult, groups: Groups, summ: dict[str, HeadlineSummary],
                 out: Path, plots: bool) -> LimitReport:
    """Limit use per agent and family, the front and the comparison at matched use; writes
    ``front.png`` into ``out`` when ``plots`` and a front or an agent exists."""
    from washout_gym.train.common.run_config import EnvSpec
    from washout_gym.train.evaluation import limit_use as lu

    cfg_of: dict[str, Any] = dict(result.configs)
    missing = [a.name for a in result.agents if a.name not in cfg_of]
    if missing:
        base = EnvSpec(result.env).build()
        cfg_of.update({m: base for m in missing})
    labels = {p: groups.label(p) for p in groups.names}
    ls = {p: lu.summarize_limits(p, groups.rows[p], cfg_of) for p in groups.names}
    matched = lu.matched_use(groups.rows, groups.role, groups.names, cfg_of)
    by = {c.agent: c for c in matched.comparisons}
    cols = {p: lu.summary_columns(ls[p], by.get(p)) for p in groups.names}
    plot = None
    if plots:
        plot = lu.plot_front(matched, ls, {p: summ[p].headline for p in groups.names},
                             groups.names, labels, out / "front.png").name
    front_rows = [{"agent": pt.agent, "on_line": pt.on_line, "headline": pt.headline.value,
                   "headline_low": pt.headline.low, "headline_high": pt.headline.high,
                   "headline_log": pt.headline_log, "limit_use": pt.limit_use.value,
                   "limit_use_low": pt.limit_use.low, "limit_use_high": pt.limit_use.high,
                   **{k: ls[pt.agent].metrics[k].value for k, _ in lu.LIMIT_METRICS[:2]}}
                  for pt in matched.points]
    return LimitReport(ls, matched, lu.section(groups.names, labels, ls, matched, plot), cols,
                       front_rows)


def render(result: EvaluationResult, summ: dict[str, HeadlineSummary], groups: Groups,
           points: Sequence[dict[str, Any]], plots: Sequence[str],
           limits: Sequence[str] = ()) -> str:
    """The whole ``report.md`` (``limits``: the limit-use sections' lines, after the family
    table)."""
    r = result
    n_fam = len(dict.fromkeys(r.families[n] for n in r.scenarios))
    # user text (agent, family, scenario names, paths) is escaped in every cell and heading
    out = [f"# Evaluation: {', '.join(md_text(groups.label(p)) for p in groups.names)}", "",
           f"Split **{md_text(r.split)}**: {len(r.scenarios)} scenarios in {n_fam} families, "
           f"reset seeds {list(r.seeds)}, env config {md_code(r.env)}; every agent flew the "
           f"same episodes.", "", f"Command: {md_code(r.command, 2000)}", ""]
    if r.notes:
        out += ["**Notes:**", ""] + [f"- {md_text(n, 2000)}" for n in r.notes] + [""]
    out += ["## Headline", "", headline_table(r, summ, groups), "",
            "**headline**: the macro-average over families of the mean per-episode log-ratio "
            "of perceived-error RMS, agent over reference on the same episode, shown as "
            "exp(.) - 1 (every family weighs the same). **episode mean**: mean error over "
            "all episodes, as a change vs the reference's. Brackets: 95 % bootstrap "
            f"intervals ({BOOTSTRAP_RESAMPLES} resamples of episodes within each family, "
            f"numpy seed {BOOTSTRAP_SEED}). **headroom closed** = (reference - agent) / "
            "(reference - oracle), on the headline's log scale / on the episode mean. The "
            "oracle is tuned on the evaluated scenarios themselves: an upper bound on static "
            "tuning, not a result. Perceived-error RMS is threshold-normalised (1 = just "
            f"noticeable), the RMS over the channels {list(CHANNELS)}. Stroke violations: "
            "total sim steps; guard activations and false cues: mean sim steps per episode.",
            "", "## By scenario family", "",
            "Change of the family's mean log-ratio vs the reference (exp(.) - 1, 95 % "
            "bootstrap interval within the family); reference error: the reference's mean "
            "perceived-error RMS in the family.", "", family_table(r, summ, groups), ""]
    out += list(limits)
    seeds = seed_table(r, groups)
    if seeds:
        out += ["## Each training seed", "", seeds, ""]
    if points:
        out += ["## OMCT", "",
                "Per input channel and test frequency (ICAO 9625 OMCT sinusoids), the "
                "cab-to-aircraft response on that channel: perceived cab cue over perceived "
                "aircraft cue, and perceived error over perceived aircraft cue (gain [-] / "
                "phase, negative = lag), least-squares fits over the second half of each "
                "record; [omct.csv](omct.csv) also holds the cab's physical cue response "
                "(the classic OMCT quantity).", "",
                omct_table(points, groups.names), ""]
    out += ["## Every metric", "", full_table(r, groups), ""]
    if plots:
        out += ["## Plots", ""] + [f"![{p}]({p})" for p in plots] + [""]
    return "\n".join(out)


def write(result: EvaluationResult, output: str | Path, plots: bool = True
          ) -> dict[str, Any]:
    """Write the results folder (module docstring); returns the paths and the headline
    table (Markdown)."""
    out = Path(output)
    out.mkdir(parents=True, exist_ok=True)
    groups = Groups(result)
    summ = summaries(result, groups)
    rows = _result_rows(result, groups)
    atomic_write_csv(out / "results.csv", rows, _columns(rows))
    lim = limit_report(result, groups, summ, out, plots)
    atomic_write_csv(out / "summary.csv", [{**r, **lim.summary_columns[r["agent"]]}
                                           for r in _summary_rows(groups, summ)])
    atomic_write_csv(out / "families.csv", _with_family_limits(_family_rows(groups, summ),
                                                               lim))
    if lim.front_rows:
        atomic_write_csv(out / "front.csv", lim.front_rows)
    points = omct_points(result, groups)
    if points:
        atomic_write_csv(out / "omct.csv", points)
    files = write_plots(result, groups, points, out) if plots else []
    if plots:
        files.append("front.png")
    atomic_write_text(out / "report.md", render(result, summ, groups, points,
                                                [f for f in files if f != "front.png"],
                                                lim.lines))
    meta = {"agents": [{"name": a.name, "kind": a.kind, "role": a.role, "pooled": a.pooled,
                        "spec": a.spec} for a in result.agents],
            "split": result.split, "n_scenarios": len(result.scenarios),
            "families": sorted(set(result.families.values())), "seeds": list(result.seeds),
            "env": result.env, "scenario_config": _portable(result.scenario_config, out),
            "command": result.command, "notes": list(result.notes),
            "bootstrap": {"resamples": BOOTSTRAP_RESAMPLES, "seed": BOOTSTRAP_SEED}}
    atomic_write_json(out / "meta.json", meta)  # no machine paths: pkg: or relative to out
    return {"report": out / "report.md", "csv": out / "results.csv",
            "summary": out / "summary.csv", "plots": files,
            "headline": headline_table(result, summ, groups), "summaries": summ}


def _with_family_limits(rows: list[dict[str, Any]], lim: LimitReport) -> list[dict[str, Any]]:
    """families.csv rows with each agent's limit use in the family (and its interval)."""
    from washout_gym.train.evaluation.limit_use import family_columns

    return [{**r, **family_columns(lim.summaries[r["agent"]], r["family"])} for r in rows]


def _portable(path: str | None, folder: Path) -> str | None:
    """A scenario config as the results folder ``folder`` names it: ``pkg:NAME`` or relative
    to the folder (never a machine path)."""
    if path is None:
        return None
    from washout_gym.envs.config.paths import portable_path, resolve_path

    try:
        return portable_path(resolve_path(path), folder)
    except Exception:  # noqa: BLE001 - a name that no longer resolves is kept as given
        return path
