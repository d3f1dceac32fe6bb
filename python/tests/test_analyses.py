"""Table 1, stability, cycle, bifurcation and sweep through Python equal the CLI's files."""

import csv
import json

import numpy as np
import pytest

import squeal

CASE4 = "scenes/paper/case4.toml"


def cell(s):
    """A table1.csv cell as squeal.table() gives it."""
    if s == "":
        return None
    try:
        return int(s)
    except ValueError:
        return float(s)


def test_table_equals_table1_csv(cli, tmp_path):
    cli("table", "--out", tmp_path)
    with open(tmp_path / "table1.csv", newline="") as f:
        rows = [{k: cell(v) for k, v in r.items()} for r in csv.DictReader(f)]
    got = squeal.table()
    assert got == rows
    assert [r["case"] for r in got] == [1, 2, 3, 4]
    # Columns as the file names them, every reproduced value a float.
    assert list(got[0]) == list(rows[0])
    assert isinstance(got[3]["leading_pp"], float)


def test_stability_equals_stability_json(cli, tmp_path):
    cli("stability", CASE4, "--out", tmp_path)
    file = json.load(open(tmp_path / "stability.json"))
    st = squeal.Scene.load(CASE4).stability()
    assert st.report == file
    modes = file["analysis"]["modes"]
    assert np.array_equal(st.growth_rates, [m["growth_rate"] for m in modes])
    assert np.array_equal(st.frequencies_hz, [m["frequency_hz"] for m in modes])
    assert np.array_equal(st.damping_ratios, [m["damping_ratio"] for m in modes])
    assert np.array_equal(st.eigenvalues.real, st.growth_rates)
    assert np.allclose(st.eigenvalues.imag, 2 * np.pi * st.frequencies_hz, rtol=1e-15, atol=0)
    assert st.eigenvalues.dtype == np.complex128
    shapes = np.array([[complex(*c) for c in m["shape"]] for m in modes])
    assert np.array_equal(st.mode_shapes, shapes)
    assert st.mode_shapes.shape == (len(modes), len(st.coordinates))
    assert st.verdict == "unstable" and st.mechanism == "mode-coupling"
    assert st.mu == file["analysis"]["mu"]
    # Case 4 flutters: a pair of modes with equal frequency, growth rates +- sigma.
    assert st.growth_rates.max() > 0 and st.loci is None


def test_loci_equal_stability_json_with_mu(cli, tmp_path):
    cli("stability", CASE4, "--mu", "0.2:0.5:0.05", "--out", tmp_path)
    file = json.load(open(tmp_path / "stability.json"))
    st = squeal.Scene.load(CASE4).stability(mu="0.2:0.5:0.05")
    assert st.report == file
    assert st.loci == file["loci"]
    st2 = squeal.Scene.load(CASE4).stability(mu=np.arange(0.2, 0.5001, 0.05))
    assert len(st2.loci["points"]) == len(file["loci"]["points"])


def test_stability_with_set_records_the_overrides(cli, tmp_path):
    cli("stability", CASE4, "--set", "friction.mu=0.2", "--out", tmp_path)
    file = json.load(open(tmp_path / "stability.json"))
    st = squeal.Scene.load(CASE4).set("friction.mu", 0.2).stability()
    assert st.report == file and file["overrides"] == {"friction.mu": 0.2}


def drop_wall(report):
    """A report without its wall-clock fields (the only fields that vary between runs)."""
    if isinstance(report, dict):
        return {k: drop_wall(v) for k, v in report.items() if "wall" not in k}
    if isinstance(report, list):
        return [drop_wall(v) for v in report]
    return report


def assert_columns_equal(table, path):
    """An analysis' `table` equals the CSV at `path`: its columns in order, numbers exactly
    (an empty cell is NaN), text as written."""
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    assert list(table) == list(rows[0])
    for k, col in table.items():
        want = [r[k] for r in rows]
        if isinstance(col, np.ndarray):
            got = [("" if np.isnan(x) else x) for x in col]
            assert got == [("" if w == "" else float(w)) for w in want], k
        else:
            assert col == want, k


def test_sweep_equals_sweep_csv_and_json(cli, tmp_path):
    cli("sweep", CASE4, "--set", "friction.mu=0.3,0.39", "--set", "t_end=0.002",
        "--jobs", "2", "--out", tmp_path)
    res = squeal.Scene.load(CASE4).sweep({"friction.mu": [0.3, 0.39], "t_end": 0.002}, jobs=2)
    assert res.kind == "sweep"
    assert drop_wall(res.report) == drop_wall(json.load(open(tmp_path / "sweep.json")))
    assert_columns_equal(res.table, tmp_path / "sweep.csv")


def test_cycle_equals_cycle_json(cli, tmp_path):
    scene = "scenes/cycle/case4-c30.toml"
    cli("cycle", scene, "--out", tmp_path)
    res = squeal.Scene.load(scene).cycle()
    assert res.kind == "cycle"
    assert drop_wall(res.report) == drop_wall(json.load(open(tmp_path / "cycle.json")))
    assert res.report["stability"] == "stable"
    # One period, as cycle.csv holds it (t, the state, the contact forces).
    assert_columns_equal(res.table, tmp_path / "cycle.csv")
    assert res.table["t"][-1] < res.report["period_s"] <= res.table["t"][-1] + res.report["csv_dt_s"] * 1.000001


def test_bifurcation_equals_the_cli_files(cli, tmp_path):
    scene = "scenes/cycle/case4-c30.toml"
    cli("bifurcation", scene, "--param", "friction.mu=0.1:0.3:0.1", "--jobs", "2",
        "--out", tmp_path, check=False)
    res = squeal.Scene.load(scene).bifurcation("friction.mu", "0.1:0.3:0.1", jobs=2)
    assert drop_wall(res.report) == drop_wall(json.load(open(tmp_path / "bifurcation.json")))
    assert_columns_equal(res.table, tmp_path / "bifurcation.csv")
    with pytest.raises(squeal.SceneError, match="both the parameter"):
        squeal.Scene.load(scene).set("friction.mu", 0.2).bifurcation("friction.mu", [0.1, 0.2])
