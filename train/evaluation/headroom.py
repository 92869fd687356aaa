"""Headroom as a command (issue 18, item 5): per family, how much of the gap between the tuned
static vector and the per-scenario oracle (an upper bound) each agent of an evaluation closed.

Read from an evaluation's ``families.csv`` (``washout-gym evaluate``; one row per pooled agent
and family, ``headline`` = exp(h) - 1 with h the family's mean log-ratio to the reference
drive). Per family f and agent A::

    captured_f(A) = (h_f(tuned) - h_f(A)) / (h_f(tuned) - h_f(oracle))

1 = as good as the oracle, 0 = as the tuned vector, negative = worse than it; undefined (n/a)
where the oracle is not better than the tuned vector (no headroom). The last row is the
headline (the macro mean over families of h, from ``summary.csv``'s ``headline_log``), the same
share of the macro gap.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from washout_gym.envs.util.errors import ConfigError
from washout_gym.envs.util.io import atomic_write_csv, atomic_write_text
from washout_gym.envs.util.text import escape_controls

ALL = "headline (all families)"
"""The label of the macro row."""


def _read(path: Path) -> list[dict[str, str]]:
    if not path.is_file():
        raise ConfigError(f"{path}: not found; `washout-gym evaluate ... --output "
                          f"{path.parent}` writes it")
    with path.open(newline="") as fh:
        return list(csv.DictReader(fh))


def _log(v: str, where: str) -> float:
    try:
        x = float(v)
    except ValueError:
        raise ConfigError(f"{where}: {v!r} is not a number") from None
    return math.log1p(x) if x > -1.0 else math.nan


def headroom_rows(results: str | Path, tuned: str = "tuned", oracle: str = "oracle"
                  ) -> tuple[list[str], list[dict[str, Any]]]:
    """The agents compared (every pooled agent but the reference, still, tuned and oracle
    anchors) and one row per family (and :data:`ALL`): ``family``, ``tuned``, ``oracle``
    (headline points, exp(h) - 1) and per agent its headline and its share captured."""
    folder = Path(results)
    fam_rows = _read(folder / "families.csv")
    summary = _read(folder / "summary.csv")
    h: dict[tuple[str, str], float] = {}
    for r in fam_rows:
        h[(r["agent"], r["family"])] = _log(r["headline"], f"{folder / 'families.csv'}")
    for r in summary:
        if r.get("headline_log"):
            h[(r["agent"], ALL)] = float(r["headline_log"])
    agents = list(dict.fromkeys(r["agent"] for r in fam_rows))
    for need in (tuned, oracle):
        if need not in agents:
            raise ConfigError(f"{folder}: no agent {need!r} in families.csv (agents: {agents}); "
                              f"evaluate the tuned and oracle anchors beside the learned ones")
    compared = [a for a in agents if a not in (tuned, oracle, "reference", "still")]
    families = list(dict.fromkeys(r["family"] for r in fam_rows)) + [ALL]
    rows = []
    for f in families:
        t, o = h.get((tuned, f), math.nan), h.get((oracle, f), math.nan)
        row: dict[str, Any] = {"family": f, "tuned": math.expm1(t), "oracle": math.expm1(o)}
        gap = t - o
        for a in compared:
            x = h.get((a, f), math.nan)
            row[a] = math.expm1(x)
            row[f"{a}_captured"] = (t - x) / gap if gap > 1e-12 else math.nan
        rows.append(row)
    return compared, rows


def markdown_cell(text: Any) -> str:
    """``text`` safe in a Markdown table cell: control characters escaped, pipes quoted."""
    return escape_controls(str(text)).replace("|", "\\|").replace("\n", " ")


def _pct(x: float) -> str:
    return "n/a" if not math.isfinite(x) else f"{100 * x:+.1f} %"


def headroom_markdown(compared: Sequence[str], rows: Sequence[dict[str, Any]]) -> str:
    """The table: per family the tuned vector's and the oracle's headline, then per agent its
    headline and (in brackets) the share of the tuned-to-oracle headroom it captured."""
    head = ["family", "tuned", "oracle (upper bound)", *compared]
    lines = ["| " + " | ".join(markdown_cell(c) for c in head) + " |",
             "|" + "---|" * len(head)]
    for r in rows:
        cells = [markdown_cell(r["family"]), _pct(r["tuned"]), _pct(r["oracle"])]
        for a in compared:
            cap = r[f"{a}_captured"]
            share = "n/a" if not math.isfinite(cap) else f"{100 * cap:.0f} %"
            cells.append(f"{_pct(r[a])} ({share})")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def write_headroom(results: str | Path, output: str | Path | None = None) -> Path:
    """``headroom.md`` and ``headroom.csv`` into ``output`` (default: the results folder);
    returns the Markdown file."""
    compared, rows = headroom_rows(results)
    out = Path(output) if output is not None else Path(results)
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_csv(out / "headroom.csv", rows)
    text = ("# Headroom per family\n\n"
            f"From `{Path(results).as_posix()}/families.csv` and `summary.csv` (`washout-gym "
            "headroom`). Each cell: the headline against the reference drive (exp of the "
            "family's mean log-ratio, minus 1) and, in brackets, the share of the headroom "
            "between the tuned vector and the per-scenario oracle (an upper bound) that the "
            "agent captured: (h_tuned - h_agent) / (h_tuned - h_oracle) on the log scale; "
            "negative = worse than the tuned vector.\n\n"
            + headroom_markdown(compared, rows) + "\n")
    return atomic_write_text(out / "headroom.md", text)
