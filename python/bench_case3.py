"""Case 3 from Python vs the CLI: the median over N calls of the whole `Scene.run()` call
(load excluded; arrays, summary and hand-over included) against the median `wall_s` of
`squeal run --no-csv` (its integration loop), the two alternated so that a change of the
machine's load falls on both. Run from the repository root after `cargo build --release`.
Usage: python python/bench_case3.py [N]"""

import json
import statistics
import subprocess
import sys
import tempfile
import time

import squeal

N = int(sys.argv[1]) if len(sys.argv) > 1 else 7
SCENE = "scenes/paper/case3.toml"
scene = squeal.Scene.load(SCENE)
py, py_wall, cli = [], [], []
for _ in range(N):
    t0 = time.perf_counter()
    r = scene.run()
    py.append(time.perf_counter() - t0)
    py_wall.append(r.summary["wall_s"])
    with tempfile.TemporaryDirectory() as d:
        subprocess.run(["target/release/squeal", "run", SCENE, "--no-csv", "--out", d + "/o"],
                       check=True, capture_output=True)
        cli.append(json.load(open(d + "/o/summary.json"))["wall_s"])
a, b, c = statistics.median(py), statistics.median(py_wall), statistics.median(cli)
print(f"case 3, {len(r.t)} samples, median of {N}: Python call {a * 1e3:.3f} ms "
      f"(its wall_s {b * 1e3:.3f} ms), CLI wall_s {c * 1e3:.3f} ms: "
      f"call / CLI wall_s = {a / c:.3f}")
