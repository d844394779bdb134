"""The online controller's step from Python, timed per call: the LASA
Sshape model at K = 12 (data/lasa/Sshape/model_k12.json, dmax 69-124)
stepped along a demonstration with its observations, and the demo's
handover model (K = 9) without. Prints the median and the 99th percentile.
OpenBLAS runs on one thread unless OPENBLAS_NUM_THREADS says otherwise.

    python python/benchmarks/step.py [--runs N]
"""

import argparse
import os
import time
from pathlib import Path

# numpy's OpenBLAS keeps worker threads that spin after a call; on a
# machine of few cores they take the core the control loop runs on, as
# they would in a user's loop. One thread, as a real-time loop asks for.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

import adhsmm

ROOT = Path(__file__).resolve().parents[2]


def timed(runs, make, samples, step):
    """Seconds of every `step(controller, sample)` over `runs` fresh
    controllers, each stepped through `samples`."""
    times = []
    for _ in range(runs):
        ctrl = make()
        for sample in samples:
            start = time.perf_counter()
            step(ctrl, sample)
            times.append(time.perf_counter() - start)
    return times


def lasa(runs):
    model = adhsmm.load(ROOT / "data/lasa/Sshape/model_k12.json")
    x = np.loadtxt(ROOT / "data/lasa/Sshape/demo_0.csv", delimiter=",", skiprows=1)
    obs = np.column_stack([x[:-1], np.diff(x, axis=0) / model.dt])
    make = lambda: adhsmm.OnlineController(model, r=1e-4)
    # The plant on the demonstration: its state is the observation.
    times = timed(runs, make, obs, lambda ctrl, z: ctrl.step(z, observation=z))
    return "LASA Sshape K=12, with observations", times


def handover(runs):
    model = adhsmm.load(ROOT / "data/handover/model.json")
    hand = np.loadtxt(ROOT / "data/handover/medium_1.csv", delimiter=",", skiprows=1)[:, 3:]
    xi = np.zeros(6)
    make = lambda: adhsmm.OnlineController(model, r=1e-3)
    times = timed(runs, make, hand, lambda ctrl, u: ctrl.step(xi, input=u))
    return "handover K=9, new hand position", times


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=5, help="reproductions per model")
    args = parser.parse_args()
    for name, times in (lasa(args.runs), handover(args.runs)):
        us = np.array(times) * 1e6
        print(f"{name}: median {np.median(us):.0f} us, p99 {np.percentile(us, 99):.0f} us "
              f"({len(us)} steps)")


if __name__ == "__main__":
    main()
