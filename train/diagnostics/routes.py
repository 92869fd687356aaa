"""Probes of the routes to a faster compiled step (``washout-gym benchmark routes``): what a
rewrite into lanes across members would gain on the chain's commonest kernel, and what two
threads give on this machine for kinds of work other than the compute probe of
``benchmark env``.

- **Lanes** (:func:`lanes_filters`): the washout's ten second-order filter channels
  (:func:`~washout_gym.envs.physics.filters.filter2_step` itself, called per value in both
  layouts) for ``num_envs`` members over ``steps`` sim steps, as the env runs them (one member at
  a time, its sim steps inner, its coefficients and states in its own rows), against groups of
  :data:`LANES` members laid out lane by lane (structure of arrays within a group, the group's
  sim steps inner, the channels and lanes as one innermost run of values for the compiler to
  vectorise). Both give the same states and outputs bit for bit (checked on every call); the
  costs are per member and sim step, the best of ``repeats`` interleaved runs (thread CPU
  time, :func:`~.stage_profile.best_of`), with the thread's instructions and cycles where the
  hardware counters are granted (:mod:`.counters`).
- **Lanes on branchy code** (:func:`lanes_envelope`): the SPMS emulation's parabolic
  envelope, acceleration limit and servo of the six axes (the env's own limit functions), the
  same comparison.
- **Prefetch** (:func:`prefetch_probe`): the vector env's compiled agent step over
  ``num_envs`` members on one thread, as the env runs it, against the same step asking the
  CPU (``prefetcht0``, a hint that changes no value) for every cache line of the next
  member's two records (:data:`~washout_gym.envs.physics.kernels.CORE`,
  :data:`~washout_gym.envs.episodes.EPISODE`: 7.5 kB a member, 1.9 MB at 256 members, above
  one core's 1 MB L2 here) before it computes the current one; from the same copied state,
  interleaved, the results compared bit for bit.
- **sincos** (:func:`sincos_probe`): the C library's ``sincos`` against its ``sin`` and
  ``cos`` (the pose's three angles take both every sim step): whether they agree bit for bit
  and what each costs per angle.
- **Thread probes** (:func:`thread_probes`): one thread against all threads on a chain of
  dependent ``sin`` calls (``benchmark env``'s probe, :func:`~.benchmark.cores_free`: latency
  bound), on eight independent
  multiply-add chains (throughput bound), and on a read-modify-write stream of
  :data:`STREAM_BYTES` per thread (the shared caches), interleaved.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numba
import numpy as np
from llvmlite import ir  # type: ignore[import-untyped]
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

from washout_gym.envs.episodes import _agent_step_1
from washout_gym.envs.physics.filters import filter2_step
from washout_gym.envs.physics.jit import kernel
from washout_gym.envs.physics.limiter import acceleration_limit_1, parabolic_limit_1
from washout_gym.train.diagnostics.benchmark import cores_free
from washout_gym.train.diagnostics.counters import open_counters
from washout_gym.train.diagnostics.stage_profile import best_of

LANES = 8
"""Members per group in the lane layout (8 float64 fill one AVX-512 register, two AVX2 ones)."""

STREAM_BYTES = 4 * 2**20
"""The stream probe's bytes per thread: above one core's L2, within the shared L3 here."""


@kernel()
def _members(coef: np.ndarray, xu: np.ndarray, u: np.ndarray,
             y: np.ndarray) -> None:  # pragma: no cover - compiled
    """Coef (B, 9, C), xu (B, 3, C), u (B, T, C), y (B, C): one member at a time."""
    for b in range(coef.shape[0]):
        c, x = coef[b], xu[b]
        for t in range(u.shape[1]):
            for ch in range(coef.shape[2]):
                y[b, ch] = filter2_step(c, x, ch, u[b, t, ch])


@kernel()
def _lanes(coef: np.ndarray, xu: np.ndarray, u: np.ndarray,
           y: np.ndarray) -> None:  # pragma: no cover - compiled
    """Coef (G, 9, C * LANES), xu (G, 3, C * LANES), u (G, T, C * LANES), y (G, C * LANES):
    a group at a time, its channels and lanes as one innermost run of values, each a
    "channel" of :func:`filter2_step` (with one loop of only ``LANES`` values per channel
    instead, the compiler vectorised a part of the work)."""
    for g in range(coef.shape[0]):
        c, x, ug, yg = coef[g], xu[g], u[g], y[g]
        for t in range(ug.shape[0]):
            for j in range(c.shape[1]):
                yg[j] = filter2_step(c, x, j, ug[t, j])


@kernel()
def _envelope(x: np.ndarray, cmd: np.ndarray, vel: np.ndarray, v_des: np.ndarray,
              p_neg: np.ndarray, p_pos: np.ndarray, v_l: np.ndarray, a_l: np.ndarray,
              dt: float, alpha: float) -> None:  # pragma: no cover - compiled
    """The envelope, acceleration limit and servo of every axis of every member (as
    :func:`~washout_gym.envs.physics.motion_base._limit_axes`, the env's own limit
    functions), the pose following the servo: x, cmd, vel, p_neg, p_pos, v_l, a_l (R, A) and
    v_des (R, T, A), rows at a time and their T sim steps inner; R rows of A values (a member
    and its 6 axes, or a group and its 6 x LANES)."""
    for r in range(x.shape[0]):
        for t in range(v_des.shape[1]):
            for a in range(x.shape[1]):
                vp = parabolic_limit_1(x[r, a], v_des[r, t, a], p_neg[r, a], p_pos[r, a],
                                       v_l[r, a], a_l[r, a])
                va = acceleration_limit_1(vp, cmd[r, a], a_l[r, a], dt)
                cmd[r, a] = va
                vs = vel[r, a] + alpha * (va - vel[r, a])
                vel[r, a] = vs
                x[r, a] = x[r, a] + vs * dt


def _grouped(a: np.ndarray) -> np.ndarray:
    """(B, ..., C) -> (B / LANES, ..., C * LANES), C-contiguous: member ``g * LANES + l``'s
    value of channel ``ch`` at ``[g, ..., ch * LANES + l]``."""
    g = a.reshape(a.shape[0] // LANES, LANES, *a.shape[1:])
    m = np.ascontiguousarray(np.moveaxis(g, 1, -1))
    return m.reshape(*m.shape[:-2], m.shape[-2] * LANES)


def _ungrouped(a: np.ndarray) -> np.ndarray:
    """The inverse of :func:`_grouped`."""
    m = np.moveaxis(a.reshape(*a.shape[:-1], a.shape[-1] // LANES, LANES), -1, 1)
    return np.ascontiguousarray(m.reshape(m.shape[0] * LANES, *m.shape[2:]))


def _best(runs: dict[str, Callable[[], None]], repeats: int) -> dict[str, dict[str, float]]:
    """:func:`~.stage_profile.best_of` of ``runs`` (nothing to set up): per run the shortest
    thread CPU time [s] and, where counted, the fewest instructions and cycles."""
    def call(fn: Callable[[], None]) -> Callable[[Any], None]:
        return lambda _: fn()

    counters = open_counters()
    try:
        times, counts = best_of([(_nothing, call(fn)) for fn in runs.values()], repeats,
                                counters)
    finally:
        if counters is not None:
            counters.close()
    return {k: {"seconds": t, **c} for k, t, c in zip(runs, times, counts)}


def _nothing() -> None:
    return None


def _costs(best: dict[str, dict[str, float]], per: int) -> dict[str, dict[str, float]]:
    """:func:`_best`'s figures per member and sim step (``per`` of them in a run): ``ns`` and,
    where counted, ``instructions``, ``cycles``."""
    return {k: {"ns": 1e9 * row["seconds"] / per,
                **{ev: row[ev] / per for ev in ("instructions", "cycles") if ev in row}}
            for k, row in best.items()}


def lanes_filters(num_envs: int = 256, steps: int = 10, channels: int = 10,
                  repeats: int = 200, seed: int = 0) -> dict[str, Any]:
    """The lane probe of the module docstring: ``{"members": {...}, "lanes": {...}}``, each
    ``ns`` (and, where counted, ``instructions``, ``cycles``) per member and sim step, with
    ``num_envs`` (rounded up to whole groups), ``steps``, ``channels``, ``lane_width``. Raises
    AssertionError if the two layouts ever differ in a bit."""
    B = -(-max(1, num_envs) // LANES) * LANES
    rng = np.random.default_rng(seed)
    coef = 0.5 * rng.uniform(-1.0, 1.0, (B, 9, channels))
    xu0 = rng.normal(size=(B, 3, channels))
    u = rng.normal(size=(B, steps, channels))
    xm, ym = xu0.copy(), np.zeros((B, channels))
    coef_g, u_g, xg0 = _grouped(coef), _grouped(u), _grouped(xu0)
    xg, yg = xg0.copy(), np.zeros((B // LANES, channels * LANES))

    def members() -> None:
        xm[:] = xu0
        _members(coef, xm, u, ym)

    def lanes() -> None:
        xg[:] = xg0
        _lanes(coef_g, xg, u_g, yg)

    members()
    lanes()
    if _ungrouped(xg).tobytes() != xm.tobytes() or _ungrouped(yg).tobytes() != ym.tobytes():
        raise AssertionError("the lane layout's filter states differ from the per-member ones")
    return {"num_envs": B, "steps": steps, "channels": channels, "lane_width": LANES,
            **_costs(_best({"members": members, "lanes": lanes}, repeats), B * steps)}


def lanes_envelope(num_envs: int = 256, steps: int = 10, repeats: int = 200,
                   seed: int = 0) -> dict[str, Any]:
    """The lane probe on branchy code: the parabolic envelope (one side's square root per
    axis, by the sign of the command), the acceleration limit and the servo of the 6 axes
    (:func:`_envelope`), per member against groups of :data:`LANES` members, bit for bit
    (checked); as :func:`lanes_filters`. The commands change sign at random and a quarter of
    the poses start past a limit, so both sides and the clips are taken."""
    B = -(-max(1, num_envs) // LANES) * LANES
    rng = np.random.default_rng(seed)
    shape = (B, 6)
    lim = rng.uniform(0.2, 1.0, shape)
    x0 = rng.uniform(-1.25, 1.25, shape) * lim
    cmd0, vel0 = rng.normal(0.0, 0.3, shape), rng.normal(0.0, 0.3, shape)
    v_des = rng.normal(0.0, 0.6, (B, steps, 6))
    v_l, a_l = rng.uniform(0.3, 0.8, shape), rng.uniform(2.0, 6.0, shape)
    dt, alpha = 0.01, 0.3
    members = [a.copy() for a in (x0, cmd0, vel0)]
    grouped = [_grouped(a) for a in (x0, cmd0, vel0)]
    consts = (v_des, -lim, lim, v_l, a_l)
    consts_g = tuple(_grouped(a) for a in consts)

    def run_members() -> None:
        for a, a0 in zip(members, (x0, cmd0, vel0)):
            a[:] = a0
        _envelope(*members, *consts, dt, alpha)

    def run_lanes() -> None:
        for a, a0 in zip(grouped, (x0, cmd0, vel0)):
            a[:] = _grouped(a0)
        _envelope(*grouped, *consts_g, dt, alpha)

    run_members()
    run_lanes()
    for m, g in zip(members, grouped):
        if _ungrouped(g).tobytes() != m.tobytes():
            raise AssertionError("the lane layout's envelope differs from the per-member one")
    return {"num_envs": B, "steps": steps, "axes": 6, "lane_width": LANES,
            **_costs(_best({"members": run_members, "lanes": run_lanes}, repeats), B * steps)}


CACHE_LINE = 64
"""Bytes per cache line on the machines the package runs on: the prefetch probe's stride."""


def _prefetch_typer(typingctx: Any, arr: Any, offset: Any) -> Any:  # pragma: no cover
    """``_prefetch(arr, offset)``: LLVM's ``llvm.prefetch`` (read, high locality, data cache)
    of byte ``offset`` of ``arr``'s data: a hint, it reads nothing into the program and
    cannot fault."""
    if not isinstance(arr, types.Array) or not isinstance(offset, types.Integer):
        return None

    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        a = context.make_array(signature.args[0])(context, builder, args[0])
        i8p, i32 = ir.IntType(8).as_pointer(), ir.IntType(32)
        off = context.cast(builder, args[1], signature.args[1], types.intp)
        ptr = builder.gep(builder.bitcast(a.data, i8p), [off])
        # the name mangled by llvmlite for its pointer type (llvm.prefetch.p0 where pointers
        # are opaque, .p0i8 on the LLVM of older numba releases)
        fn = builder.module.declare_intrinsic(
            "llvm.prefetch", [i8p], ir.FunctionType(ir.VoidType(), [i8p, i32, i32, i32]))
        builder.call(fn, [ptr, ir.Constant(i32, 0), ir.Constant(i32, 3), ir.Constant(i32, 1)])
        return context.get_dummy_value()

    return types.void(arr, offset), codegen


_prefetch: Any = intrinsic(_prefetch_typer)


@kernel()
def _prefetch_record(arr: np.ndarray, i: int) -> None:  # pragma: no cover - compiled
    """Prefetch every cache line of record ``i`` of the 1-D record array ``arr`` (none out of
    range)."""
    if i < 0 or i >= arr.shape[0]:
        return
    start = i * arr.strides[0]
    for off in range(0, arr.itemsize, CACHE_LINE):
        _prefetch(arr, start + off)
    _prefetch(arr, start + arr.itemsize - 1)      # the last line (records are not aligned)


@kernel()
def _agent_steps(cm: np.ndarray, cs: np.ndarray, em: np.ndarray, es: np.ndarray,
                 bank: np.ndarray, shadow: np.ndarray, ftable: np.ndarray, fends: np.ndarray,
                 action: np.ndarray, changed: np.ndarray, lin: np.ndarray, pre: np.ndarray,
                 obs: np.ndarray, info: np.ndarray, trace: np.ndarray,
                 prefetch: bool) -> None:  # pragma: no cover - compiled
    """:func:`~washout_gym.envs.episodes.agent_step_members`' loop, with ``prefetch`` of the
    next member's records before each member."""
    for b in range(cs.shape[0]):
        if prefetch:
            _prefetch_record(cs, b + 1)
            _prefetch_record(es, b + 1)
        _agent_step_1(cm[0], cs[b], em[0], es[b], bank, shadow, ftable, fends, action[b],
                      changed[b], lin[b], pre[b], obs[b], info[b], trace, b)


def prefetch_probe(num_envs: int = 256, agent_steps: int = 2, repeats: int = 60,
                   seed: int = 0) -> dict[str, Any]:
    """The prefetch probe of the module docstring: ``{"plain": {...}, "prefetched": {...}}``,
    each ``ns`` (thread CPU time) and, where counted, ``instructions``, ``cycles`` per member
    and agent step, the fewest of ``repeats`` interleaved runs of ``agent_steps`` agent steps
    of random actions from the state after the profile's warm-up
    (:func:`~.stage_profile.profile_stages`'); ``cycles_median`` where counted (a busy spell
    of the machine, where memory waits grow, shows in the median rather than the fewest).
    Raises ``AssertionError`` if the two differ in any state, observation or info bit."""
    from washout_gym.envs.episodes import INFO_COLUMNS
    from washout_gym.envs.physics.kernels import TRACE_SIZE
    from washout_gym.envs.vector_env import WashoutTuningVectorEnv
    from washout_gym.train.diagnostics.stage_profile import WARMUP, _warm_up

    venv = WashoutTuningVectorEnv(num_envs=num_envs, sim={"threads": 1})
    venv.reset(seed=seed)
    batch, core = venv.batch, venv.batch.core
    d = int(np.prod(venv.single_action_space.shape or ()))
    pool = np.random.default_rng(seed).uniform(-1.0, 1.0, (64, num_envs, d)).astype(np.float32)
    taken, _ = _warm_up(venv, pool, WARMUP)
    valid = [batch.validate_actions(pool[(taken + j) % 64]) for j in range(agent_steps)]
    cs0, es0 = core.state.copy(), batch.state.copy()
    es0["horizon"] = np.iinfo(np.int64).max // 2        # no episode ends inside a run
    no_trace = np.zeros((0, 0, TRACE_SIZE))
    outs = {k: (np.empty((num_envs, batch.obs_dim), dtype=np.float32),
                np.empty((num_envs, len(INFO_COLUMNS)))) for k in ("plain", "prefetched")}

    def states() -> tuple[np.ndarray, np.ndarray]:
        return cs0.copy(), es0.copy()

    def run(kind: str) -> Callable[[tuple[np.ndarray, np.ndarray]], None]:
        obs, info = outs[kind]

        def go(st: tuple[np.ndarray, np.ndarray]) -> None:
            for v in valid:
                _agent_steps(core.model, st[0], batch.model, st[1], batch.bank.data,
                             batch.shadow, batch.feature_table, batch.feature_ends, v.action,
                             v.changed, v.lin, v.pre, obs, info, no_trace, kind == "prefetched")
        return go

    ends = []
    for kind in outs:
        st = states()
        run(kind)(st)
        ends.append([*_leaves(st[0]), *_leaves(st[1]), *(a.tobytes() for a in outs[kind])])
    if ends[0] != ends[1]:
        raise AssertionError("the prefetched agent step differs from the plain one")
    counters = open_counters()
    samples: list[list[dict[str, float]]] = []
    try:
        times, counts = best_of([(states, run(kind)) for kind in outs], repeats, counters,
                                samples)
    finally:
        if counters is not None:
            counters.close()
    per = num_envs * agent_steps
    out: dict[str, Any] = {"num_envs": num_envs, "agent_steps": agent_steps,
                           "repeats": repeats,
                           "record_bytes": int(cs0.dtype.itemsize + es0.dtype.itemsize)}
    for i, kind in enumerate(outs):
        row = {"ns": 1e9 * times[i] / per, **{ev: c / per for ev, c in counts[i].items()}}
        if samples[i]:
            row["cycles_median"] = float(np.median([c["cycles"] for c in samples[i]])) / per
        out[kind] = row
    return out


def _leaves(a: np.ndarray) -> list[bytes]:
    """The bytes of every leaf field of the record array ``a`` (without the padding between
    fields, which compiled code may leave as it finds it)."""
    if a.dtype.names is None:
        return [a.tobytes()]
    return [b for name in a.dtype.names for b in _leaves(a[name])]


def _sincos_typer(typingctx: Any, x: Any) -> Any:  # pragma: no cover - compiled
    """``_sincos(x) -> (sin x, cos x)``: the C library's ``sincos`` (one call for both)."""
    if not isinstance(x, types.Float):
        return None
    sig = types.UniTuple(types.float64, 2)(types.float64)

    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        d = ir.DoubleType()
        s, c = cgutils.alloca_once(builder, d), cgutils.alloca_once(builder, d)
        fn = cgutils.get_or_insert_function(
            builder.module, ir.FunctionType(ir.VoidType(), [d, d.as_pointer(), d.as_pointer()]),
            "sincos")
        builder.call(fn, [args[0], s, c])
        return context.make_tuple(builder, signature.return_type,
                                  [builder.load(s), builder.load(c)])

    return sig, codegen


_sincos: Any = intrinsic(_sincos_typer)


@kernel()
def _sin_cos(x: np.ndarray, s: np.ndarray, c: np.ndarray,
             one_call: bool) -> None:  # pragma: no cover - compiled
    for i in range(x.shape[0]):
        if one_call:
            s[i], c[i] = _sincos(x[i])
        else:
            s[i] = np.sin(x[i])
            c[i] = np.cos(x[i])


def sincos_probe(n: int = 300_000, repeats: int = 5, seed: int = 0) -> dict[str, Any]:
    """The sincos probe of the module docstring, on ``n`` angles (80 % uniform in +-0.6 rad,
    the cab's attitudes, 20 % in +-4 rad): ``identical`` (bit for bit, both outputs) and
    ``{"sin_and_cos": {...}, "sincos": {...}}``, each ``ns`` and, where counted,
    ``instructions``, ``cycles`` per angle (the fewest of ``repeats`` interleaved runs). Needs
    a C library that has ``sincos`` (glibc and musl do; macOS's does not)."""
    rng = np.random.default_rng(seed)
    m = int(0.8 * n)
    x = np.concatenate([rng.uniform(-0.6, 0.6, m), rng.uniform(-4.0, 4.0, n - m)])
    res = {k: (np.empty(n), np.empty(n)) for k in ("sin_and_cos", "sincos")}

    def run(kind: str) -> Callable[[], None]:
        return lambda: _sin_cos(x, *res[kind], kind == "sincos")

    runs = {k: run(k) for k in res}
    best = _costs(_best(runs, repeats), n)
    same = all(np.array_equal(a, b) for a, b in zip(res["sin_and_cos"], res["sincos"]))
    return {"angles": n, "identical": bool(same), **best}


@numba.njit(parallel=True, cache=True)
def _independent(x: np.ndarray, n: int) -> None:  # pragma: no cover - compiled
    for i in numba.prange(x.shape[0]):
        a0 = a1 = a2 = a3 = a4 = a5 = a6 = a7 = 0.0
        for j in range(n):
            t = j * 1e-9
            a0 = a0 * 0.999 + t
            a1 = a1 * 0.998 + t
            a2 = a2 * 0.997 + t
            a3 = a3 * 0.996 + t
            a4 = a4 * 0.995 + t
            a5 = a5 * 0.994 + t
            a6 = a6 * 0.993 + t
            a7 = a7 * 0.992 + t
        x[i] = a0 + a1 + a2 + a3 + a4 + a5 + a6 + a7


@numba.njit(parallel=True, cache=True)
def _stream(x: np.ndarray, buf: np.ndarray, n: int) -> None:  # pragma: no cover - compiled
    for i in numba.prange(x.shape[0]):
        acc = 0.0
        for _ in range(n):
            for k in range(buf.shape[1]):
                acc += buf[i, k] * 1.0000001
                buf[i, k] = acc * 1e-9
        x[i] = acc


def thread_probes(seconds: float = 0.25, repeats: int = 3) -> dict[str, float]:
    """The thread probes of the module docstring: ``{probe: rate on all threads / rate on
    one}`` for ``dependent_sin``, ``independent_multiply_add`` and ``stream`` (each thread
    doing one thread's work, so 2.0 is a perfect two-core speedup), with ``threads``; each
    call sized to about ``seconds`` on one thread, the best of ``repeats`` interleaved calls."""
    from washout_gym.envs.physics.jit import pool_size

    n_threads = pool_size()
    words = STREAM_BYTES // 8
    buf = np.random.default_rng(0).random((n_threads, words))
    probes: dict[str, Callable[[np.ndarray, int], None]] = {
        "independent_multiply_add": lambda x, n: _independent(x, n * 100_000),
        "stream": lambda x, n: _stream(x, buf, n)}
    out: dict[str, float] = {"threads": float(n_threads),
                             "dependent_sin": cores_free(n_threads, seconds)}
    for name, fn in probes.items():
        def timed(k: int, n: int, fn: Callable[[np.ndarray, int], None] = fn) -> float:
            numba.set_num_threads(k)
            x = np.zeros(k)
            t0 = time.perf_counter()
            fn(x, n)
            return time.perf_counter() - t0

        n = 1
        while timed(1, n) < seconds / 2 and n < 1 << 20:
            n *= 2
        one, many = np.inf, np.inf
        for r in range(max(1, repeats)):
            for k in ((1, n_threads) if r % 2 == 0 else (n_threads, 1)):
                t = timed(k, n)
                if k == 1:
                    one = min(one, t)
                else:
                    many = min(many, t)
        out[name] = one / many * n_threads if n_threads > 1 else 1.0
    numba.set_num_threads(n_threads)
    return out


def _counts(row: dict[str, float]) -> str:
    """``", 1,234 instructions, 567 cycles"`` of a cost row, where counted."""
    return "".join(f", {row[ev]:,.0f} {ev}" for ev in ("instructions", "cycles") if ev in row)


def _lane_lines(res: dict[str, Any], title: str) -> list[str]:
    """A lane probe's lines: ``title``, the two layouts' costs, their ratio."""
    lines = [title]
    for k, label in (("members", "one member at a time (as the env)"),
                     ("lanes", f"groups of {res['lane_width']} members in lanes")):
        row = res[k]
        lines.append(f"  {label:<40} {row['ns']:7.1f} ns{_counts(row)}")
    lines.append(f"  lanes vs members: {res['members']['ns'] / res['lanes']['ns']:.2f}x faster")
    return lines


def format_routes(r: dict[str, Any]) -> str:
    """The lines ``washout-gym benchmark routes`` prints."""
    lf = r["lanes_filters"]
    lines = _lane_lines(lf, f"the washout's {lf['channels']} filter channels, {lf['num_envs']} "
                            f"members x {lf['steps']} sim steps, bit for bit the same in both "
                            f"layouts (per member and sim step; best of the interleaved runs):")
    le = r.get("lanes_envelope")
    if le is not None:
        lines += _lane_lines(le, f"the envelope, acceleration limit and servo of the "
                                 f"{le['axes']} axes (branchy: one side's square root by the "
                                 f"command's sign, clips), {le['num_envs']} members x "
                                 f"{le['steps']} sim steps, bit for bit the same in both "
                                 f"layouts (per member and sim step):")
    pf = r.get("prefetch")
    if pf is not None:
        lines.append(f"the vector env's compiled agent step, {pf['num_envs']} members on one "
                     f"thread ({pf['record_bytes']:,} bytes of records a member), bit for bit "
                     f"the same both ways (per member and agent step; fewest of "
                     f"{pf['repeats']} interleaved runs):")
        for k, label in (("plain", "as the env runs it"),
                         ("prefetched", "prefetching the next member's records")):
            row = pf[k]
            median = f" (median {row['cycles_median']:,.0f})" if "cycles_median" in row else ""
            lines.append(f"  {label:<40} {row['ns']:7.1f} ns{_counts(row)}{median}")
    sc = r.get("sincos")
    if sc is not None:
        lines.append(f"sin and cos of {sc['angles']:,} angles, two calls or one sincos "
                     f"(bit for bit the same: {'yes' if sc['identical'] else 'NO'}; per angle):")
        for k in ("sin_and_cos", "sincos"):
            lines.append(f"  {k:<40} {sc[k]['ns']:7.1f} ns{_counts(sc[k])}")
    tp = r["thread_probes"]
    lines.append(f"{int(tp['threads'])} threads vs 1 (each thread one thread's work; "
                 f"{tp['threads']:.1f} would be perfect): dependent sin chain "
                 f"{tp['dependent_sin']:.2f}x, independent multiply-adds "
                 f"{tp['independent_multiply_add']:.2f}x, a {STREAM_BYTES // 2**20} MB "
                 f"read-modify-write stream per thread {tp['stream']:.2f}x")
    return "\n".join(lines)
