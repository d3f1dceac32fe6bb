"""Case 3 from Python vs the CLI, figures taken in turn N times so that a change of the
machine's load falls on all (minimum and median of N reported; on a loaded machine the
minima, as medians catch other jobs' time slices):

- call: the whole `Scene.run()` call (load excluded; the run, the numpy arrays and the
  hand-over included; the previous result is freed before the clock starts). The summary
  is computed on first access of `result.summary`, so it is not in `call`;
- call+summary: the call and then that first access (the summary dict: statistics, spectra,
  JSON), as the CLI's work includes its summary;
- work: the same work as `squeal run --no-csv` does in its process (the run with its summary
  observer, the summary and its JSON text), timed in a warm process by
  `target/release/examples/cli_run_work` (no files, no arrays);
- CLI wall_s: summary.json's `wall_s` of `squeal run --no-csv` (its integration loop only,
  as documented: the summary, spectra and output are outside it).

call+summary / work is the like-for-like overhead of Python; call / CLI wall_s is the
issue's figure (the loop with its observers, the arrays handed over; the summary left out
of both).
Run from the repository root after `cargo build --release`, `cargo build --release --example
cli_run_work` and `maturin develop --release`. Usage: python python/bench_case3.py [N]
"""

import json
import statistics
import subprocess
import sys
import tempfile
import time

import squeal

N = int(sys.argv[1]) if len(sys.argv) > 1 else 21
SCENE = "scenes/paper/case3.toml"
WORK = ["target/release/examples/cli_run_work", SCENE, "1"]
scene = squeal.Scene.load(SCENE)
# Warm-up: the FFT plan of this length is made once per thread, as in `work`.
r = scene.run().summary
keys = ("call", "call+summary", "call wall_s", "work", "work wall_s", "CLI wall_s")
fig = {k: [] for k in keys}
with tempfile.TemporaryDirectory() as d:
    for _ in range(N):
        r = None
        t0 = time.perf_counter()
        r = scene.run()
        t1 = time.perf_counter()
        wall = r.summary["wall_s"]
        t2 = time.perf_counter()
        fig["call"].append(t1 - t0)
        fig["call+summary"].append(t2 - t0)
        fig["call wall_s"].append(wall)
        w = subprocess.run(WORK, check=True, capture_output=True, text=True).stdout.split()
        fig["work"].append(float(w[0]))
        fig["work wall_s"].append(float(w[1]))
        subprocess.run(["target/release/squeal", "run", SCENE, "--no-csv", "--out", d + "/o"],
                       check=True, capture_output=True)
        with open(d + "/o/summary.json") as f:
            fig["CLI wall_s"].append(json.load(f)["wall_s"])
lo = {k: min(v) for k, v in fig.items()}
med = {k: statistics.median(v) for k, v in fig.items()}
print(f"case 3, {len(r.t)} samples, {N} rounds, ms (min / median):")
for k in fig:
    print(f"  {k:13} {lo[k] * 1e3:7.3f} / {med[k] * 1e3:7.3f}")
ratios = (("call+summary", "work"), ("call", "work"), ("call", "CLI wall_s"),
          ("call+summary", "CLI wall_s"), ("call wall_s", "work wall_s"))
for a, b in ratios:
    print(f"  {a} / {b}: {lo[a] / lo[b]:.3f} (min) / {med[a] / med[b]:.3f} (median)")
