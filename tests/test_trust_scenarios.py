"""One validation for every way a scenario enters (envs/scenarios/validation.py): code,
CSV, column NPZ, scenario NPZ, cache; plausibility limits that catch mislabelled units, each
overridable only explicitly and named in the error; bounded reading of recordings."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
import time
import zipfile
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from washout_gym.envs.scenarios import Scenario, ScenarioCache, read_recording
from washout_gym.envs.scenarios import record as record_mod
from washout_gym.envs.scenarios.validation import ImplausibleScenario
from washout_gym.envs.util.errors import ScenarioError
from washout_gym.envs.util.reading import read_limits
from washout_gym.envs.util.units import DEG, FT, G0

N = 400
DT = 0.1
HEADER = "t_s,fx_m_s2,fy_m_s2,fz_m_s2,p_rad_s,q_rad_s,r_rad_s"


def arrays(n: int = N, dt: float = DT) -> dict[str, np.ndarray]:
    t = np.arange(n) * dt
    f = np.column_stack([0.5 * np.sin(0.3 * t), 0.1 * np.cos(0.2 * t), -G0 + 0.3 * np.sin(t)])
    w = np.column_stack([0.02 * np.sin(0.5 * t), 0.01 * np.cos(0.4 * t), 0.005 * np.ones(n)])
    return {"t": t, "f": f, "w": w}


def write_csv(path: Path, a: dict[str, np.ndarray], header: str = HEADER, pre: str = "",
              fscale: float = 1.0, wscale: float = 1.0, tscale: float = 1.0) -> Path:
    rows = [",".join(f"{v:.9g}" for v in (a["t"][i] * tscale, *(a["f"][i] * fscale),
                                          *(a["w"][i] * wscale))) for i in range(len(a["t"]))]
    path.write_text(pre + header + "\n" + "\n".join(rows) + "\n", encoding="utf-8")
    return path


def test_a_plausible_recording_reads(tmp_path: Path) -> None:
    sc = read_recording(write_csv(tmp_path / "ok.csv", arrays()))
    assert sc.n == N


@pytest.mark.parametrize("label, kw, check", [
    # ft/s² labelled m/s²: 3.3 g all the time
    ("ft_as_m", {"fscale": 1 / FT}, "median_specific_force_g"),
    # deg/s labelled rad/s, well below the 10 rad/s peak limit (moderate rates)
    ("deg_as_rad", {"wscale": 5 / DEG}, "rms_rate_rad_s"),
    # ms labelled s: dt = 100 s
    ("ms_as_s", {"tscale": 1000.0}, "dt_s"),
])
def test_mislabelled_units_are_caught(tmp_path: Path, label: str, kw: dict[str, Any],
                                      check: str) -> None:
    p = write_csv(tmp_path / f"{label}.csv", arrays(), **kw)
    with pytest.raises(ImplausibleScenario, match=check) as info:
        read_recording(p)
    msg = str(info.value)
    assert f"{label}.csv" in msg and "plausibility" in msg and info.value.check == check
    assert "np.float64" not in msg
    # the same file passes when the flight really is like that, said explicitly
    allow = {"median_specific_force_g": [0.5, 4.0], "rms_rate_rad_s": 100.0,
             "peak_rate_rad_s": 100.0, "dt_s": [1e-4, 200.0], "duration_s": 1e6}
    sc = read_recording(p, plausibility=allow)
    assert sc.params["plausibility"]["median_specific_force_g"] == [0.5, 4.0]


def _scenario_npz(path: Path, a: dict[str, np.ndarray], params: dict[str, Any]) -> Path:
    """A scenario NPZ as :meth:`Scenario.to_npz` writes it (digest included), with ``params``
    that the constructor would refuse: a file someone else wrote."""
    from types import SimpleNamespace

    fields = {"name": "bad-allowance", "family": "recordings", "source": "file",
              "params": params, "t": a["t"], "specific_force": a["f"],
              "angular_rate": a["w"], "angular_accel": None, "attitude": None}
    meta = {"format": record_mod.NPZ_FORMAT, **{k: fields[k] for k in
                                               ("name", "family", "source", "params")},
            "digest": Scenario.digest(SimpleNamespace(**fields))}  # type: ignore[arg-type]
    np.savez(path, t=a["t"], specific_force=a["f"], angular_rate=a["w"],
             meta=np.array(json.dumps(meta, sort_keys=True)))
    return path


@pytest.mark.parametrize("key, value, want", [
    # before: accepted silently (a regular time base never meets a gap; the range admits
    # any sample period), or refused later with a check no flight passes ("beyond +--5")
    ("gap_s", -1.0, "> 0"),
    ("peak_rate_rad_s", -5, "> 0"),
    ("duration_s", 0, "> 0"),
    ("attitude_consistency", -0.1, "> 0"),
    ("dt_s", [-1.0, 0.5], "0 <= low <= high"),
    ("median_specific_force_g", [-1, 2.5], "0 <= low <= high"),
    ("median_specific_force_g", [2.5, 0.5], "0 <= low <= high"),  # reversed
])
def test_negative_or_reversed_allowances_are_refused(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], key: str, value: Any,
        want: str) -> None:
    from washout_gym.train.commands.cli import main

    allow = {"plausibility": {key: value}}
    csv = write_csv(tmp_path / "neg.csv", arrays(),
                    pre=f"# name: neg-allowance\n# params: {json.dumps(allow)}\n")
    npz = _scenario_npz(tmp_path / "neg.npz", arrays(), allow)
    shown = json.dumps(value).replace('"', "'")
    for f in (csv, npz):
        assert main(["scenarios", "import", str(f)]) == 2
        err = capsys.readouterr().err
        assert "Traceback" not in err
        for needle in (str(f), f"['plausibility'][{key!r}]", f"value {shown} is not allowed",
                       want, "the default is"):
            assert needle in err, err
    out = tmp_path / "eval"  # evaluate --recordings reads through the same check
    assert main(["evaluate", "--agents", "reference", "--recordings", str(csv), "--output",
                 str(out), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert str(csv) in err and key in err and "is not allowed" in err
    assert not (out / "results.csv").exists()
    with pytest.raises(ScenarioError, match="is not allowed"):  # and the caller's own
        read_recording(write_csv(tmp_path / "ok.csv", arrays()), plausibility={key: value})


def test_signed_and_zero_floor_allowances_still_read(tmp_path: Path) -> None:
    # mean_fz_g is a signed limit (above 0 for inverted flight); a range may start at 0
    for allow in ({"mean_fz_g": 1.0}, {"mean_fz_g": -0.9},
                  {"median_specific_force_g": [0.0, 10.0]}, {"dt_s": [0.0, 1.0]}):
        sc = read_recording(write_csv(tmp_path / "ok.csv", arrays()), plausibility=allow)
        assert sc.params["plausibility"] == allow


def test_gravity_removed_with_a_bias_and_angles_in_degrees(tmp_path: Path) -> None:
    a = arrays()
    a["f"][:, 2] = -0.25 * G0 + 0.3 * np.sin(a["t"])  # gravity removed, -0.25 g bias
    with pytest.raises(ScenarioError, match="median_specific_force_g.*gravity removed"):
        read_recording(write_csv(tmp_path / "nog.csv", a))
    a = arrays()
    header = HEADER + ",phi_rad,theta_rad,psi_rad"
    # a constant angle is any real angle (periodic): 30 rad is read wrapped, as the bank
    # angle it is; only an attitude that moves can show degrees labelled rad (below)
    rows = [f"{a['t'][i]:.3f},0,0,{-G0},0,0,0,30,0,0" for i in range(N)]  # phi = 30 "rad"
    (tmp_path / "phi.csv").write_text(header + "\n" + "\n".join(rows) + "\n")
    assert read_recording(tmp_path / "phi.csv").attitude[0, 0] == pytest.approx(30 - 10 * np.pi)
    # attitude in degrees labelled rad, small enough for the range checks: the body rates
    # disagree with it
    phi = 1.0 + 0.5 * np.sin(0.2 * a["t"])  # degrees
    p_true = np.gradient(np.radians(phi), a["t"])
    rows = [f"{a['t'][i]:.3f},0,0,{-G0},{p_true[i]:.9g},0,0,{phi[i]:.9g},0,0"
            for i in range(N)]
    (tmp_path / "att.csv").write_text(header + "\n" + "\n".join(rows) + "\n")
    with pytest.raises(ScenarioError, match="attitude_consistency"):
        read_recording(tmp_path / "att.csv")


def test_scenario_npz_passes_the_same_checks(tmp_path: Path, monkeypatch) -> None:
    a = arrays()
    good = Scenario("s", "f", "file", a["t"], a["f"], a["w"])
    # files written while the checks are bypassed (as an older washout-gym or another tool
    # could): a 2-sample record, a z-up record, 500 m/s² and 20 rad/s
    monkeypatch.setattr(record_mod, "check_plausible", lambda *args, **kw: None)
    two = good.replace(t=a["t"][:2], specific_force=a["f"][:2], angular_rate=a["w"][:2])
    zup = good.replace(specific_force=-a["f"])
    big = good.replace(specific_force=a["f"] * 0 + [0, 0, -500.0],
                       angular_rate=a["w"] * 0 + [20.0, 0, 0])
    paths = {k: v.to_npz(tmp_path / f"{k}.npz") for k, v in
             (("two", two), ("zup", zup), ("big", big))}
    monkeypatch.undo()
    with pytest.raises(ScenarioError, match="too short"):
        read_recording(paths["two"])
    with pytest.raises(ScenarioError, match="zup.npz.*mean_fz_g"):
        read_recording(paths["zup"])
    with pytest.raises(ScenarioError, match="big.npz.*peak_specific_force_g"):
        Scenario.from_npz(paths["big"])
    with read_limits(samples=100), pytest.raises(ScenarioError, match="entry .* samples"):
        Scenario.from_npz(good.to_npz(tmp_path / "long.npz"))
    # and code cannot construct them either
    with pytest.raises(ImplausibleScenario, match="peak_rate_rad_s"):
        good.replace(angular_rate=a["w"] * 0 + [20.0, 0, 0])


def test_npz_members_checked_before_reading(tmp_path: Path) -> None:
    a = arrays()
    cols = {"t_s": a["t"], "fx_m_s2": a["f"][:, 0], "fy_m_s2": a["f"][:, 1],
            "fz_m_s2": a["f"][:, 2], "p_rad_s": a["w"][:, 0], "q_rad_s": a["w"][:, 1],
            "r_rad_s": a["w"][:, 2]}
    np.savez(tmp_path / "ok.npz", **cols)
    read_recording(tmp_path / "ok.npz")
    # a member whose declared size is 4 GB is refused at once, before any decompression
    bomb = tmp_path / "bomb.npz"
    data = bytearray((tmp_path / "ok.npz").read_bytes())
    cd = data.rfind(b"PK\x01\x02")  # the last central-directory entry
    data[cd + 24:cd + 28] = (0xFFFF0000).to_bytes(4, "little")
    bomb.write_bytes(bytes(data))
    t0 = time.perf_counter()
    with pytest.raises(ScenarioError, match=r"bomb\.npz.*declares 4294901760 bytes"):
        read_recording(bomb)
    assert time.perf_counter() - t0 < 2.0
    # wrong member name: refused by name before reading
    np.savez(tmp_path / "name.npz", **cols, evil=np.zeros(3))
    with pytest.raises(ScenarioError, match="unknown column 'evil'"):
        read_recording(tmp_path / "name.npz")
    # complex columns are not silently made real; object arrays are named as such
    np.savez(tmp_path / "cplx.npz", **{**cols, "fx_m_s2": cols["fx_m_s2"] + 1j})
    with pytest.raises(ScenarioError, match=r"'fx_m_s2' holds complex numbers"):
        read_recording(tmp_path / "cplx.npz")
    np.savez(tmp_path / "obj.npz", **{**cols, "fy_m_s2": np.array([None] * N, dtype=object)},
             allow_pickle=True)
    with pytest.raises(ScenarioError, match=r"'fy_m_s2' holds Python objects.*pickle"):
        read_recording(tmp_path / "obj.npz")


def test_csv_rough_edges(tmp_path: Path) -> None:
    a = arrays()
    # a UTF-8 byte-order mark (Excel) is fine
    p = write_csv(tmp_path / "bom.csv", a)
    p.write_bytes(b"\xef\xbb\xbf" + p.read_bytes())
    assert read_recording(p).n == N
    # a comment after the header is a comment, not a truncated row
    text = write_csv(tmp_path / "c.csv", a).read_text().splitlines()
    text.insert(5, "# a note in the middle")
    (tmp_path / "c.csv").write_text("\n".join(text) + "\n")
    assert read_recording(tmp_path / "c.csv").n == N
    # metadata after the header is an error (it would silently not apply)
    text.insert(7, "# name: late")
    (tmp_path / "late.csv").write_text("\n".join(text) + "\n")
    with pytest.raises(ScenarioError, match=r"line 8: metadata line '# name:' after the header"):
        read_recording(tmp_path / "late.csv")
    # a name with an ANSI escape sequence is refused, not printed into the terminal
    p = write_csv(tmp_path / "ansi.csv", a, pre="# name: \x1b[31mred\x1b[0m\n")
    with pytest.raises(ScenarioError, match=r"control character.*\\x1b"):
        read_recording(p)
    # a duplicate key in '# params:' is an error, not "the last one wins"
    p = write_csv(tmp_path / "dup.csv", a, pre='# params: {"a": 1, "a": 2}\n')
    with pytest.raises(ScenarioError, match="duplicate key 'a'"):
        read_recording(p)
    # params nested 100,000 deep: a clear error, no RecursionError
    p = write_csv(tmp_path / "deep.csv", a, pre="# params: " + '{"a": ' * 100_000 + "1" +
                  "}" * 100_000 + "\n")
    with read_limits(line_chars=10**6), pytest.raises(ScenarioError, match="nested more"):
        read_recording(p)


def test_huge_lines_and_files_stop_early(tmp_path: Path) -> None:
    p = tmp_path / "wide.csv"
    with open(p, "w", encoding="utf-8") as fh:
        fh.write("t_s" + ",fx_m_s2" * 2_000_000 + "\n")  # a 16 MB header line
    t0 = time.perf_counter()
    with pytest.raises(ScenarioError, match=r"line 1 is longer than the 100000 characters"):
        read_recording(p)
    assert time.perf_counter() - t0 < 2.0
    with read_limits(file_bytes=1000), pytest.raises(ScenarioError, match="file_bytes"):
        read_recording(write_csv(tmp_path / "big.csv", arrays()))
    # what an error quotes is cut short
    p = tmp_path / "col.csv"
    p.write_text("t_s,fx_" + "x" * 50_000 + "\n0,1\n")
    with pytest.raises(ScenarioError) as info:
        read_recording(p)
    assert len(str(info.value)) < 1000


def test_cache_entries_pass_the_checks(tmp_path: Path, monkeypatch) -> None:
    a = arrays()
    cache = ScenarioCache(tmp_path)
    made = Scenario("x", "f", "jsbsim", a["t"], a["f"], a["w"])
    sc = cache.get_or_make("x", {"k": 1}, lambda: made)
    entry = next((tmp_path / "scenarios").glob("x-*.npz"))
    # an entry that no longer passes (written bypassing the checks) is regenerated
    monkeypatch.setattr(record_mod, "check_plausible", lambda *args, **kw: None)
    sc.replace(specific_force=-a["f"]).to_npz(entry)
    monkeypatch.undo()
    with pytest.warns(UserWarning, match="damaged entry regenerated.*mean_fz_g"):
        again = ScenarioCache(tmp_path).get_or_make("x", {"k": 1}, lambda: made)
    assert again.specific_force[0, 2] < 0


MAKER = textwrap.dedent("""
    import sys, time
    from pathlib import Path
    import numpy as np
    from washout_gym.envs.scenarios import Scenario, ScenarioCache
    root, log = Path(sys.argv[1]), Path(sys.argv[2])
    def make():
        with open(log, "a") as fh:
            fh.write("flown\\n")
        time.sleep(1.5)
        t = np.arange(300) * 0.1
        f = np.tile([0.0, 0.0, -9.80665], (300, 1))
        return Scenario("slow", "fam", "jsbsim", t, f, np.zeros((300, 3)))
    cache = ScenarioCache(root)
    cache.get_or_make("slow", {"k": 7}, make)
    print(cache.hits, cache.misses)
""")


def test_two_concurrent_builds_fly_each_scenario_once(tmp_path: Path) -> None:
    script = tmp_path / "maker.py"
    script.write_text(MAKER)
    log = tmp_path / "flown.log"
    procs = [subprocess.Popen([sys.executable, str(script), str(tmp_path / "c"), str(log)],
                              stdout=subprocess.PIPE, text=True) for _ in range(2)]
    outs = [p.communicate(timeout=120)[0].split() for p in procs]
    assert all(p.returncode == 0 for p in procs)
    assert log.read_text().count("flown") == 1
    assert sorted(outs) == [["0", "1"], ["1", "0"]]


def test_params_are_bounded_json(tmp_path: Path) -> None:
    a = arrays()
    deep: dict[str, Any] = {}
    node = deep
    for _ in range(5000):
        node["a"] = {}
        node = node["a"]
    with pytest.raises(ScenarioError, match="nested more than"):
        Scenario("x", "f", "file", a["t"], a["f"], a["w"], params=deep)
    with pytest.raises(ScenarioError, match="JSON-compatible"):
        Scenario("x", "f", "file", a["t"], a["f"], a["w"], params={"x": float("nan")})
    with pytest.raises(ScenarioError, match="unknown check 'median_force'"):
        Scenario("x", "f", "file", a["t"], a["f"], a["w"],
                 params={"plausibility": {"median_force": 1}})
    p = tmp_path / "s.npz"
    Scenario("x", "f", "file", a["t"], a["f"], a["w"], params={"n": 1}).to_npz(p)
    with zipfile.ZipFile(p) as zf:
        meta = json.loads(str(np.load(zf.open("meta.npy"))))
    assert meta["params"] == {"n": 1}
