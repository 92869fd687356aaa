"""The washout's identity check (docs/physics.md §4.7,
:mod:`washout_gym.train.diagnostics.identity`): unlimited cab, pass-through parameters, so the
simulator should reproduce the aircraft's perceived cues. The exact translational scheme does, to a
few hundredths of a threshold on physically consistent scenarios; the seed's small-angle scheme does
not under sustained rotation."""

from __future__ import annotations

import pytest

from washout_gym.train.diagnostics.identity import identity_check

CONSISTENT = ("steps-surge-s1", "sines-sway-s0", "omct-heave-k+0", "omct-pitch-k+3",
              "transport_turn-s3", "light_aircraft-turn-s1", "transport_engine_failure-s0")
"""Physically consistent scenarios: translational synthetic signals, a high-frequency pitch
sinusoid (a small attitude), JSBSim manoeuvres."""


@pytest.fixture(scope="module")
def exact() -> dict[str, float]:
    return {r.scenario: r.perceived_error_rms for r in identity_check("exact", CONSISTENT)}


def test_exact_scheme_reproduces_the_aircraft_cues(exact: dict[str, float]) -> None:
    # threshold-normalised: 0.1 is a tenth of a just-noticeable error, against ~0.5-2 for the
    # reference drive on these scenarios
    assert max(exact.values()) < 0.1, exact


def test_seed_scheme_turns_sustained_rotation_into_false_cues(exact: dict[str, float]) -> None:
    seed = {r.scenario: r.perceived_error_rms
            for r in identity_check("seed", ("transport_turn-s3", "light_aircraft-turn-s1"))}
    for name, err in seed.items():
        assert err > 0.5 and err > 10 * exact[name], (name, err, exact[name])


def test_channel_isolated_rotation_leaves_a_residual_under_the_exact_scheme() -> None:
    """A sustained rate step with the specific force held at (0, 0, -g) is not a motion any
    body can have (gravity would turn with it); the unlimited cab fakes it by translating
    kilometres, and what remains is the high-pass's leak over that sustained motion."""
    (r,) = identity_check("exact", ("steps-pitch-s1",))
    assert 0.05 < r.perceived_error_rms < 0.5 and r.max_travel_m > 100.0
