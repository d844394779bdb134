"""Plots of a model and its runs with matplotlib (``pip install
"./python[plot]"``): the states' Gaussians as ellipses, the state
probabilities ``h_t`` over time, a reproduction over the demonstrations.

The geometry is numpy alone (:func:`ellipse`), so it is usable with any
plotting library; the drawing functions take a matplotlib ``Axes`` and
return what they drew.

>>> import numpy as np
>>> from adhsmm.plot import ellipse
>>> points = ellipse([0.0, 0.0], [[4.0, 0.0], [0.0, 1.0]], n_std=1.0)
>>> bool(np.allclose((points[:, 0] / 2) ** 2 + points[:, 1] ** 2, 1.0))
True
>>> float(np.abs(points[:, 0]).max().round(6)), float(np.abs(points[:, 1]).max().round(6))
(2.0, 1.0)
"""

from __future__ import annotations

from typing import Any, List, Optional, Sequence, Tuple

import numpy as np


def ellipse(mean: Sequence[float], cov: Any, n_std: float = 2.0, points: int = 64) -> np.ndarray:
    """The closed curve ``(x - mean)' cov^-1 (x - mean) = n_std^2`` of a 2-D
    Gaussian, as ``points + 1`` rows of (x, y) (the first repeated last)."""
    mean = np.asarray(mean, dtype=float)
    cov = np.asarray(cov, dtype=float)
    if mean.shape != (2,) or cov.shape != (2, 2):
        raise ValueError(f"ellipse: a 2-D mean and a 2x2 covariance, not {mean.shape} and {cov.shape}")
    values, vectors = np.linalg.eigh((cov + cov.T) / 2)
    if values.min() <= 0 or not np.all(np.isfinite(values)):
        raise ValueError("ellipse: the covariance is not positive definite")
    angle = np.linspace(0.0, 2.0 * np.pi, points + 1)
    circle = np.stack([np.cos(angle), np.sin(angle)])
    return (mean[:, None] + n_std * vectors @ (np.sqrt(values)[:, None] * circle)).T


def _pyplot():
    try:
        import matplotlib.pyplot as plt
    except ImportError as e:  # pragma: no cover - depends on the environment
        raise ImportError(
            'adhsmm.plot draws with matplotlib: pip install "./python[plot]" (or matplotlib)'
        ) from e
    return plt


def _axes(ax):
    return ax if ax is not None else _pyplot().gca()


def gaussians(model, ax=None, dims: Tuple[int, int] = (0, 1), n_std: float = 2.0,
              labels: bool = True, **style) -> List[Any]:
    """Each state's emission over two position coordinates ``dims`` as the
    ellipse of ``n_std`` standard deviations, numbered by state."""
    ax = _axes(ax)
    i, j = dims
    drawn = []
    style = {"color": "tab:red", "lw": 1.2, **style}
    for k, (mu, cov) in enumerate(zip(model.means, model.covariances)):
        sub = cov[np.ix_([i, j], [i, j])]
        curve = ellipse(mu[[i, j]], sub, n_std)
        drawn += ax.plot(curve[:, 0], curve[:, 1], **style)
        if labels:
            drawn.append(ax.annotate(str(k), mu[[i, j]], ha="center", va="center",
                                     color=style["color"]))
    return drawn


def state_probabilities(h: Any, ax=None, dt: Optional[float] = None, **style) -> List[Any]:
    """``h_t`` of every state over time (steps, or seconds with ``dt``), one
    line per state."""
    ax = _axes(ax)
    h = np.asarray(h, dtype=float)
    t = np.arange(len(h)) * (dt if dt is not None else 1.0)
    drawn = ax.plot(t, h, **style)
    for k, line in enumerate(drawn):
        line.set_label(f"h{k}")
    ax.set_xlabel("t (s)" if dt is not None else "step")
    ax.set_ylabel("h")
    ax.set_ylim(-0.02, 1.02)
    return drawn


def reproduction(reference: Any, demos: Sequence[Any] = (), ax=None,
                 dims: Tuple[int, int] = (0, 1), **style) -> List[Any]:
    """A reproduction's reference (its position columns ``dims``) in bold
    over the demonstrations' positions (the same columns) in grey."""
    ax = _axes(ax)
    i, j = dims
    drawn = []
    for d in demos:
        d = np.asarray(d, dtype=float)
        drawn += ax.plot(d[:, i], d[:, j], color="0.7", lw=0.8)
    r = np.asarray(reference, dtype=float)
    drawn += ax.plot(r[:, i], r[:, j], **{"color": "tab:blue", "lw": 2.0, **style})
    ax.set_aspect("equal", adjustable="datalim")
    return drawn


__all__ = ["ellipse", "gaussians", "reproduction", "state_probabilities"]
