"""adhsmm.plot: the ellipse geometry (numpy alone) and the drawings
(matplotlib, installed by CI) of a fitted model and its runs."""

import doctest

import numpy as np
import pytest

import adhsmm
import adhsmm.plot as plot


def test_the_docstring_example_runs():
    failed, tried = doctest.testmod(plot)
    assert tried > 0 and failed == 0


def test_an_ellipse_is_the_level_set_of_its_gaussian():
    mean = np.array([1.0, -2.0])
    cov = np.array([[2.0, 0.6], [0.6, 0.5]])
    for n_std in (1.0, 2.0, 3.0):
        points = plot.ellipse(mean, cov, n_std, points=50)
        assert points.shape == (51, 2) and np.allclose(points[0], points[-1])
        d = points - mean
        level = np.einsum("ni,ij,nj->n", d, np.linalg.inv(cov), d)
        np.testing.assert_allclose(level, n_std**2, rtol=1e-12)
    with pytest.raises(ValueError, match="not positive definite"):
        plot.ellipse(mean, [[1.0, 2.0], [2.0, 1.0]])
    with pytest.raises(ValueError, match="2-D mean"):
        plot.ellipse([0.0], [[1.0]])


def test_the_drawings_of_a_model_and_its_runs(files):
    pytest.importorskip("matplotlib")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    model = adhsmm.load(files["lasa_model"])
    fig, (a, b, c) = plt.subplots(1, 3)
    drawn = plot.gaussians(model, ax=a)
    # One curve and one label per state.
    assert len(drawn) == 2 * model.num_states
    first = drawn[0].get_xydata()
    sub = model.covariances[0][:2, :2]
    d = first - model.means[0][:2]
    np.testing.assert_allclose(np.einsum("ni,ij,nj->n", d, np.linalg.inv(sub), d), 4.0, rtol=1e-9)
    h = model.forward(steps=300)
    lines = plot.state_probabilities(h, ax=b, dt=model.dt)
    assert len(lines) == model.num_states and b.get_xlabel() == "t (s)"
    np.testing.assert_array_equal(lines[2].get_ydata(), h[:, 2])
    _, reference, _ = model.reproduce()
    drawn = plot.reproduction(reference, files["lasa_demos"], ax=c)
    assert len(drawn) == len(files["lasa_demos"]) + 1
    np.testing.assert_array_equal(drawn[-1].get_xdata(), reference[:, 0])
    plt.close(fig)
