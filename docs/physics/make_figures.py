"""Figures and numbers of docs/physics.md, computed by the package's own code.

Run from the repository root with the project's venv::

    .venv/bin/python docs/physics/make_figures.py            # writes docs/physics/*.png
    .venv/bin/python docs/physics/make_figures.py --json     # the numbers as one JSON object

Every number it prints is quoted in docs/physics.md next to this command. The figures:

- ``geometry.png``: the SPMS attach points of seed Table 3 seen from above, and the neutral
  legs against the stroke;
- ``envelope.png``: the position-velocity envelope of seed Appendix B for surge and heave at
  the neutral pose (the heave one asymmetric, because its predicted limits are);
- ``filters.png``: frequency responses of the reference washout's filters and of the
  vestibular models, continuous against the Tustin-discretised filters the code runs;
- ``surge_step.png``: a 0.1 g surge step through the whole chain with the reference drive.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from washout_gym.envs.config import PARAM_INDEX, SimConfig, load_fsaa, load_spms, load_washout
from washout_gym.envs.physics.core import MotionCueingCore, simulate
from washout_gym.envs.physics.filters import HighPass1, HighPass2, LowPass2, TransferFunction
from washout_gym.envs.physics.hexapod import Hexapod
from washout_gym.envs.physics.limiter import lower_acceleration_limits, parabolic_velocity_limit
from washout_gym.envs.physics.perception import canal_polynomials, otolith_polynomials
from washout_gym.envs.physics.washout import FSAAWashout
from washout_gym.envs.util.units import DEG, FT, G0

OUT = Path(__file__).resolve().parent
DT = 0.01
PNG_META = {"Software": None}   # no version string in the files: reruns give the same bytes


def _plt() -> Any:
    """Matplotlib's pyplot on the off-screen Agg backend."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig: Any, name: str) -> None:
    """Write ``fig`` to docs/physics/``name`` and close it."""
    fig.savefig(OUT / name, dpi=90, metadata=PNG_META)
    _plt().close(fig)


# ---------------------------------------------------------------------------------------------
# Numbers
# ---------------------------------------------------------------------------------------------


def step_numbers() -> tuple[dict[str, Any], Any, np.ndarray]:
    """Fly a 0.1 g surge step (t = 1 s, 60 s long) with the reference drive.

    Through the washout alone with an ideal, unlimited cab (pose += command dt), and through
    the whole chain on the SPMS emulation (limits, servo, cab cues, perception).
    """
    n = 6000
    ref = load_washout()
    f = np.zeros((n, 3))
    f[:, 2] = -G0
    f[100:, 0] = 0.1 * G0
    w = np.zeros((n, 3))
    # washout alone, ideal cab
    wo = FSAAWashout(1, DT, params=ref.vector())
    pose = np.zeros((1, 6))
    xs = np.empty(n)
    for k in range(n):
        pose = pose + wo.step(f[k:k + 1], w[k:k + 1], pose).velocity * DT
        xs[k] = pose[0, 0]
    # the whole chain
    core = MotionCueingCore(1, SimConfig(), ref)
    res = simulate(core, f, w)
    x = res.pose[0, :, 0]
    theta = res.pose[0, :, 4]
    theta_target = math.asin(ref["gain_tilt"] * 0.1)
    k_reach = int(np.argmax(theta >= 0.99 * theta_target))
    out = {
        "ideal_cab_peak_x_m": float(xs.max()), "ideal_cab_peak_x_ft": float(xs.max() / FT),
        "ideal_cab_peak_t_s": float(np.argmax(xs) * DT - 1.0),
        "ideal_cab_final_x_m": float(xs[-1]),
        "chain_peak_x_m": float(x.max()), "chain_peak_x_ft": float(x.max() / FT),
        "chain_final_x_m": float(x[-1]),
        "tilt_target_deg": theta_target / DEG,
        "tilt_99pct_after_s": float(k_reach * DT - 1.0),
        "tilt_rate_peak_deg_s": float(np.max(np.abs(np.diff(theta))) / DT / DEG),
        "tilt_rate_limit_deg_s": ref["tilt_rate_max"] / DEG,
        "chain_envelope_hits": int(res.envelope_hit.sum()),
        "chain_guard_activations": int(res.guard.sum()),
        "chain_error_rms": float(res.metrics.perceived_error_rms[0]),
        "chain_error_rms_fx": float(res.metrics.error_rms[0, 0]),
    }
    return out, res, f


def tustin_numbers() -> dict[str, Any]:
    """Accuracy of the Tustin discretisation at DT.

    The largest relative error of the discrete response against the continuous one up to
    10 rad/s, for the reference surge high-pass (K 0.5, omega 1, zeta 0.7).
    """
    om = np.logspace(-2, 1, 400)
    hp = HighPass2(1, 1, DT, 0.5, 1.0, 0.7)
    hd = hp.frequency_response(om)[0, 0]
    s = 1j * om
    hc = 0.5 * s * s / (s * s + 1.4 * s + 1.0)
    return {"hp2_max_rel_error_to_10_rad_s": float(np.max(np.abs(hd / hc - 1.0))),
            "prewarp_at_10_rad_s": float((2.0 / DT) * math.tan(10.0 * DT / 2.0) / 10.0 - 1.0),
            "zoh_half_sample_lag_deg_at_10_rad_s": 10.0 * DT / 2.0 / DEG}


def vestibular_numbers() -> dict[str, Any]:
    """Gains of the canal and otolith models (configs/perception.yaml).

    At DC, at 1 rad/s and at the peak, from their continuous transfer functions.
    """
    cfg = SimConfig().perception
    cn, cd = canal_polynomials(cfg)
    on, od = otolith_polynomials(cfg)
    om = np.logspace(-3, 3, 6001)
    s = 1j * om
    out: dict[str, Any] = {}
    for i, ax in enumerate(("roll", "pitch", "yaw")):
        g = np.abs(np.polyval(cn[i], s) / np.polyval(cd[i], s))
        out[f"canal_{ax}_peak_gain"] = float(g.max())
        out[f"canal_{ax}_peak_rad_s"] = float(om[np.argmax(g)])
        out[f"canal_{ax}_gain_at_1_rad_s"] = float(g[np.argmin(np.abs(om - 1.0))])
    g = np.abs(np.polyval(on, s) / np.polyval(od, s))
    out["otolith_dc_gain"] = float(np.polyval(on, 0.0) / np.polyval(od, 0.0))
    out["otolith_peak_gain"] = float(g.max())
    out["otolith_gain_at_1_rad_s"] = float(g[np.argmin(np.abs(om - 1.0))])
    return out


def envelope_numbers() -> dict[str, Any]:
    """Limits of the neutral pose and the acceleration limits the envelope uses."""
    spms, fsaa = load_spms(), load_fsaa()
    hx = Hexapod.from_config(spms)
    neg, pos = hx.predict_limits(np.zeros((1, 6)), "exact")
    a_l = lower_acceleration_limits(spms.limits, fsaa.limits)
    return {"neutral_limits_neg_m": neg[0].tolist(), "neutral_limits_pos_m": pos[0].tolist(),
            "a_l": a_l.tolist(), "v_l": list(spms.limits.velocity)}


# ---------------------------------------------------------------------------------------------
# Figures
# ---------------------------------------------------------------------------------------------


def fig_geometry() -> None:
    """``geometry.png``: Table 3 from above, neutral legs against the stroke."""
    spms = load_spms()
    g = spms.geometry
    hx = Hexapod.from_config(spms)
    legs = hx.neutral_leg_lengths()
    plt = _plt()
    fig, (a, b) = plt.subplots(1, 2, figsize=(10, 4.4), gridspec_kw={"width_ratios": [1.2, 1]})
    up, lo = g.upper, g.lower
    # seen from above: x forward (up the page), y right
    for i in range(6):
        a.plot([lo[i, 1], up[i, 1]], [lo[i, 0], up[i, 0]], color="0.6", lw=1)
    a.fill(np.r_[lo[:, 1], lo[0, 1]], np.r_[lo[:, 0], lo[0, 0]], fc="none", ec="k", lw=1.5,
           label="lower attach points B_i (fixed frame)")
    a.fill(np.r_[up[:, 1], up[0, 1]], np.r_[up[:, 0], up[0, 0]], fc="C0", alpha=0.25, ec="C0",
           lw=1.5, label="upper attach points A_i,m (moving frame, at neutral)")
    for i in range(6):
        a.annotate(f"A{i + 1}", (up[i, 1], up[i, 0]), color="C0", fontsize=8,
                   xytext=(3, 3), textcoords="offset points")
        a.annotate(f"B{i + 1}", (lo[i, 1], lo[i, 0]), color="k", fontsize=8,
                   xytext=(3, -9), textcoords="offset points")
    a.set_aspect("equal")
    a.set_xlabel("y [m] (right)")
    a.set_ylabel("x [m] (forward)")
    a.set_title("seed Table 3, seen from above")
    a.legend(fontsize=7, loc="lower center")
    a.grid(alpha=0.3)
    idx = np.arange(1, 7)
    b.bar(idx, legs, color="C0", width=0.6, label="neutral leg length")
    b.axhline(g.leg_min, color="r", lw=1.2, label=f"L_min = {g.leg_min:.3f} m (8.60 ft)")
    b.axhline(g.leg_max, color="r", lw=1.2, ls="--", label=f"L_max = {g.leg_max:.3f} m (13.58 ft)")
    mid = 0.5 * (g.leg_min + g.leg_max)
    b.axhline(mid, color="k", lw=1, ls=":", label=f"mid-stroke {mid:.3f} m (11.09 ft)")
    b.set_ylim(2.4, 4.3)
    b.set_xlabel("leg i")
    b.set_ylabel("length [m]")
    b.set_title(f"neutral legs {legs.min():.4f}..{legs.max():.4f} m (10.60 ft)")
    b.legend(fontsize=7, loc="upper left")
    fig.tight_layout()
    _save(fig, "geometry.png")


def fig_envelope() -> None:
    """``envelope.png``: the Appendix B envelope of surge and heave at the neutral pose."""
    spms, fsaa = load_spms(), load_fsaa()
    hx = Hexapod.from_config(spms)
    neg, pos = hx.predict_limits(np.zeros((1, 6)), "exact")
    a_l = lower_acceleration_limits(spms.limits, fsaa.limits)
    v_l = np.asarray(spms.limits.velocity)
    plt = _plt()
    fig, axes = plt.subplots(1, 3, figsize=(12, 3.8), gridspec_kw={"width_ratios": [2, 1, 2]})
    panels = ((axes[0], 0, "surge x", None), (axes[1], 0, "surge x, near +p", "zoom"),
              (axes[2], 2, "heave z (S frame, up)", None))
    for ax, k, name, zoom in panels:
        lo, hi = float(neg[0, k]), float(pos[0, k])
        x = (np.linspace(hi - 0.15, hi + 0.03, 801) if zoom
             else np.linspace(lo - 0.05, hi + 0.05, 801))
        big = 10.0 * v_l[k]
        up, _ = parabolic_velocity_limit(x, big, lo, hi, v_l[k], a_l[k])
        down, _ = parabolic_velocity_limit(x, -big, lo, hi, v_l[k], a_l[k])
        ax.fill_between(x, down, up, color="C0", alpha=0.2, label="admissible velocity")
        ax.plot(x, up, color="C0")
        ax.plot(x, down, color="C0")
        for p, sign in ((hi, 1.0), (lo, -1.0)):
            knee = p - sign * v_l[k] ** 2 / (2.0 * a_l[k])
            if not x[0] <= knee <= x[-1]:
                continue
            ax.axvline(knee, color="0.5", ls=":", lw=1)
            ax.axvline(p, color="r", lw=1)
            ax.annotate(f"knee {knee:+.3f}", (knee, 0.0), fontsize=7, rotation=90,
                        xytext=(-10, 5), textcoords="offset points")
        title = (f"{name}: sqrt(2 a_l (p - x)) beyond the knee" if zoom else
                 f"{name}: limits {lo:+.3f} / {hi:+.3f} m at neutral,\n"
                 f"v_l {v_l[k]:.3f} m/s, a_l {a_l[k]:.3f} m/s²")
        ax.set_title(title, fontsize=8)
        ax.set_xlabel("position [m]")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("velocity limit [m/s]")
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    _save(fig, "envelope.png")


def fig_filters() -> None:
    """``filters.png``: washout and vestibular filters, continuous and Tustin."""
    ref = load_washout()
    cfg = SimConfig().perception
    om = np.logspace(-2, np.log10(math.pi / DT) - 0.05, 500)
    s = 1j * om
    P = PARAM_INDEX
    v = ref.vector()
    curves = [
        ("surge/sway HP2 K s²/(s²+2ζωs+ω²)", HighPass2(1, 1, DT, v[P["gain_x"]], v[P["omega_x"]],
                                                       v[P["zeta_x"]]),
         v[P["gain_x"]] * s * s / (s * s + 2 * v[P["zeta_x"]] * v[P["omega_x"]] * s
                                   + v[P["omega_x"]] ** 2)),
        ("heave HP2", HighPass2(1, 1, DT, v[P["gain_z"]], v[P["omega_z"]], v[P["zeta_z"]]),
         v[P["gain_z"]] * s * s / (s * s + 2 * v[P["zeta_z"]] * v[P["omega_z"]] * s
                                   + v[P["omega_z"]] ** 2)),
        ("rotation HP1 K s/(s+ω)", HighPass1(1, 1, DT, v[P["gain_roll"]], v[P["omega_roll"]]),
         v[P["gain_roll"]] * s / (s + v[P["omega_roll"]])),
        ("tilt LP2 K ω²/(s²+2ζωs+ω²)", LowPass2(1, 1, DT, v[P["gain_tilt"]], v[P["omega_tilt"]],
                                               v[P["zeta_tilt"]]),
         v[P["gain_tilt"]] * v[P["omega_tilt"]] ** 2
         / (s * s + 2 * v[P["zeta_tilt"]] * v[P["omega_tilt"]] * s + v[P["omega_tilt"]] ** 2)),
    ]
    cn, cd = canal_polynomials(cfg)
    on, od = otolith_polynomials(cfg)
    vest = [(f"canal {ax} (τ_L {cfg.canal_tau_l[i]} s)",
             TransferFunction(1, 1, DT, cn[i], cd[i]),
             np.polyval(cn[i], s) / np.polyval(cd[i], s))
            for i, ax in enumerate(("roll", "pitch", "yaw"))]
    vest.append(("otoliths", TransferFunction(1, 1, DT, on, od),
                 np.polyval(on, s) / np.polyval(od, s)))
    plt = _plt()
    fig, axes = plt.subplots(2, 2, figsize=(10, 6.4), sharex=True)
    for col, (title, group) in enumerate((("reference washout (configs/washout/"
                                            "reference_spms.yaml)", curves),
                                           ("vestibular models (configs/perception.yaml)",
                                            vest))):
        for j, (label, filt, hc) in enumerate(group):
            hd = filt.frequency_response(om)[0, 0]
            axes[0, col].loglog(om, np.abs(hc), color=f"C{j}", lw=1.4, label=label)
            axes[0, col].loglog(om, np.abs(hd), color=f"C{j}", lw=0.8, ls="--")
            axes[1, col].semilogx(om, np.degrees(np.angle(hc)), color=f"C{j}", lw=1.4)
            axes[1, col].semilogx(om, np.degrees(np.angle(hd)), color=f"C{j}", lw=0.8, ls="--")
        axes[0, col].set_title(title, fontsize=9)
        axes[0, col].legend(fontsize=7)
        axes[0, col].set_ylim(1e-3, 3.0)
        axes[0, col].set_ylabel("gain [-]")
        axes[1, col].set_ylabel("phase [deg]")
        axes[1, col].set_xlabel("ω [rad/s]  (solid: continuous; dashed: Tustin, dt = 0.01 s)")
        for r in (0, 1):
            axes[r, col].grid(alpha=0.3, which="both")
    fig.tight_layout()
    _save(fig, "filters.png")


def fig_surge_step(res: Any, f: np.ndarray) -> None:
    """``surge_step.png``: the 0.1 g surge step of :func:`step_numbers` through the chain."""
    t = res.t
    plt = _plt()
    fig, axes = plt.subplots(4, 1, figsize=(9, 8), sharex=True)
    axes[0].plot(t, f[:, 0], "k", label="aircraft f_x")
    axes[0].plot(t, res.f_sim[0, :, 0], "C0", label="cab f_x at the pilot's head")
    axes[0].set_ylabel("f_x [m/s²]")
    axes[1].plot(t, res.perceived_ac[0, :, 0], "k", label="perceived, aircraft")
    axes[1].plot(t, res.perceived_sim[0, :, 0], "C0", label="perceived, cab")
    axes[1].set_ylabel("perceived f_x [m/s²]")
    axes[2].plot(t, res.pose[0, :, 0], "C1", label="surge x_s")
    axes[2].axhline(1.143, color="r", lw=0.8, label="Table 2 limit 1.143 m (3.75 ft)")
    axes[2].set_ylabel("x_s [m]")
    axes[3].plot(t, np.degrees(res.pose[0, :, 4]), "C2", label="cab pitch θ (residual tilt)")
    axes[3].set_ylabel("θ [deg]")
    axes[3].set_xlabel("t [s]  (0.1 g surge step at t = 1 s; reference drive, SPMS emulation)")
    for ax in axes:
        ax.legend(fontsize=7, loc="right")
        ax.grid(alpha=0.3)
    fig.tight_layout()
    _save(fig, "surge_step.png")


def main() -> int:
    """Write the figures and print the numbers (see the module docstring)."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--json", action="store_true", help="print the numbers as one JSON object")
    ap.add_argument("--no-figures", action="store_true", help="print the numbers only")
    args = ap.parse_args()
    step, res, f = step_numbers()
    numbers = {"surge_step": step, "tustin": tustin_numbers(),
               "vestibular": vestibular_numbers(), "envelope": envelope_numbers()}
    if not args.no_figures:
        fig_geometry()
        fig_envelope()
        fig_filters()
        fig_surge_step(res, f)
    if args.json:
        print(json.dumps(numbers, indent=1))
    else:
        for group, vals in numbers.items():
            print(group)
            for k, val in vals.items():
                shown = (f"{val:.6g}" if isinstance(val, float)
                         else "[" + ", ".join(f"{x:.4f}" for x in val) + "]"
                         if isinstance(val, list) else str(val))
                print(f"  {k:<40} {shown}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
