"""What the seed report's numbers imply, computed (``washout-gym seed-check``).

From the shipped configs (seed Tables 1-3), :func:`compute` gives (and :func:`format_text`
shows):

1. the neutral leg lengths against the mid-stroke (L_min + L_max)/2 the text claims (the
   known inconsistency of the source: 10.60 ft, not 11.09 ft);
2. the leg-limited travel of each translational axis from neutral, both directions, by the
   exact prediction (seed Appendix A, all legs) and by an independent line search with
   bisection on the leg lengths, against the Table 2 limits;
3. the parabolic knees p' = p - v_l²/(2 a_l) of every axis (seed Appendix B), with a_l the lower
   of the SPMS (Table 2) and FSAA (provisional Table 1) acceleration limits (seed section 5);
4. over N random in-stroke poses (uniform within the Table 2 position limits, kept if every leg
   is in stroke), how often and by how much the seed method's predicted limits exceed the exact
   method's, per axis and direction, and how often moving the axis to the seed's predicted
   limit would put a leg outside its stroke.

Units: m (and ft in brackets), rad; frame S (z up).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from washout_gym.envs.config import AXES, load_fsaa, load_spms
from washout_gym.envs.physics.hexapod import Hexapod
from washout_gym.envs.physics.limiter import lower_acceleration_limits, parabolic_knee
from washout_gym.envs.util.errors import InputError
from washout_gym.envs.util.units import FT

TRANS = ("x", "y", "z")
_TOL = 1e-9   # [m]: a difference below this is rounding, not over-prediction

MAX_SAMPLES = 1_000_000
"""Most random poses :func:`compute` draws (about 1.7 GB of peak memory at this count,
measured; 10^6 poses take about 25 s): a larger count is an error, not an allocation that
fails or exhausts the machine."""


def line_search_travel(hexapod: Hexapod, pose: np.ndarray, step: float = 1e-3,
                       reach: float = 5.0, iterations: int = 50) -> tuple[np.ndarray, np.ndarray]:
    """Leg-limited travel from ``pose`` ``(6,)`` along each translational axis, both ways, by
    marching in ``step`` [m] then bisecting on the leg lengths; independent of Appendix A.

    Returns ``(neg, pos)`` ``(3,)`` S-frame coordinates [m]; +-inf if no leg stops the axis
    within ``reach`` [m].
    """
    d = np.arange(1, int(round(reach / step)) + 1) * step                   # (n,)
    dirs = np.concatenate([np.eye(3), -np.eye(3)])                           # (6, 3)
    lines = np.repeat(pose[None, None, :], 6, axis=0).repeat(d.size, axis=1)  # (6, n, 6)
    lines[:, :, :3] += dirs[:, None, :] * d[None, :, None]
    ok = hexapod.in_stroke(hexapod.leg_lengths(lines.reshape(-1, 6))).reshape(6, d.size)
    found = ~ok.all(axis=1)
    first = np.argmin(ok, axis=1)
    lo = np.where(first > 0, d[np.maximum(first - 1, 0)], 0.0)
    hi = d[first]
    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        p = np.repeat(pose[None, :], 6, axis=0)
        p[:, :3] += dirs * mid[:, None]
        inside = hexapod.in_stroke(hexapod.leg_lengths(p))
        lo = np.where(inside, mid, lo)
        hi = np.where(inside, hi, mid)
    travel = np.where(found, 0.5 * (lo + hi), np.inf)
    s = pose[:3]
    return s - travel[3:], s + travel[:3]


def random_in_stroke_poses(hexapod: Hexapod, p_abs: np.ndarray, n: int, seed: int
                           ) -> tuple[np.ndarray, int]:
    """``n`` poses uniform within +-``p_abs`` ``(6,)`` [m, rad] with every leg in stroke, and
    the number of draws it took."""
    rng = np.random.default_rng(seed)
    kept: list[np.ndarray] = []
    count = drawn = 0
    while count < n:
        batch = max(4 * (n - count), 1024)
        p = rng.uniform(-1.0, 1.0, (batch, 6)) * p_abs
        drawn += batch
        p = p[hexapod.in_stroke(hexapod.leg_lengths(p))]
        kept.append(p)
        count += len(p)
    return np.concatenate(kept)[:n], drawn


def _stats(x: np.ndarray) -> dict[str, float]:
    if x.size == 0:
        return {"mean_m": 0.0, "max_m": 0.0, "p95_m": 0.0}
    return {"mean_m": float(x.mean()), "max_m": float(x.max()),
            "p95_m": float(np.percentile(x, 95))}


def compute(samples: int = 10000, seed: int = 0, config: str = "pkg:spms.yaml",
            fsaa_config: str = "pkg:fsaa.yaml") -> dict[str, Any]:
    """Everything ``seed-check`` prints, as a JSON-ready dict (SI, with ft beside lengths)."""
    if not 1 <= samples <= MAX_SAMPLES:
        raise InputError(f"--samples {samples}: expected a positive integer up to "
                         f"{MAX_SAMPLES} (about 1.7 GB of memory at that count)")
    if seed < 0:
        raise InputError(f"--seed {seed}: expected a non-negative integer (a seed of numpy's "
                         f"random generator)")
    spms = load_spms(config)
    fsaa = load_fsaa(fsaa_config)
    hx = Hexapod.from_config(spms)
    p_abs, v_l, a_spms = spms.limits.arrays()
    a_fsaa = fsaa.limits.arrays()[2]
    a_l = lower_acceleration_limits(spms.limits, fsaa.limits)
    out: dict[str, Any] = {"config": spms.source, "fsaa_config": fsaa.source,
                           "fsaa_provisional": fsaa.provisional}

    # 1. neutral legs vs the claimed mid-stroke
    legs = hx.neutral_leg_lengths()
    mid = 0.5 * (hx.leg_min + hx.leg_max)
    out["neutral"] = {
        "legs_m": legs.tolist(), "legs_ft": (legs / FT).tolist(),
        "claimed_mid_stroke_m": mid, "claimed_mid_stroke_ft": mid / FT,
        "leg_min_m": hx.leg_min, "leg_max_m": hx.leg_max,
        "short_of_mid_stroke_m": (mid - legs).tolist(),
        "neutral_height_m": hx.neutral_height,
    }

    # 2. leg-limited travel from neutral
    zero = np.zeros((1, 6))
    en, ep = hx.leg_limits(zero, "exact")
    sn, sp = hx.leg_limits(zero, "seed")
    ln, lp = line_search_travel(hx, zero[0])
    travel: dict[str, Any] = {}
    for k, ax in enumerate(TRANS):
        row: dict[str, Any] = {}
        for side, e, s, ls, p in (("neg", en[0, k], sn[0, k], ln[k], -p_abs[k]),
                                  ("pos", ep[0, k], sp[0, k], lp[k], p_abs[k])):
            eff = max(e, p) if side == "neg" else min(e, p)
            row[side] = {"exact_m": float(e), "line_search_m": float(ls),
                         "seed_method_m": float(s), "table2_m": float(p),
                         "effective_m": float(eff),
                         "bound_by": "legs" if eff == e else "Table 2"}
        travel[ax] = row
    out["travel_from_neutral"] = travel

    # 3. parabolic knees
    knees: dict[str, Any] = {}
    neutral_p = np.concatenate([np.maximum(en[0], -p_abs[:3]), -p_abs[3:]]), \
        np.concatenate([np.minimum(ep[0], p_abs[:3]), p_abs[3:]])
    for k, ax in enumerate(AXES):
        knees[ax] = {
            "p": float(p_abs[k]), "v_l": float(v_l[k]),
            "a_spms": float(a_spms[k]), "a_fsaa": float(a_fsaa[k]), "a_l": float(a_l[k]),
            "a_from": "SPMS" if a_spms[k] <= a_fsaa[k] else "FSAA",
            "braking_distance": float(v_l[k] ** 2 / (2 * a_l[k])),
            "knee": float(parabolic_knee(p_abs[k], v_l[k], a_l[k])),
            "knee_neutral_neg": float(-parabolic_knee(-neutral_p[0][k], v_l[k], a_l[k])),
            "knee_neutral_pos": float(parabolic_knee(neutral_p[1][k], v_l[k], a_l[k])),
        }
    out["knees"] = knees

    # 4. seed vs exact over random in-stroke poses
    poses, drawn = random_in_stroke_poses(hx, p_abs, samples, seed)
    en, ep = hx.predict_limits(poses, "exact")
    sn, sp = hx.predict_limits(poses, "seed")
    mc: dict[str, Any] = {"samples": samples, "seed": seed, "drawn": drawn,
                          "acceptance": samples / drawn, "axes": {}}
    any_out = np.zeros(samples, dtype=bool)
    for k, ax in enumerate(TRANS):
        row = {}
        for side, excess, seed_lim in (("neg", en[:, k] - sn[:, k], sn[:, k]),
                                       ("pos", sp[:, k] - ep[:, k], sp[:, k])):
            over = excess > _TOL
            p = poses.copy()
            p[:, k] = seed_lim
            outside = hx.margins(hx.leg_lengths(p)).min(axis=1) < -_TOL
            any_out |= outside
            row[side] = {"over_fraction": float(over.mean()),
                         "under_count": int((excess < -_TOL).sum()),
                         "excess_when_over": _stats(excess[over]),
                         "leg_out_at_seed_limit_fraction": float(outside.mean())}
        mc["axes"][ax] = row
    mc["any_axis_leg_out_fraction"] = float(any_out.mean())
    out["seed_vs_exact"] = mc
    return out


def _m_ft(v: float) -> str:
    return f"{v:+8.4f} m ({v / FT:+7.3f} ft)"


def format_text(r: dict[str, Any]) -> str:
    """The :func:`compute` result ``r`` as the numbered plain-text report."""
    n = r["neutral"]
    L = [f"SPMS config: {r['config']}",
         f"FSAA config: {r['fsaa_config']}" + ("  [PROVISIONAL]" if r["fsaa_provisional"]
                                                else ""),
         "",
         "1. Neutral leg lengths (seed Table 3, z* = "
         f"{n['neutral_height_m']:.4f} m = {n['neutral_height_m'] / FT:.2f} ft)"]
    L.append("   leg " + "".join(f"{i:>10d}" for i in range(1, 7)))
    L.append("   [m] " + "".join(f"{v:10.4f}" for v in n["legs_m"]))
    L.append("   [ft]" + "".join(f"{v:10.4f}" for v in n["legs_ft"]))
    L.append(f"   stroke [{n['leg_min_m']:.4f}, {n['leg_max_m']:.4f}] m; claimed mid-stroke "
             f"(L_min+L_max)/2 = {n['claimed_mid_stroke_m']:.4f} m "
             f"({n['claimed_mid_stroke_ft']:.2f} ft)")
    short = np.array(n["short_of_mid_stroke_m"])
    L.append(f"   -> every neutral leg is {short.min():.4f}..{short.max():.4f} m "
             f"({short.min() / FT:.3f}..{short.max() / FT:.3f} ft) SHORT of mid-stroke "
             f"(source inconsistency; tables kept as given)")
    L.append("")
    L.append("2. Leg-limited travel from neutral [S-frame coordinate where the axis stops]")
    L.append("   axis side   exact (App. A)         line search            seed method"
             "            Table 2                bound by")
    for ax, row in r["travel_from_neutral"].items():
        for side, t in row.items():
            L.append(f"   {ax:<4} {side:<5} {_m_ft(t['exact_m'])}  {_m_ft(t['line_search_m'])}"
                     f"  {_m_ft(t['seed_method_m'])}  {_m_ft(t['table2_m'])}  {t['bound_by']}")
    L.append("")
    L.append("3. Parabolic knees p' = p - v_l^2/(2 a_l) (seed App. B), a_l = min(SPMS, FSAA)")
    L.append("   axis     p       v_l     a_SPMS  a_FSAA  a_l (from)      v_l^2/2a_l  knee"
             "    knee at neutral (neg / pos)")
    for ax, kn in r["knees"].items():
        L.append(f"   {ax:<6}{kn['p']:8.4f}{kn['v_l']:8.4f}{kn['a_spms']:8.4f}"
                 f"{kn['a_fsaa']:8.4f}{kn['a_l']:8.4f} ({kn['a_from']:<4})  "
                 f"{kn['braking_distance']:8.4f}{kn['knee']:9.4f}   "
                 f"{kn['knee_neutral_neg']:+8.4f} / {kn['knee_neutral_pos']:+8.4f}")
    L.append("   (units: m, m/s, m/s² for x, y, z; rad, rad/s, rad/s² for roll, pitch, yaw)")
    L.append("")
    mc = r["seed_vs_exact"]
    L.append(f"4. Seed vs exact limit prediction over {mc['samples']} random in-stroke poses "
             f"(seed {mc['seed']}; {mc['drawn']} drawn within Table 2, acceptance "
             f"{mc['acceptance']:.1%}); Table 2 included")
    L.append("   axis side  seed>exact  seed<exact  excess when over [m]: mean     p95      "
             "max    leg out at seed limit")
    for ax, row in mc["axes"].items():
        for side, s in row.items():
            e = s["excess_when_over"]
            L.append(f"   {ax:<4} {side:<5}{s['over_fraction']:9.1%}  {s['under_count']:10d}"
                     f"                      {e['mean_m']:8.4f} {e['p95_m']:8.4f} "
                     f"{e['max_m']:8.4f}    {s['leg_out_at_seed_limit_fraction']:8.1%}")
    L.append(f"   poses where following the seed prediction on some axis puts a leg out: "
             f"{mc['any_axis_leg_out_fraction']:.1%}")
    return "\n".join(L)
