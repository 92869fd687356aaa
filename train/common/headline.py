"""The headline metric of an evaluation, and its confidence interval.

For an agent A and the reference drive R flown on the same episodes (paired by scenario and
reset seed), with e the episode's perceived-error RMS (threshold-normalised, see
:mod:`washout_gym.envs.physics.metrics`):

* **headline** H = the macro-average over scenario families of the mean per-episode
  log-ratio, ``H = mean_f mean_{i in f} log(e_A,i / e_R,i)``, reported as the change
  ``exp(H) - 1`` (-0.30 = "30 % less perceived error than the reference, typically"). Every
  family weighs the same, however many episodes it holds (72 OMCT sinusoids count as much as
  one recording), and every episode counts by its *relative* change, so neither the long,
  high-error aircraft manoeuvres nor the many small OMCT signals dominate;
* **episode mean** ``M = sum_i e_A,i / sum_i e_R,i - 1``, the change of the mean error over
  all episodes (what earlier reports called "change of the mean");
* **headroom closed** by A against an upper bound O (the per-scenario oracle):
  ``(R - A) / (R - O)`` on both scales, i.e. ``H_A / H_O`` on the headline's log scale
  (R's is 0) and ``(sum e_R - sum e_A) / (sum e_R - sum e_O)`` on the episode mean. 1 = as good
  as the oracle, 0 = no better than the reference, < 0 = worse.

Confidence intervals: 95 % percentile bootstrap, stratified by family (each resample draws,
within every family, as many episodes as it has, with replacement, keeping each episode's pair
together), :data:`BOOTSTRAP_RESAMPLES` resamples from ``numpy.random.default_rng``
(:data:`BOOTSTRAP_SEED`), the same resamples for H and M. A family of one episode contributes
no spread of its own, so with few episodes per family the interval is narrower than the
uncertainty about new families; it measures the uncertainty over the episodes evaluated.

Agents trained with several seeds are named ``<name>_s<seed>``; :func:`pooled_name` maps them
to ``<name>``, and the pooled agent's episodes are those of all its seeds (each paired with the
reference's episode on the same scenario and reset seed).
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

BOOTSTRAP_RESAMPLES = 10_000
"""Bootstrap resamples of every confidence interval."""

BOOTSTRAP_SEED = 19770701
"""Seed of the bootstrap's generator (the library seed: reports are reproducible)."""

ERROR_KEY = "perceived_error_rms"
"""The per-episode error the headline is computed on."""

ERROR_FLOOR = 1e-6
"""Errors are floored here before the log-ratio (threshold-normalised, a millionth of a
just-noticeable error): an episode on which both drives are perfect (nothing happens in it)
has log-ratio 0, not nan."""


def log_ratio(err: Any, ref: Any) -> NDArray[np.float64]:
    """log(err / ref) with both floored at :data:`ERROR_FLOOR`."""
    return np.asarray(np.log(np.maximum(np.asarray(err, dtype=np.float64), ERROR_FLOOR) /
                             np.maximum(np.asarray(ref, dtype=np.float64), ERROR_FLOOR)))

_SEED_SUFFIX = re.compile(r"_s\d+$")


def pooled_name(agent: str) -> str:
    """``<name>`` for an agent named ``<name>_s<seed>`` (one of several training seeds),
    else the name itself."""
    return _SEED_SUFFIX.sub("", agent)


@dataclass(frozen=True)
class Change:
    """A relative change against the reference and its 95 % bootstrap interval (fractions:
    -0.25 is 25 % less error). ``log`` is the headline's log-scale value (nan for the
    episode mean)."""

    value: float
    low: float
    high: float
    log: float = math.nan

    def text(self) -> str:
        """``-25.0 % [-30.1, -19.8]``."""
        if not math.isfinite(self.value):
            return "n/a"
        ci = (f" [{100 * self.low:+.1f}, {100 * self.high:+.1f}]"
              if math.isfinite(self.low) else "")
        return f"{100 * self.value:+.1f} %{ci}"


@dataclass(frozen=True)
class FamilyChange:
    """One family of one agent: episodes, mean error of agent and reference, the change of
    its mean log-ratio (``exp(.) - 1``, with CI) and of its episode mean."""

    family: str
    episodes: int
    error: float
    reference_error: float
    headline: Change
    episode_mean: Change


@dataclass(frozen=True)
class HeadlineSummary:
    """The headline of one (possibly pooled) agent; see the module docstring."""

    agent: str
    episodes: int
    families: int
    headline: Change
    episode_mean: Change
    error: float
    reference_error: float
    per_family: tuple[FamilyChange, ...]

    def headroom(self, oracle: HeadlineSummary | None) -> tuple[float, float]:
        """Share of the headroom closed against ``oracle``: (on the log scale, on the
        episode mean); nan where the oracle is not better than the reference."""
        if oracle is None:
            return math.nan, math.nan
        lo = oracle.headline.log
        log_share = self.headline.log / lo if lo < 0 else math.nan
        # (R - A) / (R - O) with the episode means, = M_A / M_O with M = A / R - 1
        mo = oracle.episode_mean.value
        mean_share = self.episode_mean.value / mo if mo < 0 else math.nan
        return log_share, mean_share


def pair_rows(rows: Sequence[Mapping[str, Any]], reference: Sequence[Mapping[str, Any]],
              key: str = ERROR_KEY) -> tuple[NDArray[np.float64], NDArray[np.float64],
                                             list[str]]:
    """Agent and reference errors of the same episodes: ``(e_agent, e_reference, families)``,
    paired by (scenario, seed). Raises ValueError naming an episode the reference lacks."""
    ref = {(r["scenario"], int(r["seed"])): float(r[key]) for r in reference}
    ea, er, fam = [], [], []
    for r in rows:
        k = (r["scenario"], int(r["seed"]))
        if k not in ref:
            raise ValueError(f"the reference drive has no episode on scenario {k[0]!r} with "
                             f"reset seed {k[1]} to pair {r['agent']!r}'s with")
        ea.append(float(r[key]))
        er.append(ref[k])
        fam.append(str(r["family"]))
    return np.asarray(ea), np.asarray(er), fam


def family_index(families: Sequence[str]) -> tuple[list[str], NDArray[np.intp]]:
    """Distinct families in first-seen order and each episode's index into them."""
    names = list(dict.fromkeys(families))
    pos = {f: i for i, f in enumerate(names)}
    return names, np.array([pos[f] for f in families], dtype=np.intp)


def macro_mean(values: NDArray[np.float64], families: Sequence[str]) -> NDArray[np.float64]:
    """The mean over families of the mean over each family's episodes of every row of
    ``values`` ``(..., S)`` (``(...)``): how the headline averages its log-ratios, and how
    the limit use (:mod:`washout_gym.envs.limits`) is averaged beside it."""
    names, idx = family_index(families)
    v = np.asarray(values, dtype=np.float64)
    onehot = np.zeros((v.shape[-1], len(names)))
    onehot[np.arange(v.shape[-1]), idx] = 1.0
    per_family = (v @ onehot) / onehot.sum(axis=0)
    return np.asarray(per_family.mean(axis=-1))


def macro_log_ratio(err: NDArray[np.float64], ref: NDArray[np.float64],
                    families: Sequence[str]) -> NDArray[np.float64]:
    """H of every row of ``err`` ``(..., S)`` against ``ref`` ``(S,)``: the mean over families
    of the mean log-ratio over each family's episodes (``(...)``). The tuner's ``headline``
    objective and the report use this one function."""
    return macro_mean(log_ratio(err, ref), families)


def family_draws(idx: NDArray[np.intp], n_fam: int, resamples: int = BOOTSTRAP_RESAMPLES,
                 seed: int = BOOTSTRAP_SEED) -> list[NDArray[np.intp]]:
    """The stratified bootstrap's resamples: per family ``f`` (in order), ``(resamples,
    members)`` indices drawn with replacement among the episodes ``idx == f``. Every interval
    of the report draws these same resamples (same generator, same order)."""
    rng = np.random.default_rng(seed)
    out = []
    for f in range(n_fam):
        members = np.flatnonzero(idx == f)
        out.append(members[rng.integers(0, members.size, size=(resamples, members.size))])
    return out


def macro_mean_resamples(values: NDArray[np.float64], draws: Sequence[NDArray[np.intp]]
                         ) -> NDArray[np.float64]:
    """The macro mean (:func:`macro_mean`) of ``values`` ``(S,)`` in every resample of
    ``draws`` (:func:`family_draws`): ``(resamples,)``."""
    v = np.asarray(values, dtype=np.float64)
    return np.asarray(sum(v[d].mean(axis=1) for d in draws) / len(draws))


def _bootstrap(ea: NDArray[np.float64], er: NDArray[np.float64], idx: NDArray[np.intp],
               n_fam: int, resamples: int, seed: int
               ) -> tuple[NDArray[np.float64], NDArray[np.float64],
                          list[tuple[NDArray[np.float64], NDArray[np.float64]]]]:
    """Stratified resamples: H ``(R,)``, M + 1 ``(R,)`` and, per family, (mean log-ratio,
    episode-mean ratio) ``(R,)`` each."""
    lr = log_ratio(ea, er)
    h = np.zeros(resamples)
    sa = np.zeros(resamples)
    sr = np.zeros(resamples)
    fams = []
    for draw in family_draws(idx, n_fam, resamples, seed):
        fl = lr[draw].mean(axis=1)
        fa, fr = ea[draw].sum(axis=1), er[draw].sum(axis=1)
        h += fl
        sa += fa
        sr += fr
        fams.append((fl, fa / np.maximum(fr, ERROR_FLOOR)))
    return h / n_fam, sa / np.maximum(sr, ERROR_FLOOR), fams


def _ratio(a: float, r: float) -> float:
    return float(a / max(r, ERROR_FLOOR))


def _change(values: NDArray[np.float64], point: float, log: bool) -> Change:
    lo, hi = (float(x) for x in np.percentile(values, [2.5, 97.5]))
    if log:
        return Change(math.expm1(point), math.expm1(lo), math.expm1(hi), point)
    return Change(point - 1.0, lo - 1.0, hi - 1.0)


def summarize(agent: str, rows: Sequence[Mapping[str, Any]],
              reference: Sequence[Mapping[str, Any]], resamples: int = BOOTSTRAP_RESAMPLES,
              seed: int = BOOTSTRAP_SEED) -> HeadlineSummary:
    """The :class:`HeadlineSummary` of ``rows`` (one agent, or one pooled agent's seeds)
    against the reference drive's rows on the same episodes."""
    ea, er, fam = pair_rows(rows, reference)
    if ea.size == 0:
        raise ValueError(f"agent {agent!r} has no episodes")
    names, idx = family_index(fam)
    boot_h, boot_m, boot_f = _bootstrap(ea, er, idx, len(names), resamples, seed)
    h = float(macro_log_ratio(ea, er, fam))
    per_family = []
    for f, name in enumerate(names):
        sel = idx == f
        fl = float(log_ratio(ea[sel], er[sel]).mean())
        per_family.append(FamilyChange(
            name, int(sel.sum()), float(ea[sel].mean()), float(er[sel].mean()),
            _change(boot_f[f][0], fl, log=True),
            _change(boot_f[f][1], _ratio(ea[sel].sum(), er[sel].sum()), log=False)))
    return HeadlineSummary(agent, int(ea.size), len(names), _change(boot_h, h, log=True),
                           _change(boot_m, _ratio(ea.sum(), er.sum()), log=False),
                           float(ea.mean()), float(er.mean()), tuple(per_family))
