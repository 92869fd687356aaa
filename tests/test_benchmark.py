"""The benchmark plumbing (no timing is asserted: speed is the benchmark's printed ratios):
busy processes that always end, the busy columns of ``benchmark env``, and the stage
profiler's prefixes, which must run the chain's own code."""

from __future__ import annotations

import argparse
import subprocess
import sys
from collections.abc import Callable

import numpy as np
import pytest

from washout_gym.envs.util.errors import InputError
from washout_gym.train.diagnostics import benchmark as bm


def test_busy_processes_run_and_always_end() -> None:
    with bm.BusyProcesses(2) as busy:
        procs = list(busy.procs)
        assert busy.alive() == 2
    assert all(p.poll() is not None for p in procs) and busy.procs == []
    with pytest.raises(RuntimeError, match="inside"):
        with bm.BusyProcesses(1) as busy:
            procs = list(busy.procs)
            raise RuntimeError("inside")
    assert all(p.poll() is not None for p in procs)
    with bm.BusyProcesses(0) as busy:
        assert busy.alive() == 0
    for bad in (-1, 1.5, True):
        with pytest.raises(ValueError, match="busy processes"):
            bm.BusyProcesses(bad)  # type: ignore[arg-type]


def test_a_busy_process_ends_when_its_parent_is_killed() -> None:
    code = ("import sys, time; from washout_gym.train.diagnostics.benchmark import BusyProcesses; "
            "b = BusyProcesses(1).__enter__(); print(b.procs[0].pid, flush=True); "
            "time.sleep(60)")
    parent = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    try:
        assert parent.stdout is not None
        child = int(parent.stdout.readline())
    finally:
        parent.kill()
        parent.wait()
    import os
    import time

    deadline = time.monotonic() + 10.0
    while time.monotonic() < deadline:
        try:
            os.kill(child, 0)
        except ProcessLookupError:
            return
        time.sleep(0.05)
    os.kill(child, 9)
    raise AssertionError("the busy process outlived its parent by 10 s")


def test_benchmark_env_adds_the_busy_figures_and_keeps_its_keys(capsys) -> None:
    from washout_gym.train.commands import benchmark as cmd_benchmark

    out = bm.bench_env([16], [1, 0], 0.01, 0, repeats=1, busy=1)
    s, rows = out["single"], out["vector"]
    assert {"washout_agent_steps_per_s", "cartpole_steps_per_s", "ratio", "ratio_of_best",
            "actions", "busy_washout_agent_steps_per_s", "busy_ratio"} <= set(s)
    assert [r["threads"] for r in rows] == [1, 0]
    for r in rows:
        assert {"num_envs", "threads", "washout_agent_steps_per_s",
                "cartpole_vector_steps_per_s", "ratio", "ratio_of_best", "per_member_us",
                "actions",
                "busy_washout_agent_steps_per_s", "busy_per_member_us",
                "busy_parallel_fraction", "vs_one_thread", "busy_vs_one_thread"} <= set(r)
        assert r["washout_agent_steps_per_s"] > 0 and r["busy_washout_agent_steps_per_s"] > 0
    assert rows[0]["vs_one_thread"] == 1.0           # one thread over itself
    # N = 16 is too small a batch for threads: the compiled call is not timed apart
    assert "compiled_share" not in rows[0]
    big = bm.bench_vector([64], [1, 2], 0.01, repeats=1)
    for r in big:
        assert 0.0 < r["compiled_share"] <= 1.0 and r["compiled_vs_one_thread"] > 0
    assert big[0]["compiled_vs_one_thread"] == 1.0
    assert out["busy"] == 1 and out["busy_cores_free"] > 0
    assert list(out["parallel_region_us"]) == ["0", "100", "1000", "5000"]
    assert all(v > 0 for v in out["parallel_region_us"].values())
    c = out["construction_s"]
    assert set(c) == {"num_envs", "cold", "warm"} and c["num_envs"] == 256
    assert c["cold"] > 0 and c["warm"] > 0
    cmd_benchmark._print_env(out)
    text = capsys.readouterr().out
    assert "building a vector env of 256 members: " in text and "again in the same" in text
    assert "an empty parallel region over all threads, after an idle gap of 0 / 100" in text
    assert "beside 1 busy process" in text and "default" in text and "vs 1 thread" in text
    cmd_benchmark._print_env({**out, "busy": 0, "vector": big})
    assert "N = 64, free cores: the compiled call alone vs 1 thread 1 thread 1.00x, 2 threads" \
        in capsys.readouterr().out
    p = argparse.ArgumentParser()
    cmd_benchmark.add_arguments(p)
    assert cmd_benchmark._threads(["1", "default", "all"])[:2] == [1, 0]
    with pytest.raises(InputError, match="default"):
        cmd_benchmark._threads(["some"])
    with pytest.raises(InputError, match="--threads takes whole numbers from 1 to"):
        cmd_benchmark._threads([str(bm.max_threads() + 1)])
    for bad, what in ((["--busy", "-1"], "--busy takes a whole number from 0 to"),
                      (["--busy", "100000"], "--busy takes a whole number from 0 to"),
                      (["--batches", "16", "-3"], "--batches takes a whole number from 1"),
                      (["--batches", "0"], "--batches"),
                      (["--seconds", "nan"], "--seconds takes a number of seconds > 0"),
                      (["--seconds", "inf"], "--seconds"), (["--seconds", "-1"], "--seconds"),
                      (["--seconds", "0"], "--seconds"), (["--repeats", "0"], "--repeats"),
                      (["--ppo-steps", "-5"], "--ppo-steps"),
                      (["--ppo-envs", "0"], "--ppo-envs")):
        for what_cmd in ("env", "core", "stages", "routes"):
            with pytest.raises(InputError, match=what):
                cmd_benchmark.run(p.parse_args([what_cmd, *bad]))


def test_the_peer_ratio_holds_while_the_machine_changes_speed() -> None:
    """``interleaved_rates`` sizes each run's slice from its rate and divides its items by its
    time; a machine whose speed changes from round to round (each round here 1x, 3x, 1x, 2x
    ... slower) leaves the ratio of two runs exactly their cost ratio, where the best of
    separate measurements pairs a fast round of one with a slow round of the other."""
    t, calls, slow = [0.0], [], [1.0]

    def make(cost: float):
        def run(n: int) -> int:
            calls.append((cost, n))
            t[0] += n * cost * slow[0]
            if len(calls) % 2 == 0:                 # a round done: the machine changes speed
                slow[0] = (1.0, 3.0, 1.5, 2.0)[(len(calls) // 2) % 4]
            return n
        return run

    a, b = make(1e-3), make(2.5e-4)
    ra, rb = bm.interleaved_rates([a, b], [1000.0, 4000.0], 0.05, slices=8, clock=lambda: t[0])
    assert {n for c, n in calls if c == 1e-3} == {50}
    assert {n for c, n in calls if c == 2.5e-4} == {200}
    assert ra / rb == pytest.approx(0.25, rel=1e-12)
    assert ra < 1000.0 and rb < 4000.0              # the slow rounds count in both


def test_stage_prefixes_run_the_chain_itself() -> None:
    """The profiler's full sim-step prefix (without the cue features) is the core's own sim
    step with its sums; the profile has every stage and part."""
    from washout_gym.envs.physics.kernels import advance_members
    from washout_gym.envs.physics.metrics import new_sums
    from washout_gym.envs.vector_env import WashoutTuningVectorEnv
    from washout_gym.train.diagnostics.stage_profile import (
        STAGES,
        as_run_members,
        format_stages,
        prefix_members,
        profile_stages,
    )

    venv = WashoutTuningVectorEnv(num_envs=3, sim={"threads": 1})
    venv.reset(seed=1)
    rng = np.random.default_rng(0)
    for _ in range(4):
        venv.step(rng.uniform(-1, 1, (3, 15)).astype(np.float32))
    b, core = venv.batch, venv.batch.core
    n = 25
    cs, es = core.state.copy(), b.state.copy()
    es["k"] = 0
    es["interval"] = new_sums(3)
    prefix_members(core.model, core.model, cs, b.model, es, b.bank.data, n,
                   STAGES.index("sums") + 1)
    ref, acc = core.state.copy(), new_sums(3)
    advance_members(core.model, ref, b.bank.data, es["start"].copy(),
                    np.full(3, n, dtype=np.int64), acc, np.zeros((0, 0, 1)), 0)
    for field in ("step",):
        np.testing.assert_allclose(cs[field], ref[field], rtol=1e-12, atol=0.0)
    np.testing.assert_allclose(cs["base"]["pose"], ref["base"]["pose"], rtol=1e-12, atol=0.0)
    np.testing.assert_allclose(es["interval"]["sums"], acc["sums"], rtol=1e-12, atol=0.0)
    # the loop timed as "as the env runs" is the same chain with the same sums
    run_cs, run_es = core.state.copy(), b.state.copy()
    run_es["k"] = 0
    run_es["interval"] = new_sums(3)
    as_run_members(core.model, run_cs, run_es, b.bank.data, b.shadow, n,
                   np.zeros((0, 0, 1)))
    assert run_cs["step"].tobytes() == cs["step"].tobytes()
    assert run_cs["base"]["pose"].tobytes() == cs["base"]["pose"].tobytes()
    assert run_es["interval"]["sums"].tobytes() == es["interval"]["sums"].tobytes()
    assert (run_es["k"] == n).all()
    # pending autoresets: after a member's last step, until the next step resets it
    short = WashoutTuningVectorEnv(num_envs=2, sim={"threads": 1}, max_episode_steps=2)
    short.reset(seed=0)
    flags = []
    for _ in range(3):
        short.step(np.zeros((2, 15), dtype=np.float32))
        flags.append(short.resets_pending().tolist())
    assert flags == [[False, False], [True, True], [False, False]]
    p = profile_stages(8, agent_steps=2, repeats=1)
    assert list(p["sim_step_ns"]) == list(STAGES) and p["sim_step_as_run_ns"] > 0
    assert list(p["agent_step_ns"]) == ["sim_steps", "compiled_rest", "action_check", "python"]
    assert p["agent_step_total_ns"] > 0
    text = format_stages(p)
    assert all(s in text for s in STAGES)


def test_instruction_counts_grow_with_the_work_and_reach_the_stage_profile() -> None:
    """The thread's hardware counters (where the kernel grants them): ten times the loop,
    about ten times the instructions; the stage profile then has the per-stage counts."""
    from washout_gym.train.diagnostics.counters import open_counters
    from washout_gym.train.diagnostics.stage_profile import STAGES, format_stages, profile_stages

    c = open_counters()
    if c is None:
        pytest.skip("the kernel grants no hardware counters here")
    with c:
        counts = []
        for n in (100_000, 1_000_000):
            c.reset()
            sum(range(n))
            got = c.read()
            if got is None:
                pytest.skip("the machine's counters were time-shared with other users")
            counts.append(got["instructions"])
    assert 8.0 < counts[1] / counts[0] < 12.0
    p = profile_stages(8, agent_steps=2, repeats=2)
    assert list(p["sim_step_instructions"]) == list(STAGES)
    assert p["agent_step_total_instructions"] > p["sim_step_total_instructions"] > 0
    assert "instructions" in format_stages(p)


def test_the_population_scorer_is_benchmarked_on_the_search_env(capsys) -> None:
    """``benchmark env --population K S``: the policy search's scorer on K x S members, its
    episodes' steps counted (the restarted members' are not), beside CartPoleVectorEnv."""
    from washout_gym.train.commands import benchmark as cmd_benchmark

    q = bm.bench_population(2, 3, 0.01, repeats=1)
    assert (q["population"], q["scenarios"], q["members"]) == (2, 3, 6)
    assert q["sim_steps_per_agent_step"] == 50          # configs/tune/policy.yaml's 0.5 s
    assert q["member_sim_steps_per_s"] == pytest.approx(50 * q["member_agent_steps_per_s"])
    assert q["ratio_of_best"] == pytest.approx(q["member_agent_steps_per_s"]
                                               / q["cartpole_vector_steps_per_s"])
    assert np.isfinite(q["ratio"]) and q["ratio"] > 0.0     # from the interleaved slices
    cmd_benchmark._print_env({**bm.bench_env([16], [1], 0.01, 0, repeats=1), "population": q})
    out = capsys.readouterr().out
    assert "population scorer (2 policies x 3 scenarios = 6 members" in out
    assert f"ratio {q['ratio']:.4f} (interleaved; of the best rates " in out
    p = argparse.ArgumentParser()
    cmd_benchmark.add_arguments(p)
    with pytest.raises(InputError, match="--population"):
        cmd_benchmark.run(p.parse_args(["env", "--population", "3", "0"]))
    with pytest.raises(InputError, match="K x S <="):
        cmd_benchmark.run(p.parse_args(["env", "--population", "1000", "1000"]))
    with pytest.raises(ValueError, match="population and scenarios"):
        bm.bench_population(0, 3, 0.01)


def test_interleaved_slices_take_turns_and_sum_each_side() -> None:
    """The slices take turns (reversed every other round) and each side's items and time are
    summed over its own slices (a fake clock)."""
    now = [0.0]
    seen: list[str] = []

    def run(name: str, per_item: float) -> Callable[[int], int]:
        def go(n: int) -> int:
            seen.append(name)
            now[0] += n * per_item
            return n
        return go

    items, spent = bm.interleaved([run("a", 1e-4), run("b", 2e-4)], [20, 10], 4,
                                  clock=lambda: now[0])
    assert seen == ["a", "b", "b", "a", "a", "b", "b", "a"]
    assert items == [80, 40]
    assert spent == pytest.approx([8e-3, 8e-3])       # b's items cost twice a's


@pytest.mark.filterwarnings("ignore:You have specified a mini-batch size")  # 2 members' rollout
def test_the_ppo_row_times_the_env_step_in_ppos_loop_and_back_to_back(capsys) -> None:
    """``benchmark env``'s PPO row: the env share of a short SB3 PPO run, and one env step's
    cost in PPO's loop beside the same env stepped back to back with PPO's last actions."""
    from washout_gym.train.commands import benchmark as cmd_benchmark

    p = bm.ppo_env_share(256, "pkg:train/ppo.yaml", n_envs=2, replay_calls=5)
    assert p["n_envs"] == 2 and p["env_steps"] == 128          # 256 timesteps / 2 members
    assert 0.0 < p["env_s"] < p["wall_s"] and p["env_share"] == pytest.approx(
        p["env_s"] / p["wall_s"])
    assert p["env_step_us"] > 0 and p["env_step_back_to_back_us"] > 0
    if "env_step_instructions" in p:      # the hardware counters were granted
        # the same work: the replayed actions are PPO's own, through the same step
        assert 0.5 < p["env_step_back_to_back_instructions"] / p["env_step_instructions"] < 2
        assert p["env_step_ipc"] > 0 and p["env_step_back_to_back_ipc"] > 0
    cmd_benchmark._print_env({**bm.bench_env([4], [1], 0.01, 0, repeats=1), "ppo": p})
    text = capsys.readouterr().out
    assert "env share" in text and "us back to back with PPO's last actions" in text


def test_routes_probe_a_lane_layout_bit_for_bit_and_the_threads(capsys) -> None:
    """``benchmark routes``: the lane layout of the washout's filter channels gives the
    per-member states bit for bit (the probe raises otherwise), both costed; the thread
    probes report a ratio per kind of work; the command prints them."""
    from washout_gym.train.commands import benchmark as cmd_benchmark
    from washout_gym.train.diagnostics import routes

    lf = routes.lanes_filters(num_envs=13, steps=3, repeats=2)
    assert lf["num_envs"] == 16 and lf["lane_width"] == routes.LANES    # whole groups
    assert lf["members"]["ns"] > 0 and lf["lanes"]["ns"] > 0
    L = routes.LANES
    g = routes._grouped(np.arange(2 * L * 6.0).reshape(2 * L, 2, 3))
    # member L + 3's channel 2 of row 0 at [group 1, row 0, 2 * L + 3]
    assert g.shape == (2, 2, 3 * L) and g[1, 0, 2 * L + 3] == (L + 3) * 6 + 2
    assert routes._ungrouped(g).tobytes() == np.arange(2 * L * 6.0).tobytes()
    le = routes.lanes_envelope(num_envs=9, steps=4, repeats=2)
    assert le["num_envs"] == 16 and le["members"]["ns"] > 0 and le["lanes"]["ns"] > 0
    tp = routes.thread_probes(seconds=0.005, repeats=1)
    assert set(tp) == {"threads", "dependent_sin", "independent_multiply_add", "stream"}
    assert all(v > 0 for v in tp.values())
    p = argparse.ArgumentParser()
    cmd_benchmark.add_arguments(p)
    text = routes.format_routes({"lanes_filters": lf, "lanes_envelope": le,
                                 "thread_probes": tp})
    assert text.count("bit for bit the same in both layouts") == 2
    assert text.count("lanes vs members") == 2
    assert "read-modify-write stream" in text


def test_routes_probe_a_prefetch_and_sincos_bit_for_bit(capsys) -> None:
    """``benchmark routes``: the agent step with the next member's records prefetched gives
    every state, observation and info bit of the plain one (the probe compares them and
    raises otherwise; here also checked to raise when they do differ), both costed; sincos
    is compared with sin and cos; the command prints both."""
    from washout_gym.train.diagnostics import routes

    pf = routes.prefetch_probe(num_envs=20, agent_steps=1, repeats=2)
    assert pf["record_bytes"] > 1000
    assert pf["plain"]["ns"] > 0 and pf["prefetched"]["ns"] > 0
    sc = routes.sincos_probe(n=1000, repeats=1)
    # whether the C library's sincos agrees with its sin and cos is what the probe measures
    # (glibc's does here), not a property of this code: only its type is asserted
    assert isinstance(sc["identical"], bool) and sc["angles"] == 1000
    assert sc["sin_and_cos"]["ns"] > 0 and sc["sincos"]["ns"] > 0
    lf = routes.lanes_filters(num_envs=8, steps=1, repeats=1)
    tp = routes.thread_probes(seconds=0.005, repeats=1)
    text = routes.format_routes({"lanes_filters": lf, "prefetch": pf, "sincos": sc,
                                 "thread_probes": tp})
    assert "prefetching the next member's records" in text
    assert f"bit for bit the same: {'yes' if sc['identical'] else 'NO'}" in text
    row = pf["plain"]                   # the fewest cycles never above their median
    assert "cycles" not in row or row["cycles_median"] >= row["cycles"]
    a = np.zeros(3, dtype=[("x", np.float64), ("f", np.bool_)])
    b = a.copy()
    assert routes._leaves(a) == routes._leaves(b)
    b["f"][1] = True
    assert routes._leaves(a) != routes._leaves(b)      # a leaf differs: seen


def test_the_prefetch_probe_raises_where_the_two_steps_differ(monkeypatch) -> None:
    """The probe's bit-for-bit check can fail: a prefetched step made to differ (one info
    value changed) is refused."""
    from washout_gym.train.diagnostics import routes

    plain = routes._agent_steps

    def differing(*args: object) -> None:
        plain(*args)
        if args[-1]:                   # the prefetched run
            args[13][0, 0] += 1.0      # info

    monkeypatch.setattr(routes, "_agent_steps", differing)
    with pytest.raises(AssertionError, match="differs from the plain one"):
        routes.prefetch_probe(num_envs=4, agent_steps=1, repeats=1)
