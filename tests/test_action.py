"""The action (envs/action.py): the map from [-1, 1] to washout parameters, its validation and
the changed-member detection the compiled step relies on."""

from __future__ import annotations

import numpy as np
import pytest

from washout_gym.envs.action import ActionMap, ActionParameter
from washout_gym.envs.config import PARAM_INDEX, load_env_config
from washout_gym.envs.util.errors import ActionError

CFG = load_env_config()
AM = ActionMap(CFG.action, CFG.reference)


def test_zero_is_the_reference_and_the_ends_are_the_range() -> None:
    ref = CFG.reference_vector()
    np.testing.assert_array_equal(AM.to_params(np.zeros((1, AM.size)))[0], ref)
    lo, hi = AM.to_params(-np.ones((1, AM.size)))[0], AM.to_params(np.ones((1, AM.size)))[0]
    for p in CFG.action:
        i = PARAM_INDEX[p.name]
        assert lo[i] == pytest.approx(p.low, rel=1e-12)
        assert hi[i] == pytest.approx(p.high, rel=1e-12)


def test_log_parameters_map_geometrically() -> None:
    p = ActionParameter("omega_x", 0.1, 5.0, True, 1.0)
    v = p.to_value(np.array([-1.0, -0.5, 0.0, 0.5, 1.0]))
    np.testing.assert_allclose(v, [0.1, np.sqrt(0.1), 1.0, np.sqrt(5.0), 5.0], rtol=1e-12)
    np.testing.assert_allclose(p.to_action(v), [-1.0, -0.5, 0.0, 0.5, 1.0], atol=1e-12)


def test_validate_maps_only_changed_members_bit_identical_to_to_params() -> None:
    rng = np.random.default_rng(0)
    a = rng.uniform(-1.2, 1.2, (6, AM.size)).astype(np.float32)
    in_force = np.array(np.clip(a, -1, 1), dtype=np.float64)
    a[[1, 4]] = rng.uniform(-1, 1, (2, AM.size)).astype(np.float32)   # members 1, 4 change
    v = AM.validate(a, 6, in_force)
    assert v.changed.tolist() == [False, True, False, False, True, False]
    np.testing.assert_array_equal(v.clipped, ((a < -1) | (a > 1)).sum(axis=1))
    np.testing.assert_array_equal(v.action, np.clip(a.astype(np.float64), -1, 1))
    want = AM.to_params(v.action)
    lin = ~AM.record["log"][0, :AM.size].astype(bool)
    logs = ~lin
    for b in (1, 4):      # the compiled linear part and numpy's exp give to_params bit for bit
        np.testing.assert_array_equal(v.lin[b, lin], want[b, AM.param_index[lin]])
        np.testing.assert_array_equal(v.pre[b], want[b, AM.param_index[logs]])


@pytest.mark.parametrize("bad, words", [
    (np.full(15, np.nan, np.float32), "non-finite"),
    (np.zeros(14, np.float32), "shape"),
    (np.array(["a"] * 15), "real numbers"),
    (None, "array of 15 floats"),
])
def test_bad_actions_raise_action_error(bad: object, words: str) -> None:
    with pytest.raises(ActionError, match=words):
        AM.validate(bad if bad is None else np.asarray(bad)[None], 1)


def test_integer_and_float64_actions_are_accepted() -> None:
    v = AM.validate(np.zeros((2, AM.size), dtype=np.int64), 2)
    assert v.action.dtype == np.float64 and not v.action.any()
    v = AM.validate(np.full((2, AM.size), 0.25), 2)
    np.testing.assert_array_equal(v.action, 0.25)
