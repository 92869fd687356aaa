r"""``washout-gym scenarios``: list, show, import and export aircraft-motion scenarios.

    washout-gym scenarios list [--json] [--split S]
    washout-gym scenarios show NAME [--plot FILE.png]
    washout-gym scenarios import FILE [--into CONFIG [--split S] [--name N] [--family F]]
    washout-gym scenarios export NAME FILE [--dt S] [--as-recording] [--rename N] [--family F]
                                           [--overwrite]
    washout-gym scenarios build            # build / load the whole library (progress)

Common options, before or after the action: ``--config`` (default the shipped
``scenarios.yaml``) and ``--cache-dir`` (default ``$WASHOUT_GYM_CACHE`` or the user cache
folder). The work is in :mod:`washout_gym.train.scenarios.scenario_report` (rows, summaries, plots)
and :mod:`washout_gym.train.scenarios.scenario_files` (import into a config, export).

A library scenario is written as a recording with, e.g.::

    washout-gym scenarios export transport_turn-s3 my_turn.csv \
        --dt 0.1 --digits 7 --as-recording --rename my-turn
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any

from washout_gym.envs.config.env import SCENARIO_SPLITS, SPLITS


def _common(parser: argparse.ArgumentParser, suppress: bool) -> None:
    """``--config`` and ``--cache-dir``; on an action's parser with ``suppress`` (no default),
    so a value given before the action is kept unless repeated after it."""
    config: Any = argparse.SUPPRESS if suppress else "pkg:scenarios.yaml"
    cache: Any = argparse.SUPPRESS if suppress else None
    parser.add_argument("--config", default=config,
                        help="scenario library config (default: the shipped scenarios.yaml)")
    parser.add_argument("--cache-dir", default=cache,
                        help="JSBSim trace cache (default: $WASHOUT_GYM_CACHE or user cache)")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The command's actions (list, show, import, export, build), each with its options, and the
    common options."""
    _common(parser, suppress=False)
    sub = parser.add_subparsers(dest="action", metavar="ACTION")
    sub.required = True
    p = sub.add_parser("list", help="every scenario: name, family, source, split, duration, "
                                    "peaks")
    p.add_argument("--json", action="store_true", help="print a JSON list of objects")
    p.add_argument("--split", default="all", choices=SPLITS)
    _common(p, suppress=True)
    p = sub.add_parser("show", help="summary of one scenario and a time-history plot")
    p.add_argument("name")
    p.add_argument("--plot", default=None, metavar="FILE.png", help="write the plot here")
    _common(p, suppress=True)
    p = sub.add_parser("import", help="validate a recording (CSV / NPZ) and print what was "
                                      "read; with --into, add it to a scenarios config")
    p.add_argument("file")
    p.add_argument("--into", default=None, metavar="CONFIG",
                   help="scenarios config to add the recording to (created if it does not "
                        "exist; its path in the config is relative to the config)")
    p.add_argument("--split", default=None, choices=SCENARIO_SPLITS,
                   help="split of the new entry (with --into; default heldout)")
    p.add_argument("--name", default=None,
                   help="scenario name (default: the file's '# name:' line or its stem)")
    p.add_argument("--family", default=None,
                   help="family (default: the file's '# family:' line, else 'recordings')")
    p.add_argument("--min-duration", type=float, default=None,
                   help="shortest record accepted [s] (default: the config's)")
    _common(p, suppress=True)
    p = sub.add_parser("export", help="write a scenario to CSV or NPZ (an existing FILE only "
                                      "with --overwrite)")
    p.add_argument("name")
    p.add_argument("file")
    p.add_argument("--overwrite", action="store_true",
                   help="replace FILE if it exists (without it, an existing FILE is refused "
                        "and left as it is)")
    p.add_argument("--dt", type=float, default=None, help="resample to this period [s]")
    p.add_argument("--as-recording", action="store_true",
                   help="write it as a user recording (source 'file', family 'recordings')")
    p.add_argument("--digits", type=int, default=17,
                   help="significant digits in a CSV (17, the default, round-trips exactly)")
    p.add_argument("--rename", default=None, dest="new_name", help="name to write into the file")
    p.add_argument("--family", default=None,
                   help="family to write into the file (default: the scenario's, or "
                        "'recordings' with --as-recording)")
    _common(p, suppress=True)
    p = sub.add_parser("build", help="build or load every scenario (shows progress)")
    p.add_argument("--split", default="all", choices=SPLITS)
    _common(p, suppress=True)


def _library(args: argparse.Namespace, include_recordings: bool = True) -> Any:
    from washout_gym.envs.scenarios import ScenarioLibrary

    return ScenarioLibrary.from_config(args.config, cache_dir=args.cache_dir,
                                       include_recordings=include_recordings)


def run(args: argparse.Namespace) -> int:
    """Run the chosen action; its exit status."""
    return int(ACTIONS[args.action](args))


def _list(args: argparse.Namespace) -> int:
    from washout_gym.train.scenarios.scenario_report import format_rows, scenario_row

    lib = _library(args)
    lib.build_all(progress=not args.json, split=args.split)
    rows = [scenario_row(lib, n) for n in lib.names(args.split)]
    print(json.dumps(rows, indent=1) if args.json else format_rows(rows))
    return 0


def _show(args: argparse.Namespace) -> int:
    from washout_gym.train.scenarios.scenario_report import (
        format_summary,
        plot_scenario,
        scenario_row,
    )

    lib = _library(args)
    sc = lib.get(args.name)
    row = scenario_row(lib, args.name)
    print(f"{sc.name}: family {sc.family}, source {sc.source}, split "
          f"{'train (validation)' if row['validation'] else row['split']}")
    print(format_summary(sc))
    if args.plot:
        print(f"plot written to {plot_scenario(sc, Path(args.plot))}")
    return 0


def _import(args: argparse.Namespace) -> int:
    from washout_gym.envs.scenarios import read_recording
    from washout_gym.envs.util.text import quote, show
    from washout_gym.train.scenarios.scenario_files import import_recording
    from washout_gym.train.scenarios.scenario_report import format_summary

    if args.into is not None:
        split = args.split or "heldout"
        res = import_recording(args.file, args.into, split=split, name=args.name,
                               family=args.family)
        sc = res.scenario
        print(f"{show(args.file)}: valid recording")
        print(f"  name {sc.name!r}, family {sc.family!r}, source {sc.source!r}")
        print(format_summary(sc))
        print(f"{'created' if res.created else 'added to'} {show(res.config)}: "
              f"recordings.files entry {quote(res.entry, 1000)}")
        return 0
    if args.split is not None:
        from washout_gym.envs.util.errors import InputError

        raise InputError("--split is the split of the entry --into CONFIG adds; give --into")
    min_dur = args.min_duration
    if min_dur is None:
        min_dur = _library(args, include_recordings=False).min_duration_s
    sc = read_recording(args.file, min_duration_s=min_dur, name=args.name, family=args.family)
    print(f"{show(args.file)}: valid recording")
    print(f"  name {sc.name!r}, family {sc.family!r}, source {sc.source!r}")
    print(format_summary(sc))
    return 0


def _export(args: argparse.Namespace) -> int:
    from washout_gym.envs.util.text import show
    from washout_gym.train.scenarios.scenario_files import export_scenario, export_target

    export_target(args.file, args.overwrite)  # refused before a scenario is built or flown
    lib = _library(args, include_recordings=False)
    sc, out = export_scenario(lib.get(args.name), args.file, dt=args.dt,
                              as_recording=args.as_recording, name=args.new_name,
                              family=args.family, digits=args.digits,
                              overwrite=args.overwrite)
    print(f"{show(args.name)} -> {show(out)} ({sc.n} samples at {sc.dt:g} s)")
    return 0


def _build(args: argparse.Namespace) -> int:
    lib = _library(args)
    t0 = time.perf_counter()
    lib.build_all(progress=True, split=args.split)
    dt = time.perf_counter() - t0
    print(f"built {len(lib.names(args.split))} scenarios in {dt:.2f} s (cache "
          f"{lib.cache.folder}: {lib.cache.misses} flown, {lib.cache.hits} loaded)")
    return 0


ACTIONS = {"list": _list, "show": _show, "import": _import, "export": _export,
           "build": _build}
