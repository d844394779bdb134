"""``fit(..., frames=P)`` and a task-parameterised model's functions (beyond
the paper, its section 5): 2-D reaches to goals that differ per
demonstration, seen from the base frame and from a frame at each goal, and
reproduced for goals never demonstrated; the same numbers as the CLI."""

import json
import math
import pickle

import numpy as np
import pytest

import adhsmm
from conftest import write_csv

GOALS = [(-60, 0.6), (-25, 0.9), (10, 0.7), (45, 0.95), (70, 0.55), (-5, 0.5)]
DT = 0.02
FRAME_COLUMNS = [
    "f0_b0", "f0_b1", "f0_a00", "f0_a01", "f0_a10", "f0_a11",
    "f1_b0", "f1_b1", "f1_a00", "f1_a01", "f1_a10", "f1_a11",
]


def goal(bearing, distance):
    a = math.radians(bearing)
    return np.array([distance * math.cos(a), distance * math.sin(a)])


def frames_of(g):
    """The base frame, then the goal's: at the goal, turned by its bearing."""
    a = math.atan2(g[1], g[0])
    c, s = math.cos(a), math.sin(a)
    return np.array([0, 0, 1, 0, 0, 1, g[0], g[1], c, -s, s, c], dtype=float)


def reach(g, rng):
    """A minimum-jerk reach from the origin to ``g`` along a bulging path,
    2 mm of noise: columns x, y, then the frames."""
    distance, a = np.hypot(*g), math.atan2(g[1], g[0])
    rot = np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])
    n = 80 + int(rng.integers(0, 15))
    u = np.linspace(0.0, 1.0, n)
    m = u**3 * (10 - 15 * u + 6 * u**2)
    local = np.column_stack([(m - 1) * distance, 0.15 * distance * np.sin(np.pi * m)])
    x = local @ rot.T + g + 0.002 * rng.normal(size=(n, 2))
    return np.column_stack([x, np.tile(frames_of(g), (n, 1))])


@pytest.fixture(scope="module")
def demos():
    rng = np.random.default_rng(7)
    return [reach(goal(*g), rng) for g in GOALS]


@pytest.fixture(scope="module")
def tp(demos):
    return adhsmm.fit(demos, states=5, nb_deriv=2, dt=DT, frames=2)


def test_frames_take_the_reach_to_goals_never_demonstrated(demos, tp):
    assert (tp.num_frames, tp.dim, tp.emission_dim) == (2, 2, 4)
    assert tp.means.shape == (5, 2, 4) and tp.covariances.shape == (5, 2, 4, 4)
    assert "num_frames=2" in repr(tp)
    base = adhsmm.fit([d[:, :2] for d in demos], states=5, nb_deriv=2, dt=DT)
    assert base.num_frames == 0
    _, ref, _ = base.reproduce()
    base_end = ref[-1, :2]
    mean_goal = np.mean([goal(*g) for g in GOALS], axis=0)
    assert np.linalg.norm(base_end - mean_goal) < 0.05
    for bearing, distance, far in [(20, 0.8, False), (-40, 0.75, False), (100, 0.9, True), (-90, 1.0, True)]:
        g = goal(bearing, distance)
        states, ref, cov = tp.reproduce(frames=frames_of(g))
        assert np.linalg.norm(ref[-1, :2] - g) < 0.05, (g, ref[-1, :2])
        assert ref.shape == (len(states), 4) and cov.shape == (len(states), 2, 2)
        if far:
            assert np.linalg.norm(base_end - g) > 0.2
        # The plain model of the situation reproduces the same.
        plain = tp.given(frames_of(g))
        assert plain.num_frames == 0 and plain.means.shape == (5, 4)
        _, same, _ = plain.reproduce()
        assert np.array_equal(same, ref)


def test_frames_may_move_step_by_step(tp):
    start, end = goal(0, 0.8), goal(60, 0.8)
    states, _, _ = tp.reproduce(frames=frames_of(start))
    t = len(states)
    moving = np.array([frames_of(goal(60 * i / (t - 1), 0.8)) for i in range(t)])
    states, ref, _ = tp.reproduce(frames=moving)
    assert len(states) == t
    assert np.linalg.norm(ref[-1, :2] - end) < 0.05
    again, _ = tp.retrieve(states, frames=moving)
    assert np.array_equal(again, ref)
    gains = tp.lqr_gains(states, 0.01, frames=moving)
    assert gains.shape == (t, 2, 4)
    with pytest.raises(ValueError, match=f"--steps 10 disagrees with the {t} rows of frames in frames"):
        tp.reproduce(frames=moving, steps=10)
    with pytest.raises(ValueError, match=f"frames: 3 rows of frames for {t} steps"):
        tp.retrieve(states, frames=moving[:3])


def test_the_cli_gives_the_same_model_and_numbers(demos, tp, tmp_path, cli):
    header = ["x", "y", *FRAME_COLUMNS]
    files = [write_csv(tmp_path / f"d{n}.csv", header, d) for n, d in enumerate(demos)]
    out = tmp_path / "cli.json"
    cli.ok("fit", "--states", 5, "--nb-deriv", 2, "--dt", DT, "--frames", 2, "--out", out, *files)
    assert tp.to_json().encode() == out.read_bytes()
    frames = write_csv(tmp_path / "f.csv", FRAME_COLUMNS, frames_of(goal(100, 0.9))[None, :])
    _, rows = cli.table("reproduce", "--model", out, "--frames", frames)
    states, ref, _ = tp.reproduce(frames=frames_of(goal(100, 0.9)))
    assert np.array_equal(rows[:, 0], states) and np.array_equal(rows[:, 1:5], ref)
    # score and decode read the frames of each demonstration's last columns.
    score = tp.score(demos)
    assert score.log_likelihood == pytest.approx(tp.training["log_likelihood"], rel=1e-9)
    _, cli_rows = cli.table("score", "--model", out, *files)
    assert np.array_equal(score.per_demo, cli_rows[:, 3])
    decoding = tp.decode(demos[2])
    assert decoding.states[0] == 0 and decoding.states[-1] == 4
    # The file reads back, pickles, and needs no frames for its durations.
    again = adhsmm.Model.from_json(tp.to_json())
    assert again.to_json() == tp.to_json() and again.num_frames == 2
    assert pickle.loads(pickle.dumps(tp)).to_json() == tp.to_json()
    tp.save(tmp_path / "py.json")
    assert adhsmm.load(tmp_path / "py.json").num_frames == 2
    assert len(json.loads(tp.to_json())["emissions"][0]["frames"]) == 2
    mu, _, _ = tp.durations()
    assert mu.shape == (5,)
    h = tp.forward(steps=20)
    assert h.shape == (20, 5)


def test_bad_frames_are_refused_naming_row_and_column(demos, tp):
    good = frames_of(goal(20, 0.8))
    singular = good.copy()
    singular[8:12] = [1, 2, 2, 4]
    with pytest.raises(ValueError, match=r"^frames: row 1, columns f1_a00-f1_a11: frame 1's A is singular"):
        tp.reproduce(frames=np.array([good, singular]))
    nan = good.copy()
    nan[7] = np.nan
    with pytest.raises(ValueError, match=r"^frames\[7\]: nan is not a finite number"):
        tp.reproduce(frames=nan)
    with pytest.raises(ValueError, match=r"^frames: 11 columns, expected P \(D \+ D\^2\) = 12"):
        tp.reproduce(frames=good[:11])
    for call in (lambda: tp.reproduce(), lambda: tp.retrieve([0, 1]), lambda: tp.forward(obs=np.zeros((3, 4)))):
        with pytest.raises(ValueError, match="a task-parameterised model \\(2 frames\\) needs them: pass frames="):
            call()
    with pytest.raises(ValueError, match="Filter: a task-parameterised model \\(2 frames\\) needs the frames"):
        adhsmm.Filter(tp)
    with pytest.raises(ValueError, match="OnlineController: a task-parameterised model \\(2 frames\\) needs them"):
        adhsmm.OnlineController(tp, r=0.01)
    with pytest.raises(ValueError, match="takes the frames of one step"):
        adhsmm.OnlineController(tp, r=0.01, frames=np.array([good, good]))
    with pytest.raises(ValueError, match="frames: 11 columns"):
        adhsmm.OnlineController(tp, r=0.01, frames=good[:11])
    # Ends are for a plain model: a TP model's trajectory follows its frames.
    ends = "^start and end are for a plain model; a task-parameterised model's trajectory"
    with pytest.raises(ValueError, match=ends):
        tp.reproduce(frames=good, start=[0.0, 0.0])
    with pytest.raises(ValueError, match=ends):
        adhsmm.OnlineController(tp, r=0.01, frames=good, end=[0.0, 0.0])
    with pytest.raises(ValueError, match=r"^frames: 2 rows of frames, but given takes one row \(fixed frames\)"):
        tp.given(np.array([good, good]))
    base = tp.given(good)
    with pytest.raises(ValueError, match="frames: the model is not task-parameterised"):
        base.reproduce(frames=good)
    with pytest.raises(ValueError, match="frames: the model is not task-parameterised"):
        adhsmm.OnlineController(base, r=0.01, frames=good)
    with pytest.raises(ValueError, match="set_frames: the model is not task-parameterised"):
        adhsmm.OnlineController(base, r=0.01).set_frames(good)
    # Demonstrations whose frames or columns are wrong.
    bad = demos[1].copy()
    bad[4, 10:14] = 0.0
    with pytest.raises(ValueError, match=r"demos\[1\]: row 4, columns f1_a00-f1_a11: frame 1's A is singular"):
        adhsmm.fit([demos[0], bad], states=5, nb_deriv=2, dt=DT, frames=2)
    with pytest.raises(ValueError, match=r"demos\[0\]: 13 columns do not split into D positions"):
        adhsmm.fit([d[:, 1:] for d in demos], states=5, nb_deriv=2, dt=DT, frames=2)
    with_u = [np.insert(d, 2, 0.5, axis=1) for d in demos]
    with pytest.raises(ValueError, match="input column 5 is a frame column: the last 12 of the 15"):
        adhsmm.fit(with_u, states=5, nb_deriv=2, dt=DT, frames=2, input_cols=[5])


def drive(ctrl, moved=None, steps=600):
    """A point mass from the origin until the task is done; the goal frame
    moved to ``moved`` at step 20 if given. The final position."""
    xi = np.zeros(4)
    for t in range(steps):
        if moved is not None and t == 20:
            ctrl.set_frames(frames_of(moved))
        nu = ctrl.step(xi)
        if ctrl.finished:
            break
        xi[:2] += DT * xi[2:] + 0.5 * DT * DT * nu
        xi[2:] += DT * nu
    return xi[:2]


def test_the_online_controller_takes_frames_and_new_ones(tp):
    for g in [goal(20, 0.8), goal(100, 0.7)]:
        ctrl = adhsmm.OnlineController(tp, r=1e-4, frames=frames_of(g))
        assert np.allclose(ctrl.frames, frames_of(g))
        end = drive(ctrl)
        assert np.hypot(*(end - g)) < 0.05, (end, g)
    # The goal moves while the robot is on its way: it follows.
    start, moved = goal(-40, 0.7), goal(30, 0.9)
    ctrl = adhsmm.OnlineController(tp, r=1e-4, frames=frames_of(start))
    end = drive(ctrl, moved=moved)
    assert np.hypot(*(end - moved)) < 0.05, (end, moved)
    assert np.allclose(ctrl.frames, frames_of(moved))
    # The same steps as the plain controller of the situation's model, up
    # to round-off (its filter scores the observation in every frame, the
    # plain one in the base frame: without observations they agree).
    g = goal(20, 0.8)
    a = adhsmm.OnlineController(tp, r=1e-4, frames=frames_of(g))
    b = adhsmm.OnlineController(tp.given(frames_of(g)), r=1e-4)
    xi = np.zeros(4)
    for _ in range(30):
        nu_a, nu_b = a.step(xi), b.step(xi)
        assert np.allclose(nu_a, nu_b, rtol=1e-9, atol=1e-12)
        assert np.allclose(a.reference, b.reference, rtol=1e-9, atol=1e-12)
        xi[:2] += DT * xi[2:] + 0.5 * DT * DT * nu_a
        xi[2:] += DT * nu_a


def test_the_estimator_takes_frames(demos, tp):
    est = adhsmm.ADHSMM(n_states=5, nb_deriv=2, dt=DT, frames=2).fit(demos)
    assert est.get_params()["frames"] == 2 and "frames=2" in repr(est)
    assert est.model_.num_frames == 2
    # The estimator's fit is fit(..., frames=2)'s, score reads each
    # demonstration's own frames.
    assert est.score(demos) == pytest.approx(float(tp.score(demos)), rel=1e-12)
    g = goal(20, 0.8)
    _, reference, _ = est.reproduce(frames=frames_of(g))
    assert np.hypot(*(reference[-1, :2] - g)) < 0.05
