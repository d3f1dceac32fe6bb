"""Bad input raises SceneError with the CLI's message (file, line, key) and exit class 2; a
failed run raises SimulationError (3); Ctrl-C during a long run raises KeyboardInterrupt."""

import os
import signal
import subprocess
import sys
import time

import pytest

import squeal

CASE4 = "scenes/paper/case4.toml"


def cli_message(p):
    assert p.stderr.startswith("squeal: error: "), p.stderr
    return p.stderr[len("squeal: error: "):].strip()


def test_a_bad_value_names_file_line_and_key(cli, tmp_path):
    text = open(CASE4).read().replace("mass = 0.80", "mass = -0.80")
    bad = tmp_path / "bad.toml"
    bad.write_text(text)
    with pytest.raises(squeal.SceneError) as e:
        squeal.Scene.load(bad)
    err = e.value
    assert err.file == str(bad)
    assert err.key == "pad.mass"
    line = next(i for i, l in enumerate(text.splitlines(), 1) if l.startswith("mass = -0.80"))
    assert err.line == line and err.column is not None
    assert err.exit_code == 2 and isinstance(err, ValueError)
    p = cli("check", bad, check=False)
    assert p.returncode == 2
    assert str(err) == cli_message(p)
    # The same text through parse names the path given.
    with pytest.raises(squeal.SceneError) as e:
        squeal.Scene.parse(text, "mine.toml")
    assert str(e.value).startswith(f"mine.toml:{line}:") and e.value.key == "pad.mass"


def test_set_errors_are_the_clis(cli):
    for key, value in [("friction.mu", -1.0), ("nonsense.key", 1.0), ("pad.mass", float("nan"))]:
        with pytest.raises(squeal.SceneError) as e:
            squeal.Scene.load(CASE4).set(key, value)
        p = cli("check", CASE4, "--set", f"{key}={value}", check=False)
        assert p.returncode == 2
        msg = cli_message(p)
        # The CLI names the argument (`--set ...`) where Python names the key.
        assert msg.endswith(str(e.value).split(": ", 1)[1]) or str(e.value) == msg, (str(e.value), msg)


def test_a_missing_file_and_bad_arguments():
    with pytest.raises(squeal.SceneError, match="no-such.toml: cannot read"):
        squeal.Scene.load("no-such.toml")
    s = squeal.Scene.load(CASE4)
    with pytest.raises(squeal.SceneError, match="backend"):
        s.run(backend="gpu")
    with pytest.raises(squeal.SceneError, match="transient"):
        s.run(transient=1.0)
    with pytest.raises(squeal.SceneError, match="mu"):
        s.stability(mu=[0.3, 0.2])
    with pytest.raises(TypeError):
        squeal.Scene.build(pad={"mass": object()})


REFUSED = [("ode", "solver.rtol", 0.5), ("engine", "engine.dt", 1e-3)]


@pytest.mark.parametrize("backend,key,value", REFUSED)
def test_settings_a_run_refuses_are_the_clis_scene_errors(cli, tmp_path, backend, key, value):
    # The run's settings checks, made when it fails: the CLI's text, key and line.
    p = cli("run", CASE4, "--backend", backend, "--set", f"{key}={value}", "--no-csv", "--out",
            tmp_path, check=False)
    assert p.returncode == 2
    with pytest.raises(squeal.SceneError) as e:
        squeal.Scene.load(CASE4).set(key, value).run(backend=backend)
    assert str(e.value) == cli_message(p)
    assert e.value.line is not None and e.value.key


def test_build_errors_name_the_key():
    import tomllib

    tables = tomllib.loads(open(CASE4).read())
    tables["pad"]["mass"] = 0.0
    with pytest.raises(squeal.SceneError) as e:
        squeal.Scene.build(**tables)
    assert e.value.key == "pad.mass" and e.value.file == "<python>"


def test_a_failed_run_raises_simulation_error(cli, tmp_path):
    # Undamped case 4 grows until the pad reaches the disc speed (0.438 s) and sticks, which
    # the paper's Coulomb law cannot carry: the run stops there (README, the case-4 story).
    p = cli("run", CASE4, "--set", "t_end=0.5", "--no-csv", "--out", tmp_path / "o", check=False)
    assert p.returncode == 3, p.stderr
    assert not (tmp_path / "o").exists()
    with pytest.raises(squeal.SimulationError) as e:
        squeal.Scene.load(CASE4).set("t_end", 0.5).run()
    assert str(e.value) == cli_message(p)
    assert e.value.exit_code == 3 and isinstance(e.value, RuntimeError)


LONG_RUN = """
import sys, time, squeal
# A stable limit cycle: it runs as long as asked (minutes here).
s = squeal.Scene.load("scenes/cycle/case4-c30.toml")
print("started", flush=True)
t0 = time.monotonic()
try:
    s.run(t_end=500.0, output_dt=1e-3)
except KeyboardInterrupt:
    print(f"interrupted after {time.monotonic() - t0:.3f}", flush=True)
    sys.exit(0)
print("finished", flush=True)
sys.exit(1)
"""


def test_ctrl_c_stops_a_long_run_with_keyboard_interrupt():
    p = subprocess.Popen([sys.executable, "-c", LONG_RUN], stdout=subprocess.PIPE, text=True)
    assert p.stdout.readline().strip() == "started"
    time.sleep(1.0)  # inside the run, the GIL released
    sent = time.monotonic()
    p.send_signal(signal.SIGINT)
    out, _ = p.communicate(timeout=60)
    took = time.monotonic() - sent
    assert p.returncode == 0, out
    assert out.startswith("interrupted after"), out
    # The run stops within a poll period (20 ms) plus start-up, not at its end.
    assert took < 5.0, took


def test_a_run_too_large_for_memory_is_refused_before_it_starts():
    s = squeal.Scene.load(CASE4)
    # 5e8 samples of 9 columns: 36 GB of arrays.
    with pytest.raises(squeal.SceneError, match="output_dt: .* GB of arrays"):
        s.run(t_end=500.0, output_dt=1e-6)
