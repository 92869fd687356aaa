"""``washout-gym scenarios``: list, show, import and export aircraft-motion scenarios.

    washout-gym scenarios list [--json] [--split S]
    washout-gym scenarios show NAME [--plot FILE.png]
    washout-gym scenarios import FILE
    washout-gym scenarios export NAME FILE [--dt S] [--as-recording]
    washout-gym scenarios build            # build / load the whole library (progress bar)

Common options: ``--config`` (default the shipped ``scenarios.yaml``) and ``--cache-dir``
(default ``$WASHOUT_GYM_CACHE`` or the user cache folder).

A library scenario is written as a recording with, e.g.::

    washout-gym scenarios export transport_turn-s3 my_turn.csv \\
        --dt 0.1 --digits 7 --as-recording --rename my-turn
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any

import numpy as np

from washout_gym.envs.errors import ScenarioError


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--config", default="scenarios.yaml",
                        help="scenario library config (default: the shipped scenarios.yaml)")
    parser.add_argument("--cache-dir", default=None,
                        help="JSBSim trace cache (default: $WASHOUT_GYM_CACHE or user cache)")
    sub = parser.add_subparsers(dest="action", metavar="ACTION")
    sub.required = True
    p = sub.add_parser("list", help="every scenario: name, family, source, split, duration, "
                                    "peaks")
    p.add_argument("--json", action="store_true", help="print a JSON list of objects")
    p.add_argument("--split", default="all",
                   choices=["all", "train", "validation", "heldout"])
    p = sub.add_parser("show", help="summary of one scenario and a time-history plot")
    p.add_argument("name")
    p.add_argument("--plot", default=None, metavar="FILE.png", help="write the plot here")
    p = sub.add_parser("import", help="validate a recording (CSV / NPZ) and print what was read")
    p.add_argument("file")
    p.add_argument("--min-duration", type=float, default=None,
                   help="shortest record accepted [s] (default: the config's)")
    p = sub.add_parser("export", help="write a scenario to CSV or NPZ")
    p.add_argument("name")
    p.add_argument("file")
    p.add_argument("--dt", type=float, default=None, help="resample to this period [s]")
    p.add_argument("--as-recording", action="store_true",
                   help="write it as a user recording (source 'file', family 'recordings')")
    p.add_argument("--digits", type=int, default=17,
                   help="significant digits in a CSV (17, the default, round-trips exactly)")
    p.add_argument("--rename", default=None, dest="new_name", help="name to write into the file")
    p = sub.add_parser("build", help="build or load every scenario (shows progress)")
    p.add_argument("--split", default="all",
                   choices=["all", "train", "validation", "heldout"])


def _library(args: argparse.Namespace, include_recordings: bool = True) -> Any:
    from washout_gym.envs.scenarios import ScenarioLibrary

    return ScenarioLibrary.from_config(args.config, cache_dir=args.cache_dir,
                                       include_recordings=include_recordings)


def _row(lib: Any, name: str) -> dict[str, Any]:
    sc = lib.get(name)
    split = lib.split_of(name)
    s = sc.summary()
    return {
        "name": name, "family": sc.family, "source": sc.source,
        "split": "train" if split == "validation" else split,
        "validation": split == "validation",
        "duration_s": s["duration_s"], "dt_s": s["dt_s"],
        "peak_specific_force_dev_m_s2": s["peak_specific_force_dev_m_s2"],
        "peak_rate_deg_s": s["peak_rate_deg_s"],
    }


def run(args: argparse.Namespace) -> int:
    action = args.action
    if action == "list":
        lib = _library(args)
        names = lib.names(args.split)
        built = lib.build_all(progress=not args.json, split=args.split)
        del built
        rows = [_row(lib, n) for n in names]
        if args.json:
            print(json.dumps(rows, indent=1))
            return 0
        head = (f"{'name':32s} {'family':26s} {'source':9s} {'split':10s} {'dur[s]':>7s} "
                f"{'|df|max[m/s2]':>14s} {'|w|max[deg/s]':>14s}")
        print(head)
        print("-" * len(head))
        for r in rows:
            split = "validation" if r["validation"] else r["split"]
            print(f"{r['name']:32s} {r['family']:26s} {r['source']:9s} {split:10s} "
                  f"{r['duration_s']:7.1f} {max(r['peak_specific_force_dev_m_s2']):14.3f} "
                  f"{max(r['peak_rate_deg_s']):14.2f}")
        counts: dict[str, int] = {}
        for r in rows:
            k = "validation" if r["validation"] else r["split"]
            counts[k] = counts.get(k, 0) + 1
        print(f"\n{len(rows)} scenarios: " + ", ".join(f"{k} {v}" for k, v in
                                                   sorted(counts.items())))
        return 0
    if action == "show":
        lib = _library(args)
        sc = lib.get(args.name)
        row = _row(lib, args.name)
        print(f"{sc.name}: family {sc.family}, source {sc.source}, split "
              f"{'train (validation)' if row['validation'] else row['split']}")
        _print_summary(sc)
        if args.plot:
            out = plot_scenario(sc, Path(args.plot))
            print(f"plot written to {out}")
        return 0
    if action == "import":
        from washout_gym.envs.scenarios import read_recording

        min_dur = args.min_duration
        if min_dur is None:
            min_dur = _library(args, include_recordings=False).min_duration_s
        sc = read_recording(args.file, min_duration_s=min_dur)
        print(f"{args.file}: valid recording")
        print(f"  name {sc.name!r}, family {sc.family!r}, source {sc.source!r}")
        _print_summary(sc)
        return 0
    if action == "export":
        lib = _library(args, include_recordings=False)
        sc = lib.get(args.name)
        if args.dt is not None:
            sc = sc.resample(args.dt)
        if args.as_recording:
            sc = sc.replace(source="file", family="recordings",
                            params={"exported_from": args.name, "dt_s": sc.dt,
                                    "aircraft": sc.params.get("model", "")})
        if args.new_name:
            sc = sc.replace(name=args.new_name)
        out = Path(args.file)
        if out.suffix.lower() == ".csv":
            sc.to_csv(out, digits=args.digits)
        elif out.suffix.lower() == ".npz":
            sc.to_npz(out)
        else:
            raise ScenarioError(f"{out}: export to .csv or .npz")
        print(f"{args.name} -> {out} ({sc.n} samples at {sc.dt:g} s)")
        return 0
    if action == "build":
        lib = _library(args)
        t0 = time.perf_counter()
        lib.build_all(progress=True, split=args.split)
        dt = time.perf_counter() - t0
        print(f"built {len(lib.names(args.split))} scenarios in {dt:.2f} s (cache "
              f"{lib.cache.folder}: {lib.cache.misses} flown, {lib.cache.hits} loaded)")
        return 0
    raise ScenarioError(f"unknown action {action!r}")


def _print_summary(sc: Any) -> None:
    s = sc.summary()
    print(f"  {s['samples']} samples, dt {s['dt_s']:g} s, duration {s['duration_s']:g} s")
    print(f"  specific force [m/s², body x fwd y right z down, gravity included]: mean "
          f"{np.round(sc.specific_force.mean(axis=0), 3).tolist()}, min "
          f"{np.round(sc.specific_force.min(axis=0), 3).tolist()}, max "
          f"{np.round(sc.specific_force.max(axis=0), 3).tolist()}")
    print(f"  peak |f - (0,0,-g)| per axis [m/s²]: {s['peak_specific_force_dev_m_s2']}")
    print(f"  peak |p|,|q|,|r| [deg/s]: {s['peak_rate_deg_s']}")
    print(f"  angular accel: {'yes' if s['has_angular_accel'] else 'no'}, attitude: "
          f"{'yes' if s['has_attitude'] else 'no'}")
    if sc.params:
        text = json.dumps(dict(sc.params), sort_keys=True)
        print(f"  params: {text[:600]}{' ...' if len(text) > 600 else ''}")


def plot_scenario(sc: Any, path: Path) -> Path:
    """Time histories of specific force, rates and (if present) attitude, to a PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = 3 if sc.attitude is not None else 2
    fig, axes = plt.subplots(rows, 1, figsize=(9, 2.6 * rows), sharex=True)
    for j, lab in enumerate(("f_x", "f_y", "f_z + g")):
        v = sc.specific_force[:, j] + (9.80665 if j == 2 else 0.0)
        axes[0].plot(sc.t, v, label=lab)
    axes[0].set_ylabel("specific force\n[m/s², body]")
    for j, lab in enumerate(("p", "q", "r")):
        axes[1].plot(sc.t, np.degrees(sc.angular_rate[:, j]), label=lab)
    axes[1].set_ylabel("body rate [deg/s]")
    if sc.attitude is not None:
        for j, lab in enumerate(("phi", "theta", "psi")):
            axes[2].plot(sc.t, np.degrees(sc.attitude[:, j]), label=lab)
        axes[2].set_ylabel("attitude [deg]")
    for ax in axes:
        ax.grid(True, alpha=0.3)
        ax.legend(loc="upper right", fontsize=8, ncol=3)
    axes[-1].set_xlabel("t [s]")
    fig.suptitle(f"{sc.name} ({sc.family}, {sc.source})")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
