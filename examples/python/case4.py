"""Case 4 of Sen & Singh from Python: the paper's figure 5 (contact forces of the 3-DOF pad at
a1 = a2 = 150 degrees) and the eigenvalue loci over mu, with matplotlib.

Run from the repository root, after `pip install ./python`:

    python examples/python/case4.py [OUT_DIR]     # writes OUT_DIR/fig5-case4.png, loci-case4.png
"""

import pathlib
import sys

import matplotlib

if "MPLBACKEND" not in __import__("os").environ:
    matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

import squeal

out = pathlib.Path(sys.argv[1] if len(sys.argv) > 1 else "out/python-case4")
out.mkdir(parents=True, exist_ok=True)

# %% The scene, as `squeal check` describes it.
scene = squeal.Scene.load("scenes/paper/case4.toml")
print(scene.describe())

# %% Figure 5: N/P0 of the leading and trailing contacts over the paper's 10 ms.
run = scene.run()
s = run.summary
fig, ax = plt.subplots(figsize=(8, 4))
for name, force in run.forces.items():
    c = s["contacts"][name]
    ax.plot(run.t * 1e3, force, lw=0.8, label=f"{name}: mean {c['mean']:.2f}, pp {c['pp']:.2f}")
ax.set_xlabel("t, ms")
ax.set_ylabel("N / P0")
ax.set_title(f"{scene.name}: contact forces (paper fig. 5), {s['steps']} steps")
ax.legend()
fig.tight_layout()
fig.savefig(out / "fig5-case4.png", dpi=120)
print(f"figure 5: {out / 'fig5-case4.png'} ({len(run.t)} samples, {s['wall_s']:.3f} s wall)")

# %% The eigenvalues at the scene's mu = 0.39: mode coupling, one mode of the pair growing.
st = scene.stability()
print(f"verdict at mu = {st.mu}: {st.verdict} ({st.mechanism})")
for lam, bound in zip(st.eigenvalues, st.growth_bounds):
    print(f"  s = {lam.real:+.6f} (+- {bound:.1e}) 1/s + {lam.imag / (2 * np.pi):.2f} Hz * 2 pi i")

# %% The loci over mu: frequencies merge where the growth rate leaves zero.
mus = "0:1:0.01"
loci = scene.stability(mu=mus).loci
points = [p for p in loci["points"] if "modes" in p]
mu = np.array([p["mu"] for p in points])
freq = np.array([[m["frequency_hz"] for m in p["modes"]] for p in points])
growth = np.array([[m["growth_rate"] for m in p["modes"]] for p in points])
fig, (a, b) = plt.subplots(2, 1, sharex=True, figsize=(7, 6))
a.plot(mu, freq, ".", ms=3)
a.set_ylabel("frequency, Hz")
b.plot(mu, growth, ".", ms=3)
b.set_ylabel("growth rate, 1/s")
b.set_xlabel("mu")
onset = loci.get("onset")
if onset:
    for axis in (a, b):
        axis.axvline(onset["critical_mu"], color="grey", lw=0.8, ls="--")
    a.set_title(f"case 4 eigenvalue loci: onset at mu = {onset['critical_mu']:.10f}")
fig.tight_layout()
fig.savefig(out / "loci-case4.png", dpi=120)
print(f"loci: {out / 'loci-case4.png'}")
