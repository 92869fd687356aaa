"""The headline metric: known values, the stratified bootstrap, pooling and headroom."""

from __future__ import annotations

import math

import numpy as np
import pytest

from washout_gym.train.common.headline import (
    ERROR_FLOOR,
    macro_log_ratio,
    pair_rows,
    pooled_name,
    summarize,
)


def _rows(agent: str, errs: dict[str, tuple[str, float]], seed: int = 0) -> list[dict]:
    return [{"agent": agent, "scenario": s, "seed": seed, "family": f, "perceived_error_rms": e}
            for s, (f, e) in errs.items()]


REF = {"a1": ("A", 1.0), "a2": ("A", 2.0), "a3": ("A", 4.0), "b1": ("B", 1.0)}


def test_macro_average_weighs_families_not_episodes() -> None:
    # family A halves every error (log 0.5), family B (one episode) doubles it
    ag = {k: (f, e * (0.5 if f == "A" else 2.0)) for k, (f, e) in REF.items()}
    s = summarize("x", _rows("x", ag), _rows("reference", REF))
    assert s.headline.log == pytest.approx(0.0, abs=1e-15)  # (log .5 + log 2) / 2
    assert s.headline.value == pytest.approx(0.0, abs=1e-15)
    # the episode mean is dominated by the large errors of family A
    assert s.episode_mean.value == pytest.approx((3.5 + 2.0) / 8.0 - 1.0)
    fams = {f.family: f for f in s.per_family}
    assert fams["A"].headline.value == pytest.approx(-0.5)
    assert fams["B"].headline.value == pytest.approx(1.0)
    assert fams["B"].headline.low == fams["B"].headline.high == pytest.approx(1.0)
    err = np.array([[0.5, 1.0, 2.0, 2.0], [1.0, 2.0, 4.0, 1.0]])
    ref = np.array([1.0, 2.0, 4.0, 1.0])
    np.testing.assert_allclose(macro_log_ratio(err, ref, ["A", "A", "A", "B"]),
                               [0.5 * (math.log(0.5) + math.log(2.0)), 0.0], atol=1e-15)


def test_bootstrap_interval_is_seeded_and_brackets_the_point() -> None:
    rng = np.random.default_rng(0)
    ref = {f"s{i}": ("A" if i < 20 else "B", float(rng.uniform(0.5, 2.0))) for i in range(30)}
    ag = {k: (f, e * float(np.exp(rng.normal(-0.2, 0.1)))) for k, (f, e) in ref.items()}
    a = summarize("x", _rows("x", ag), _rows("reference", ref))
    b = summarize("x", _rows("x", ag), _rows("reference", ref))
    assert a == b
    for c in (a.headline, a.episode_mean):
        assert c.low < c.value < c.high < 0.0
    assert a.headline.value == pytest.approx(math.expm1(a.headline.log))
    narrower = summarize("x", _rows("x", ag), _rows("reference", ref), resamples=50, seed=1)
    assert narrower.headline.value == a.headline.value  # the point does not depend on it


def test_pairing_and_pooling() -> None:
    assert pooled_name("ppo_s3") == "ppo" and pooled_name("ppo") == "ppo"
    assert pooled_name("tuned_bank_s10") == "tuned_bank"
    pooled = _rows("ppo_s0", REF) + _rows("ppo_s1", REF)
    s = summarize("ppo", pooled, _rows("reference", REF))
    assert s.episodes == 8 and s.headline.value == 0.0
    with pytest.raises(ValueError, match="no episode on scenario 'a1' with reset seed 1"):
        pair_rows(_rows("x", REF, seed=1), _rows("reference", REF))


def test_headroom_closed_and_zero_errors() -> None:
    ref = _rows("reference", REF)
    oracle = summarize("oracle", _rows("o", {k: (f, e / 4) for k, (f, e) in REF.items()}), ref)
    half = summarize("x", _rows("x", {k: (f, e / 2) for k, (f, e) in REF.items()}), ref)
    log_share, mean_share = half.headroom(oracle)
    assert log_share == pytest.approx(0.5)          # log 1/2 over log 1/4
    assert mean_share == pytest.approx(0.5 / 0.75)  # (1 - 1/2) / (1 - 1/4)
    assert math.isnan(half.headroom(None)[0])
    # an episode where nothing happens (both errors 0) counts as "no change"
    z = {"z": ("Z", 0.0)}
    s = summarize("x", _rows("x", z), _rows("reference", z))
    assert s.headline.value == 0.0 and ERROR_FLOOR > 0


def test_summary_values_are_python_floats() -> None:
    s = summarize("x", _rows("x", REF), _rows("reference", REF))
    for c in (s.headline, s.episode_mean):
        assert all(type(v) is float for v in (c.value, c.low, c.high))


def test_an_episode_row_is_typed_read_only_and_complete():
    import pytest

    from washout_gym.train.common.episode_row import REQUIRED_METRICS, EpisodeRow

    metrics = {k: 1.0 for k in REQUIRED_METRICS} | {"error_rms_fx": 0.5}
    row = EpisodeRow("tuned", "static", "steps-surge-s0", "steps", 3, metrics, False)
    assert row.perceived_error_rms == 1.0 and row.seed == 3 and row["error_rms_fx"] == 0.5
    assert list(row)[:5] == ["agent", "kind", "scenario", "family", "seed"]
    assert list(row)[-1] == "terminated" and len(row) == len(dict(row))
    assert dict(row) == {"agent": "tuned", "kind": "static", "scenario": "steps-surge-s0",
                         "family": "steps", "seed": 3, **metrics, "terminated": False}
    with pytest.raises(TypeError):
        row.metrics["perceived_error_rms"] = 0.0      # type: ignore[index]
    with pytest.raises(AttributeError):
        row.agent = "x"                               # type: ignore[misc]
    with pytest.raises(ValueError, match="missing"):
        EpisodeRow("a", "k", "s", "f", 0, {"perceived_error_rms": 1.0})
    with pytest.raises(ValueError, match="column names"):
        EpisodeRow("a", "k", "s", "f", 0, metrics | {"seed": 1.0})
    with pytest.raises(KeyError):
        row["nope"]
