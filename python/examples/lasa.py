"""Fit an ADHSMM to six of the LASA handwriting demonstrations in the
repository (data/lasa/), score the seventh and decode it, reproduce the
shape without observations (the paper's Fig. 3 procedure: h_t of eq. 3
driven by priors, transitions and durations only, then trajectory
retrieval, eq. 19-20), compute its LQR gains, and plot it over the
demonstrations with the states' Gaussians and the decoding's posteriors.

    python examples/lasa.py [SHAPE] [--states K|auto] [--r R] [--out FIGURE.png]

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
    parser.add_argument("--states", default="8", help='K, or "auto" / "auto:MIN-MAX" (BIC)')
    parser.add_argument("--r", type=float, default=1e-4, help="LQR control weight (R = r I)")
    parser.add_argument("--out", default="lasa.png")
    args = parser.parse_args()

    files = sorted((DATA / args.shape).glob("demo_*.csv"))
    demos = [np.loadtxt(f, delimiter=",", skiprows=1) for f in files]
    states = int(args.states) if args.states.isdigit() else args.states
    # Six demonstrations to learn from, the seventh held out to score.
    model = adhsmm.fit(demos[:-1], states=states, nb_deriv=2, dt=DT[args.shape])
    mu, var, dmax = model.durations()
    print(f"{args.shape}: {len(demos) - 1} demonstrations of {len(demos[0])} steps, {model}")
    print(f"median state durations (steps): {np.round(np.exp(mu)).astype(int)}")
    trained, held = model.score(demos[:-1]), model.score([demos[-1]])
    print(f"log-likelihood per observation: training {float(trained) / trained.observations:.3f}, "
          f"held out {float(held) / held.observations:.3f}; BIC {trained.bic:.0f}")
    decoded = model.decode(demos[-1])
    lengths = decoded.segments[:, 2].tolist()
    print(f"held-out demonstration decoded: {len(lengths)} segments of {lengths} steps")
    path, reference, covariance = model.reproduce()
    print(f"reproduction: {len(path)} steps, from {reference[0, :2]} to {reference[-1, :2]}")
    gains = model.lqr_gains(path, r=args.r)
    print(f"LQR with r = {args.r:g}: position gain up to {np.abs(gains[:, :, :2]).max():.3g} /s^2")

    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        from adhsmm import plot
    except ImportError:
        print("matplotlib is not installed: no figure (pip install matplotlib)")
        return
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(10, 5))
    plot.reproduction(reference, demos, ax=ax, label="reproduction")
    plot.gaussians(model, ax=ax)
    ax.set_title(f"LASA {args.shape}, ADHSMM K = {model.num_states}")
    ax.legend()
    plot.state_probabilities(decoded.posteriors, ax=bx, dt=model.dt)
    bx.set_title("state posteriors of the held-out demonstration")
    fig.tight_layout()
    fig.savefig(args.out, dpi=100)
    print(f"figure: {args.out}")


if __name__ == "__main__":
    main()
