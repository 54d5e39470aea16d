"""The Python API against the CLI: the same metrics and telemetry for the same file, checked
overrides, positions, safety reports, and the GIL released while a run flies."""

import csv
import json
import os
import subprocess
import threading
import time

import pytest

import swarmlight as sl

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
BIN = os.environ.get("SWARMLIGHT_BIN", os.path.join(ROOT, "target", "release", "swarmlight"))
HEXAGON = os.path.join(ROOT, "assets", "scenarios", "hexagon_line.toml")
LATTICE = os.path.join(ROOT, "assets", "scenarios", "lattice_10k.toml")
FIRST_SHOW = os.path.join(ROOT, "assets", "shows", "first_show.toml")
# Wall-clock fields: the only ones two runs of the same file may differ in.
WALL = {"wall_s", "drone_steps_per_s", "timings"}


def cli_run(path, out, *extra):
    subprocess.run([BIN, "run", path, "--out", str(out), "--quiet", *extra], check=True,
                   capture_output=True)
    with open(out / "metrics.json") as f:
        metrics = json.load(f)
    with open(out / "telemetry.csv") as f:
        rows = list(csv.reader(f))
    return metrics, rows


def test_a_run_equals_the_cli_bit_for_bit(tmp_path):
    want, rows = cli_run(HEXAGON, tmp_path / "cli", "--backend", "cpu")
    got = sl.run(HEXAGON, backend="cpu", progress=False)
    for k in set(want) | set(got.metrics):
        if k not in WALL:
            assert got.metrics.get(k) == want.get(k), k
    # Telemetry: the CLI's columns, and its values as written (the CSV's digits).
    header, body = rows[0], rows[1:]
    assert list(got.telemetry) == header
    for j, name in enumerate(header):
        col = got.telemetry[name]
        assert len(col) == len(body)
        assert all(float(r[j]) == x or (r[j] == "NaN" and x != x) for r, x in zip(body, col)), name


def test_overrides_are_checked_like_the_file():
    sc = sl.Scenario.from_toml(HEXAGON)
    assert sl.run(sc.with_(**{"sim.duration_s": 5.0}), progress=False).metrics["sim_time_s"] == 5.0
    with pytest.raises(sl.ConfigError, match=r"controller\.k1.*> 0"):
        sc.with_(**{"controller.k1": -0.5})
    with pytest.raises(sl.ConfigError, match=r"unknown field `k9`"):
        sc.with_(**{"controller.k9": 1.0})
    # A value of the wrong type names its dotted key and says it was set here.
    with pytest.raises(sl.ConfigError, match=r"`controller\.k1`: invalid type.*set by with_\(controller\.k1=\.\.\.\)"):
        sc.with_(**{"controller.k1": "x"})


def test_from_dict_flies_as_the_file():
    d = {
        "name": "pair", "sim": {"duration_s": 4.0},
        "vehicle": {"kind": "multirotor"}, "controller": {"kind": "ph"},
        "graph": {"kind": "complete"},
        "leader": {"kind": "hold", "position": [0.0, 0.0, 20.0]},
        "formation": {"kind": "ring", "count": 4, "radius_m": 5.0},
        "initial": {"position_error_m": 1.0},
    }
    r = sl.run(sl.Scenario.from_dict(d), progress=False, keep_positions=True)
    assert r.metrics["drones"] == 4
    assert r.positions.shape == (len(r.telemetry["time_s"]), 4, 3)


def test_positions_have_the_telemetry_instants():
    r = sl.run(HEXAGON, duration=10.0, progress=False, keep_positions=True)
    n = len(r.telemetry["time_s"])
    assert r.positions.shape == (n, 7, 3)
    assert list(r.times) == pytest.approx(list(r.telemetry["time_s"]), abs=1e-9)
    # The leader flies along x at 20 m/s: the centroid moves 20 m/s x 10 s.
    c0, c1 = r.positions[0].mean(axis=0), r.positions[-1].mean(axis=0)
    assert abs((c1 - c0)[0] - 200.0) < 5.0


def test_an_unsafe_show_reports_or_raises(tmp_path):
    sc = sl.Scenario.from_toml(FIRST_SHOW).with_(**{"limits.ceiling_m": 80.0})
    res = sl.validate(sc)
    assert not res.ok
    assert [i["name"] for i in res.reports[0].failures()] == ["altitude ceiling (m)"]
    with pytest.raises(sl.UnsafeShow, match="altitude ceiling"):
        sl.validate(sc, raise_unsafe=True)
    assert sl.validate(FIRST_SHOW).ok


def test_a_show_flies_with_both_reports():
    res = sl.show(FIRST_SHOW, progress=False)
    assert [r.source for r in res.reports] == ["plan", "flight"]
    assert res.metrics["drones"] == 64
    assert res.to_dict()["reports"][1]["source"] == "flight"


def test_the_gil_is_released_while_a_run_flies():
    ticks = []
    stop = threading.Event()

    def count():
        while not stop.is_set():
            ticks.append(time.perf_counter())
            time.sleep(0.001)

    t = threading.Thread(target=count)
    t.start()
    t0 = time.perf_counter()
    sl.run(LATTICE, duration=5.0, progress=False)
    t1 = time.perf_counter()
    stop.set()
    t.join()
    during = [x for x in ticks if t0 < x < t1]
    # The run takes ~1 s; a thread blocked on the GIL would not tick until it ends.
    assert t1 - t0 > 0.2
    assert len(during) > 0.3 * (t1 - t0) / 0.001, (len(during), t1 - t0)


def test_errors_carry_the_cli_message(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text(open(HEXAGON).read().replace("k1 = 0.08", "k1 = \"fast\""))
    with pytest.raises(sl.ConfigError, match=r"bad\.toml"):
        sl.run(str(bad), progress=False)
    with pytest.raises(ValueError, match="backend"):
        sl.run(HEXAGON, backend="quantum", progress=False)


def test_a_sweep_of_four_points_equals_the_cli_sweep(tmp_path):
    params = {"controller.k1": [0.08, 0.3], "sim.duration_s": [20.0, 30.0]}
    rows = sl.sweep(HEXAGON, params=params, out=tmp_path / "py", workers=2)
    assert len(rows) == 4 and not rows.failed
    sweep_file = tmp_path / "sweep.toml"
    sweep_file.write_text(
        f'name = "cli"\nbase = "{HEXAGON}"\n\n[parameters]\n'
        '"controller.k1" = [0.08, 0.3]\n"sim.duration_s" = [20.0, 30.0]\n'
    )
    subprocess.run([BIN, "sweep", str(sweep_file), "--out", str(tmp_path / "cli"), "--jobs", "2"],
                   check=True, capture_output=True)
    for row in rows:
        with open(tmp_path / "cli" / "runs" / f"{row['index']:05d}" / "result.json") as f:
            want = json.load(f)
        assert row["controller.k1"] == dict(want["entry"]["params"])["controller.k1"]
        for k, v in want.items():
            if k not in ("entry", "wall_s"):
                assert row[k] == v, (row["index"], k)
    assert len(rows.points) == 4


def test_ctrl_c_stops_a_run_cleanly():
    import _thread

    timer = threading.Timer(0.3, _thread.interrupt_main)
    timer.start()
    t0 = time.perf_counter()
    with pytest.raises(KeyboardInterrupt):
        sl.run(LATTICE, duration=60.0, progress=False)
    # Stopped at a telemetry instant (every 0.2 s of show time), not at the end (~8 s).
    assert time.perf_counter() - t0 < 3.0
    # And the next run goes on as usual.
    assert sl.run(HEXAGON, duration=2.0, progress=False).metrics["sim_time_s"] == 2.0


def test_compare_gives_a_row_per_controller_and_gain_set(tmp_path):
    rows = sl.compare(out=tmp_path / "cmp", quick=True, seeds=[1], sizes=[7])
    assert [(r["gain_set"], r["controller"]) for r in rows] == [
        (g, c) for g in ("seed", "tuned") for c in ("ph", "cb", "dmpc")
    ]
    seed_ph = rows[0]
    assert seed_ph["k1"] == 0.08 and seed_ph["t5_s"] > 0
    with open(tmp_path / "cmp" / "comparison.json") as f:
        assert json.load(f)["gain_sets"][0][1][0]["summary"]["t5_s"]["median"] == seed_ph["t5_s"]


def test_the_verdict_over_seeds(tmp_path):
    windy = sl.Scenario.from_toml(FIRST_SHOW).with_(
        **{"wind.mean_mps": [6.0, 2.0, 0.0], "wind.turbulence": "light"})
    res = sl.show(windy, seeds=3, workers=2, progress=False)
    v = res.verdict
    assert v["seeds"] == 3 and len(v["flights"]) == 3
    assert v["closest_min_m"] <= v["closest_median_m"]
    assert res.ok == (v["failed"] == 0 and res.reports[0].ok)
    # auto for 64 drones: the CPU on any machine (below AUTO_GPU_MIN_DRONES), one a worker.
    assert v["backend"] == "cpu-serial" and v["adapter"] is None
    with pytest.raises(ValueError, match="allowed: auto, cpu, cpu-serial, gpu"):
        sl.show(windy, seeds=2, backend="cuda", progress=False)


def test_frames_are_pngs_or_one_array(tmp_path):
    r = sl.run(HEXAGON, duration=4.0, progress=False)
    try:
        paths = r.frames(out=tmp_path / "f", fps=1.0, size="320x180")
    except sl.BackendError as e:
        if "adapter" in str(e) and not os.environ.get("SWARMLIGHT_REQUIRE_GPU"):
            pytest.skip(f"no GPU adapter: {e}")
        raise
    assert [os.path.basename(p) for p in paths] == [f"frame_{k:05d}.png" for k in range(5)]
    img = r.frames(out=tmp_path / "g", fps=1.0, size="320x180", at=2.0)
    assert img.shape == (180, 320, 3) and img.dtype.name == "uint8"
    assert img.max() > 120, "the lights are drawn"


LAKESIDE = os.path.join(ROOT, "assets", "sites", "lakeside.toml")


def test_the_site_and_world_flags_go_through_the_cli_pipeline(tmp_path):
    # The Orlando case from Python: turned 7° on the lakeside site, the audience check fails
    # (its name as the CLI's report gives it); as drawn it passes.
    site7 = tmp_path / "site7.toml"
    site7.write_text(open(LAKESIDE).read().replace("heading_deg = 0.0 ", "heading_deg = 7.0 "))
    turned = sl.validate(FIRST_SHOW, site=str(site7))
    names = [i["name"] for i in turned.reports[0].failures()]
    assert names == ["distance from the audience (m)"], names
    assert sl.validate(FIRST_SHOW, site=LAKESIDE).ok
    assert turned.plan["site"] == "lakeside"
    # The same report as `swarmlight validate --site ... --out`.
    subprocess.run([BIN, "validate", FIRST_SHOW, "--site", str(site7), "--out",
                    str(tmp_path / "cli")], capture_output=True)
    with open(tmp_path / "cli" / "safety.json") as f:
        assert json.load(f)[0] == turned.reports[0].to_dict()
    with pytest.raises(sl.ConfigError, match="turbulence"):
        sl.validate(FIRST_SHOW, turbulence="gale")


def test_a_skyc_opens_by_path_as_in_the_cli(tmp_path):
    subprocess.run([BIN, "validate", FIRST_SHOW, "--skyc", "--out", str(tmp_path)], check=True,
                   capture_output=True)
    skyc = str(tmp_path / "show.skyc")
    res = sl.validate(skyc)
    assert res.plan["drones"] == 64
    # The same report as `swarmlight validate show.skyc` (the round trip's Bézier fit may
    # bring the closest pair a hair under 3 m: whatever it finds, both find it).
    subprocess.run([BIN, "validate", skyc, "--out", str(tmp_path / "again")],
                   capture_output=True)
    with open(tmp_path / "again" / "safety.json") as f:
        assert json.load(f)[0] == res.reports[0].to_dict()


def test_the_envelope_equals_the_cli_envelope(tmp_path):
    args = ["--site", LAKESIDE, "--wind-at", "10", "--turbulence", "light", "--seeds", "2",
            "--from", "135", "--speeds", "8:14:2", "--backend", "cpu", "--quiet"]
    subprocess.run([BIN, "envelope", FIRST_SHOW, *args, "--out", str(tmp_path / "cli")],
                   check=True, capture_output=True)
    with open(tmp_path / "cli" / "envelope.json") as f:
        want = json.load(f)
    got = sl.envelope(FIRST_SHOW, seeds=2, speeds=(8, 14, 2), from_deg=135, backend="cpu",
                      out=tmp_path / "py", site=LAKESIDE, wind_at=10, turbulence="light")
    assert got["directions"] == want["directions"]
    d = got["directions"][0]
    assert d["highest_holding_mps"] is not None and d["first_failing_mps"] is not None
    for f in ("envelope.json", "envelope.md", "envelope.png", "site.png"):
        assert os.path.exists(os.path.join(got["folder"], f)), f
    with pytest.raises(sl.ConfigError, match="--wind"):
        sl.envelope(FIRST_SHOW, wind=[8.0, 0.0, 0.0])
    with pytest.raises(sl.ConfigError, match="--seeds"):
        sl.envelope(FIRST_SHOW, seeds=0)
