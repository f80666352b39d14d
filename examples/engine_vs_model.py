"""Engine against model from Python: Figure 5's plant (contact friction b0 = 0.2 N) run on the
rapier engine and on the RK4 model plant, every controller, and the positions plotted with
matplotlib when it is installed (else a table is printed).

    pip install ./python matplotlib
    python examples/engine_vs_model.py [OUT.png]
"""

from __future__ import annotations

import pathlib
import sys

import ngpc_testbed as nt

ROOT = pathlib.Path(__file__).resolve().parents[1]
SCENARIO = ROOT / "models" / "scenarios" / "coulomb-friction.toml"


def main(out: pathlib.Path) -> None:
    runs = nt.run(SCENARIO, plant=["engine", "model"], duration=4.0)
    print(f"{'plant':<7} {'controller':<15} {'final x [mm]':>12} {'settling [s]':>12}")
    for r in runs:
        s = r.summary
        settle = s["settling_time_s"]
        print(f"{r.plant:<7} {r.controller:<15} {1e3 * s['final_output']:>12.4f} "
              f"{'never' if settle is None else f'{settle:.3f}':>12}")
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("matplotlib is not installed: no picture (pip install matplotlib)")
        return
    fig, (ax_x, ax_b) = plt.subplots(2, 1, sharex=True, figsize=(9, 6.5))
    colours = {}
    for r in runs:
        c = colours.setdefault(r.controller, f"C{len(colours)}")
        style = "-" if r.plant == "engine" else "--"
        label = f"{r.controller} ({r.plant})"
        ax_x.plot(r.time, 1e3 * r.signals["position"], style, color=c, label=label)
        if "disturbance_estimate" in r.signals:
            ax_b.plot(r.time, r.signals["disturbance_estimate"], style, color=c, label=label)
    ax_x.plot(runs[0].time, 1e3 * runs[0].signals["reference"], ":", color="k", label="reference")
    ax_x.set_ylabel("position [mm]")
    unit = next((r.units["disturbance_estimate"] for r in runs if "disturbance_estimate" in r.units), "N")
    ax_b.set_ylabel(f"disturbance estimate [{unit}]")
    ax_b.set_xlabel("time [s]")
    ax_x.set_title("coulomb-friction: engine (solid) against model (dashed)")
    for ax in (ax_x, ax_b):
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    print(f"picture: {out}")


if __name__ == "__main__":
    main(pathlib.Path(sys.argv[1] if len(sys.argv) > 1 else "engine-vs-model.png"))
