"""The online controller in a user's own loop: a double integrator driven
by its commands follows the learned shape to its natural end."""

import numpy as np
import pytest

import adhsmm
from conftest import same


def test_controller_drives_a_double_integrator_along_the_shape(files):
    model = adhsmm.load(files["lasa_model"])
    dt, d = model.dt, model.dim
    ctrl = adhsmm.OnlineController(model, r=1e-4)
    assert ctrl.state is None and ctrl.steps == 0
    free = adhsmm.Filter(model)
    start = files["lasa_demos"][0][0]
    x, dx = start.copy(), np.zeros(d)
    states, path = [], []
    for t in range(5000):
        nu = ctrl.step(np.concatenate([x, dx]))
        assert nu.shape == (d,) and np.all(np.isfinite(nu))
        # The controller's filter is the online filter (no observation).
        if t < 50:
            same(ctrl.h, free.step())
        assert ctrl.reference.shape == (model.emission_dim,)
        states.append(ctrl.state)
        x, dx = x + dt * dx + 0.5 * dt * dt * nu, dx + dt * nu
        path.append(x.copy())
        if ctrl.finished:
            break
    assert ctrl.finished and ctrl.steps == len(states)
    assert states == sorted(states) and states[-1] == model.num_states - 1
    # The arm went along the demonstrated shape to near its end (the
    # natural end comes once the final state has lasted its median).
    demos = files["lasa_demos"]
    end = np.mean([demo[-1] for demo in demos], axis=0)
    extent = np.ptp(np.vstack(demos), axis=0).max()
    assert np.linalg.norm(path[-1] - end) < 0.1 * extent
    near = [min(np.linalg.norm(demo - p, axis=1).min() for demo in demos) for p in path]
    assert np.mean(near) < 0.03 * extent, np.mean(near) / extent


def test_controller_errors(files):
    model = adhsmm.load(files["reach_model"])
    with pytest.raises(ValueError, match="r"):
        adhsmm.OnlineController(model, r=0.0)
    with pytest.raises(ValueError, match="window"):
        adhsmm.OnlineController(model, r=1.0, ahead=0)
    with pytest.raises(ValueError, match="past"):
        adhsmm.OnlineController(model, r=1.0, past=-1)
    ctrl = adhsmm.OnlineController(model, r=1e-3)
    with pytest.raises(ValueError, match="plant state"):
        ctrl.step([0.0, 0.0, 0.0], input=[1.0])
    with pytest.raises(ValueError, match="input"):
        ctrl.step([0.0, 0.0])
    with pytest.raises(ValueError, match="plant_state"):
        ctrl.step([np.nan, 0.0], input=[1.0])
    assert ctrl.steps == 0
    assert ctrl.step([0.0, 0.0], input=[1.0]).shape == (1,)
    assert ctrl.steps == 1


def test_inputs_far_outside_the_learned_range_are_clamped_and_said(files):
    model = adhsmm.load(files["reach_model"])
    for far, expected in [(1.0, False), (1e6, True)]:
        free = adhsmm.Filter(model)
        free.step(input=[far])
        assert free.clamped is expected
        ctrl = adhsmm.OnlineController(model, r=1e-3)
        nu = ctrl.step([0.0, 0.0], input=[far])
        assert ctrl.clamped is expected and np.all(np.isfinite(nu))


def test_commands_are_finite_and_limited_and_the_safe_stop_is_said(files):
    model = adhsmm.load(files["reach_model"])
    ctrl = adhsmm.OnlineController(model, r=1e-3)
    assert ctrl.safe_stop is None and ctrl.command_clipped is False
    # Without max_command, the model's bound: 10 x the dead-beat command
    # across the region its states cover.
    means, sds = model.means, np.sqrt(np.diagonal(model.covariances, axis1=1, axis2=2))
    d, dt = model.dim, model.dt
    span = lambda j: (means[:, j] + 3 * sds[:, j]).max() - (means[:, j] - 3 * sds[:, j]).min()
    bound = max(10 * (span(p) / dt**2 + span(d + p) / dt) for p in range(d))
    for xi in ([1e308, 0.0], [1.7e308, -1.7e308], [1e308, 1e308], [-1e308, 1e-320]):
        nu = ctrl.step(xi, input=[1.0])
        assert np.all(np.isfinite(nu)) and np.all(np.abs(nu) <= bound), (xi, nu, bound)
    # A finite command past the bound is clipped to it.
    nu = ctrl.step([1e300, 0.0], input=[1.0])
    assert ctrl.command_clipped and np.all(np.abs(nu) == bound) and bound < 1e6, (nu, bound)
    # A state far enough to overflow the LQR command: a safe stop, said so.
    ctrl.step([1e308, 1e308], input=[1.0])
    assert ctrl.safe_stop == "command" and ctrl.command_clipped
    ctrl.step([0.0, 0.0], input=[1.0])
    assert ctrl.safe_stop is None
    limited = adhsmm.OnlineController(model, r=1e-3, max_command=0.25)
    nu = limited.step([5.0, -5.0], input=[1.0])
    assert np.all(np.abs(nu) <= 0.25) and limited.command_clipped
    with pytest.raises(ValueError, match="max_command"):
        adhsmm.OnlineController(model, r=1e-3, max_command=0.0)


def test_any_linear_plant_a_velocity_commanded_point(files):
    # x_{t+1} = x_t + dt nu_t: the state is [x] (one block), nu a velocity.
    model = adhsmm.load(files["lasa_model"])
    dt, d = model.dt, model.dim
    plant = (np.eye(d), dt * np.eye(d))
    ctrl = adhsmm.OnlineController(model, r=1e-4, plant=plant)
    x = files["lasa_demos"][0][0].copy()
    for _ in range(5000):
        nu = ctrl.step(x)
        assert nu.shape == (d,) and np.all(np.isfinite(nu))
        assert ctrl.gain.shape == (d, d) and ctrl.covariance.shape == (d, d)
        x = x + dt * nu
        if ctrl.finished:
            break
    assert ctrl.finished and ctrl.state == model.num_states - 1
    # It follows the reference to within a hundredth of the shape's extent.
    extent = np.ptp(np.vstack(files["lasa_demos"]), axis=0).max()
    assert np.linalg.norm(x - ctrl.reference[:d]) < 0.01 * extent
    # Its gain is the DARE's: K = (R + B'PB)^-1 B'PA with Q = Sigma^-1.
    q = np.linalg.inv(ctrl.covariance)
    a, b = plant
    p = q.copy()
    for _ in range(2000):
        k = np.linalg.solve(1e-4 * np.eye(d) + b.T @ p @ b, b.T @ p @ a)
        p = q + a.T @ p @ (a - b @ k)
    np.testing.assert_allclose(ctrl.gain, k, rtol=1e-6, atol=1e-9)
    with pytest.raises(ValueError, match="plant state: expected 2 values, found 4"):
        ctrl.step(np.zeros(2 * d))
    with pytest.raises(ValueError, match="plant"):
        adhsmm.OnlineController(model, r=1e-4, plant=(np.eye(3), np.eye(3)))
    with pytest.raises(ValueError, match="plant"):
        adhsmm.OnlineController(model, r=1e-4, plant=np.eye(2))


def test_faulty_sensors_from_python(files):
    model = adhsmm.load(files["reach_model"])
    ctrl = adhsmm.OnlineController(
        model, r=1e-3, input_range=([0.0], [3.0]), fallback_input=[1.0], input_hold=2
    )
    assert ctrl.input_use is None and ctrl.covariance.shape == (0, 0)
    obs = model.means[0]
    ctrl.step_sensed([0.0, 0.0], observation=obs, input=[1.5])
    assert ctrl.input_use == "fresh" and not ctrl.observation_skipped
    # A spike outside the range is held over, then falls back.
    for use in ("held", "held", "fallback"):
        nu = ctrl.step_sensed([0.0, 0.0], observation=obs, input=[50.0])
        assert ctrl.input_use == use and np.all(np.isfinite(nu))
    # A dropped, a stale or a NaN frame is skipped; so is an outlier.
    for kwargs in ({}, {"observation": obs, "observation_stale": True},
                   {"observation": [np.nan, 0.0]}, {"observation": [1e200, 0.0]}):
        ctrl.step_sensed([0.0, 0.0], input=[1.5], **kwargs)
        assert ctrl.observation_skipped, kwargs
    # Without observations at all: no fault.
    ctrl.step_sensed([0.0, 0.0], input=[1.5], observed=False)
    assert not ctrl.observation_skipped
    # A plant state of NaN is a safe stop: at rest one period later.
    nu = ctrl.step_sensed([np.nan, 0.5], input=[1.5], observed=False)
    assert ctrl.safe_stop == "plant_state" and nu[0] == -0.5 / model.dt
    with pytest.raises(ValueError, match="observed=False"):
        ctrl.step_sensed([0.0, 0.0], observation=obs, observed=False)
    # No valid input yet and no fallback: a safe stop, the filter waits.
    fresh = adhsmm.OnlineController(model, r=1e-3)
    fresh.step_sensed([0.0, 0.2], observed=False)
    assert fresh.safe_stop == "no_input" and fresh.input_use == "none"


def test_the_task_ends_then_finishes_settled_at_its_goal(files):
    from conftest import ROOT

    model = adhsmm.load(ROOT / "data/lasa/Sshape/model_k12.json")
    demos = [np.loadtxt(ROOT / f"data/lasa/Sshape/demo_{i}.csv", delimiter=",", skiprows=1)
             for i in range(7)]
    dt = model.dt
    ctrl = adhsmm.OnlineController(model, r=1e-4)
    x, v = demos[0][0].copy(), np.zeros(2)
    ended = finished = None
    for t in range(8000):
        nu = ctrl.step(np.concatenate([x, v]))
        x, v = x + dt * v + 0.5 * dt * dt * nu, v + dt * nu
        if ctrl.ended and ended is None:
            ended, goal = t, ctrl.reference.copy()
        if ctrl.finished:
            finished = t
            break
    # The natural end first; then the plant settles within one sd of the goal.
    assert ended is not None and finished is not None and finished > ended
    assert np.all(goal[2:] == 0.0), goal
    sd = np.sqrt(np.linalg.eigvalsh(ctrl.covariance))
    assert np.linalg.norm(x - goal[:2]) <= sd.max()
    # Stepped on, the controller holds the goal and the plant stays there.
    for _ in range(3000):
        nu = ctrl.step(np.concatenate([x, v]))
        x, v = x + dt * v + 0.5 * dt * dt * nu, v + dt * nu
        assert ctrl.finished and np.array_equal(ctrl.reference, goal)
    assert np.linalg.norm(x - goal[:2]) < 1e-9
    # The goal is where the demonstrations end (mean end at the origin).
    end = np.mean([d[-1] for d in demos], axis=0)
    assert np.linalg.norm(goal[:2] - end) < 0.5, goal


def test_plans_start_and_end_where_asked(files):
    """``start=``/``end=``: the first reference is the start and the goal
    held from the natural end is the end, where without them they are the
    first and last states' (3 mm and 0.1 mm off on LASA Sshape at K = 12)."""
    from conftest import ROOT

    model = adhsmm.load(ROOT / "data/lasa/Sshape/model_k12.json")
    demo = np.loadtxt(ROOT / "data/lasa/Sshape/demo_0.csv", delimiter=",", skiprows=1)
    start, end = demo[0], np.zeros(2)
    dt = model.dt

    def run(**ends):
        ctrl = adhsmm.OnlineController(model, r=1e-4, **ends)
        x, v = start.copy(), np.zeros(2)
        first = None
        for _ in range(8000):
            nu = ctrl.step(np.concatenate([x, v]))
            first = ctrl.reference.copy() if first is None else first
            x, v = x + dt * v + 0.5 * dt * dt * nu, v + dt * nu
            if ctrl.finished:
                return first, ctrl.reference.copy(), x
        raise AssertionError("not finished")

    first, goal, _ = run()
    assert np.linalg.norm(first[:2] - start) > 1.0 and np.linalg.norm(goal[:2] - end) > 0.05
    first, goal, x = run(start=start, end=end)
    assert np.linalg.norm(first[:2] - start) < 1e-3
    assert np.linalg.norm(goal[:2] - end) < 1e-3
    with pytest.raises(ValueError, match="expected 2 values, found 3"):
        adhsmm.OnlineController(model, r=1e-4, start=[0.0, 0.0, 0.0])
