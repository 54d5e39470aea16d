"""Sweeps the PH gain k1 over the seed's hexagon (assets/scenarios/hexagon_line.toml) and
plots the convergence time t5 and the control-effort smoothness var(Vc-dot) against it.

    python examples/gain_sweep.py [OUT.png]
"""

import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

import swarmlight as sl  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
base = sl.Scenario.from_toml(os.path.join(ROOT, "assets", "scenarios", "hexagon_line.toml"))

gains = [0.04, 0.08, 0.16, 0.32, 0.64]
rows = []
for k1 in gains:
    r = sl.run(base.with_(**{"controller.k1": k1}), progress=False)
    rows.append((k1, r.metrics["t5_s"], r.metrics["var_vc_dot"]))
    print(f"k1 = {k1:.2f}: t5 = {r.metrics['t5_s']} s, var(Vc-dot) = {r.metrics['var_vc_dot']:.3g}")

fig, (a, b) = plt.subplots(1, 2, figsize=(9, 3.5))
a.plot([r[0] for r in rows], [r[1] for r in rows], "o-")
a.set(xscale="log", xlabel="k1 (1/s²)", ylabel="t5 (s)", title="convergence to 5 %")
b.plot([r[0] for r in rows], [r[2] for r in rows], "o-", color="C1")
b.set(xscale="log", yscale="log", xlabel="k1 (1/s²)", ylabel="var(Vc-dot)", title="smoothness")
for ax in (a, b):
    ax.set_xticks(gains, [f"{g:g}" for g in gains])
    ax.minorticks_off()
fig.tight_layout()
out = sys.argv[1] if len(sys.argv) > 1 else "gain_sweep.png"
fig.savefig(out, dpi=120)
print(f"wrote {out}")
