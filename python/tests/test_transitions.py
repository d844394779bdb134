"""``fit(..., transition_input_cols=...)``: transitions that depend on the
input (beyond the paper, its section 5), on a task with a choice."""

import json

import numpy as np

import adhsmm


def choice_demos(n=12, seed=1):
    """2-D demonstrations: a shared move, then up when u = 1 or down when
    u = -1 (constant per demonstration), then a common last move; columns
    x, y, u."""
    rng = np.random.default_rng(seed)
    demos = []
    for k in range(n):
        u = 1.0 if k % 2 == 0 else -1.0
        pts = [(0.0, 0.0), (1.0, 0.0), (2.0, u), (3.0, 0.0)]
        rows = []
        for a, b in zip(pts[:-1], pts[1:]):
            d = 14 + int(rng.integers(0, 5))
            for s in range(d):
                f = (s + 1) / d
                x = a[0] + f * (b[0] - a[0]) + 0.01 * rng.normal()
                y = a[1] + f * (b[1] - a[1]) + 0.01 * rng.normal()
                rows.append((x, y, u))
        demos.append(np.array(rows))
    return demos


def test_the_input_chooses_the_branch():
    demos = choice_demos()
    model = adhsmm.fit(
        demos, states=5, nb_deriv=2, dt=0.1, topology="full", transition_input_cols=[2]
    )
    assert json.loads(model.to_json())["transition_input"]["inputs"] == [0]
    assert model.input_dim == 1
    _, up, _ = model.reproduce(inputs=np.array([[1.0]]))
    _, down, _ = model.reproduce(inputs=np.array([[-1.0]]))
    assert up[:, 1].max() > 0.5 and up[:, 1].min() > -0.1
    assert down[:, 1].min() < -0.5 and down[:, 1].max() < 0.1
    # The model file reads back the same.
    again = adhsmm.Model.from_json(model.to_json())
    _, same, _ = again.reproduce(inputs=np.array([[1.0]]))
    assert np.array_equal(same, up)


def test_the_online_controller_takes_the_branch_the_input_shows():
    """A double integrator driven online by the choice model goes up for
    u = 1 and down for u = -1 (the input held at every step)."""
    model = adhsmm.fit(
        choice_demos(), states=5, nb_deriv=2, dt=0.1, topology="full", transition_input_cols=[2]
    )
    dt, d = model.dt, model.dim
    for u, sign in [(1.0, 1.0), (-1.0, -1.0)]:
        ctrl = adhsmm.OnlineController(model, r=1e-3)
        x, dx = np.zeros(d), np.zeros(d)
        ys = []
        for _ in range(200):
            nu = ctrl.step(np.concatenate([x, dx]), input=np.array([u]))
            x, dx = x + dt * dx + 0.5 * dt * dt * nu, dx + dt * nu
            ys.append(x[1])
            if ctrl.finished:
                break
        assert ctrl.finished
        assert sign * max(ys, key=abs) > 0.5, (u, max(ys), min(ys))
        assert abs(x[0] - 3.0) < 0.3 and abs(x[1]) < 0.2, x
