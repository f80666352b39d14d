"""MuJoCo's bare step loop on the arm the testbed's engine bench drives, for the ratio of
issue 31: `mj_step` of models/panda-like.urdf (MuJoCo reads URDF) at the same 1 ms step,
gravity on, no controller, stepped in C (`nstep`), best of five runs of 10 000 steps.

Run: python benches/mujoco_step.py   (needs `pip install mujoco`; not a test dependency)
"""

import pathlib
import time

import mujoco

ROOT = pathlib.Path(__file__).resolve().parent.parent


def main() -> None:
    model = mujoco.MjModel.from_xml_path(str(ROOT / "models" / "panda-like.urdf"))
    model.opt.timestep = 1e-3
    data = mujoco.MjData(model)
    steps = 10_000
    best = float("inf")
    for _ in range(5):
        mujoco.mj_resetData(model, data)
        t0 = time.perf_counter()
        mujoco.mj_step(model, data, nstep=steps)
        best = min(best, time.perf_counter() - t0)
    print(
        f"mujoco {mujoco.__version__}: {model.nv} dof, mj_step {best / steps * 1e6:.3f} us/step, "
        f"{steps / best:.0f} steps/s"
    )


if __name__ == "__main__":
    main()
