"""A run through Python equals `squeal run`: the arrays equal timeseries.csv exactly and the
summary equals summary.json (but for wall_s), with and without `set` overrides."""

import csv
import json
import threading
import tomllib

import numpy as np
import pytest

import squeal

CASE4 = "scenes/paper/case4.toml"


def read_timeseries(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    header, body = rows[0], rows[1:]
    # float() reads the shortest round-trip text back to the same double.
    cols = np.array([[float(x) for x in r] for r in body]).T
    return dict(zip(header, cols))


def without_wall(summary):
    return {k: v for k, v in summary.items() if k != "wall_s"}


def check_equal(result, out):
    ts = read_timeseries(out / "timeseries.csv")
    assert list(ts) == ["t", *result.states, *result.forces]
    assert np.array_equal(result.t, ts["t"])
    for name, col in {**result.states, **result.forces}.items():
        assert result_dtype_ok(col)
        assert np.array_equal(col, ts[name]), name
    with open(out / "summary.json") as f:
        file = json.load(f)
    assert without_wall(result.summary) == without_wall(file)
    assert result.summary["wall_s"] > 0


def result_dtype_ok(a):
    return isinstance(a, np.ndarray) and a.dtype == np.float64 and a.ndim == 1


@pytest.mark.parametrize("backend", ["ode", "engine"])
def test_run_equals_the_cli_files(cli, tmp_path, backend):
    cli("run", CASE4, "--backend", backend, "--out", tmp_path)
    r = squeal.Scene.load(CASE4).run(backend=backend)
    assert r.backend == backend
    assert len(r.t) == 10001
    check_equal(r, tmp_path)


def test_set_equals_cli_set(cli, tmp_path):
    cli("run", CASE4, "--set", "friction.mu=0.3", "--set", "t_end=0.002", "--out", tmp_path)
    s = squeal.Scene.load(CASE4).set("friction.mu", 0.3).set("t_end", 0.002)
    assert s.overrides == {"friction.mu": 0.3, "t_end": 0.002}
    r = s.run()
    check_equal(r, tmp_path)
    assert r.summary["overrides"] == {"friction.mu": 0.3, "t_end": 0.002}


def test_run_arguments_are_the_set_keys(cli, tmp_path):
    cli("run", CASE4, "--set", "t_end=0.001", "--set", "solver.output_dt=1e-5", "--out", tmp_path)
    r = squeal.Scene.load(CASE4).run(t_end=0.001, output_dt=1e-5)
    check_equal(r, tmp_path)
    assert len(r.t) == 101


def test_summary_is_made_on_first_access_once(cli, tmp_path):
    # The summary is computed when first read (here from four threads at once, the spectra
    # after the run's arrays and with a transient): one dict, equal to the CLI's file.
    cli("run", CASE4, "--transient", "0.004", "--no-csv", "--out", tmp_path)
    r = squeal.Scene.load(CASE4).run(transient=0.004)
    assert len(r.t) == 10001
    got = [None] * 4

    def read(i):
        got[i] = r.summary

    threads = [threading.Thread(target=read, args=(i,)) for i in range(4)]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    assert all(d is got[0] for d in got) and r.summary is got[0]
    assert r.summary == got[0]
    with open(tmp_path / "summary.json") as f:
        file = json.load(f)
    assert without_wall(r.summary) == without_wall(file)
    assert file["spectrum"] and r.summary["spectrum"] == file["spectrum"]


def test_set_again_replaces_the_value_and_describe_is_the_checks_text(cli):
    s = squeal.Scene.load(CASE4).set("friction.mu", 0.1).set("friction.mu", 0.39)
    assert s.overrides == {"friction.mu": 0.39}
    plain = squeal.Scene.load(CASE4)
    assert s.describe() == plain.describe()
    assert plain.describe().strip() in cli("check", CASE4).stdout


def test_parse_and_build_give_the_files_run():
    text = open(CASE4).read()
    a = squeal.Scene.load(CASE4).run(t_end=0.002)
    b = squeal.Scene.parse(text, CASE4).run(t_end=0.002)
    # The model as keyword arguments, one per table of the file.
    tables = tomllib.loads(text)
    c = squeal.Scene.build(path=CASE4, **tables).run(t_end=0.002)
    for r in (b, c):
        assert np.array_equal(r.t, a.t)
        for k in a.forces:
            assert np.array_equal(r.forces[k], a.forces[k])
        for k in a.states:
            assert np.array_equal(r.states[k], a.states[k])
        assert without_wall(r.summary) == without_wall(a.summary)


def test_build_a_model_from_dicts_changes_the_physics():
    tables = tomllib.loads(open(CASE4).read())
    soft = dict(tables, contact=dict(tables["contact"], k=[5.0e6, 5.0e6]))
    a = squeal.Scene.build(**tables).stability()
    b = squeal.Scene.build(**soft).stability()
    # A softer contact lowers the natural frequencies.
    assert b.frequencies_hz.max() < a.frequencies_hz.max()
