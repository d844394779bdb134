"""Fit an ADHSMM to the LASA handwriting demonstrations in the repository
(data/lasa/), reproduce the shape without observations (the paper's Fig. 3
procedure: h_t of eq. 3 driven by priors, transitions and durations only,
then trajectory retrieval, eq. 19-20) and plot it over the demonstrations.

    python examples/lasa.py [SHAPE] [--states K] [--out FIGURE.png]

Plots with matplotlib if it is installed, and says so if it is not.
"""

import argparse
from pathlib import Path

import numpy as np

import adhsmm

DATA = Path(__file__).resolve().parents[2] / "data" / "lasa"
# The sampling time of each shape (data/lasa/README.md).
DT = {
    "Angle": 0.002968502735264841,
    "CShape": 0.0038637225557244434,
    "GShape": 0.00591251759479233,
    "Sshape": 0.004622234108395177,
    "WShape": 0.00465920237247465,
}


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("shape", nargs="?", default="Sshape", choices=sorted(DT))
    parser.add_argument("--states", type=int, default=8)
    parser.add_argument("--out", default="lasa.png")
    args = parser.parse_args()

    files = sorted((DATA / args.shape).glob("demo_*.csv"))
    demos = [np.loadtxt(f, delimiter=",", skiprows=1) for f in files]
    model = adhsmm.fit(demos, states=args.states, nb_deriv=2, dt=DT[args.shape])
    states, reference, covariance = model.reproduce()
    mu, var, dmax = model.durations()
    print(f"{args.shape}: {len(demos)} demonstrations of {len(demos[0])} steps, {model}")
    print(f"median state durations (steps): {np.round(np.exp(mu)).astype(int)}")
    print(f"reproduction: {len(states)} steps, from {reference[0, :2]} to {reference[-1, :2]}")

    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("matplotlib is not installed: no figure (pip install matplotlib)")
        return
    fig, ax = plt.subplots(figsize=(5, 5))
    for d in demos:
        ax.plot(d[:, 0], d[:, 1], color="0.7", lw=1)
    ax.plot(reference[:, 0], reference[:, 1], color="C3", lw=2, label="reproduction")
    # The retrieved position covariance (eq. 20), every 50 steps: 2-sigma ellipses.
    angle = np.linspace(0, 2 * np.pi, 40)
    circle = np.stack([np.cos(angle), np.sin(angle)])
    for t in range(0, len(states), 50):
        w, v = np.linalg.eigh(covariance[t])
        e = reference[t, :2, None] + 2 * v @ (np.sqrt(np.maximum(w, 0))[:, None] * circle)
        ax.plot(e[0], e[1], color="C3", lw=0.5)
    ax.plot(model.means[:, 0], model.means[:, 1], "k+", label="state means")
    ax.set_aspect("equal")
    ax.set_title(f"LASA {args.shape}, ADHSMM K = {model.num_states}")
    ax.legend()
    fig.savefig(args.out, dpi=100)
    print(f"figure: {args.out}")


if __name__ == "__main__":
    main()
