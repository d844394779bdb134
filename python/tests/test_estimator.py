"""adhsmm.ADHSMM, the estimator: the same model as adhsmm.fit, the
parameter protocol, names or indices for the input columns, pickling, and
samples whose visits follow the model's durations."""

import copy
import doctest
import math
import pickle

import numpy as np
import pytest

import adhsmm
import adhsmm.estimator
from conftest import same


def test_the_docstring_example_runs():
    failed, tried = doctest.testmod(adhsmm.estimator)
    assert tried > 0 and failed == 0


def test_fit_is_adhsmm_fit_and_the_calls_are_the_models(files):
    est = adhsmm.ADHSMM(n_states=3, nb_deriv=2, dt=0.04, input_cols=[0], seed=5)
    assert est.fit(files["reach_demos"]) is est
    assert est.model_.to_json().encode() == files["reach_model"].read_bytes()
    model = est.model_
    demos = files["reach_demos"]
    assert est.score(demos) == float(model.score(demos, input_cols=[0]))
    assert est.score(demos[1]) == model.score([demos[1]], input_cols=[0]).per_demo[0]
    assert est.bic(demos) == model.score(demos, input_cols=[0]).bic
    same(est.predict(demos[2]), model.decode(demos[2], input_cols=[0]).states)
    same(est.predict_proba(demos[2]), model.decode(demos[2], input_cols=[0]).posteriors)
    same(est.means_, model.means)
    same(est.transmat_, model.transition)
    same(est.startprob_, model.prior)
    same(est.covariances_, model.covariances)
    assert est.durations_ == model.duration_models
    same(est.reproduce(inputs=[1.0])[0], model.reproduce(inputs=[1.0])[0])


class Frame:
    """A table with named columns, as a pandas DataFrame is to numpy."""

    def __init__(self, values, columns):
        self.values, self.columns = np.asarray(values), list(columns)

    def __array__(self, dtype=None, copy=None):
        return self.values if dtype is None else self.values.astype(dtype)


def test_input_columns_by_name_or_index(files):
    demos = files["reach_demos"]
    by_index = adhsmm.ADHSMM(n_states=3, nb_deriv=2, dt=0.04, input_cols=[0], seed=5).fit(demos)
    named = adhsmm.ADHSMM(n_states=3, nb_deriv=2, dt=0.04, input_cols=["u"],
                          columns=["u", "x"], seed=5).fit(demos)
    frames = [Frame(d, ["u", "x"]) for d in demos]
    framed = adhsmm.ADHSMM(n_states=3, nb_deriv=2, dt=0.04, input_cols=["u"], seed=5).fit(frames)
    assert named.model_.to_json() == by_index.model_.to_json() == framed.model_.to_json()
    assert framed.score(frames) == by_index.score(demos)
    with pytest.raises(ValueError, match="'v' is not a column name"):
        adhsmm.ADHSMM(n_states=3, nb_deriv=2, dt=0.04, input_cols=["v"]).fit(frames)
    with pytest.raises(ValueError, match="none given"):
        adhsmm.ADHSMM(n_states=3, nb_deriv=2, dt=0.04, input_cols=["u"]).fit(demos)


def test_parameters_protocol_and_pickling(files):
    est = adhsmm.ADHSMM(n_states=3, nb_deriv=2, dt=0.04)
    params = est.get_params()
    assert params["n_states"] == 3 and params["topology"] == "left-right"
    clone = adhsmm.ADHSMM(**params)
    assert clone.get_params() == params
    assert est.set_params(n_states=4, seed=2) is est and est.n_states == 4
    assert repr(est) == "ADHSMM(n_states=4, dt=0.04, seed=2)"
    with pytest.raises(ValueError, match="states_: not a parameter"):
        est.set_params(states_=1)
    with pytest.raises(AttributeError, match="not fitted yet"):
        est.model_
    est.set_params(n_states=3, input_cols=[0], seed=5).fit(files["reach_demos"])
    for other in (pickle.loads(pickle.dumps(est)), copy.deepcopy(est)):
        assert other.get_params() == est.get_params()
        assert other.model_.to_json() == est.model_.to_json()


def test_samples_follow_the_models_durations():
    # Three states of medians 5, 12 and 8 steps, log d variance 0.05.
    mu = np.log([5.0, 12.0, 8.0])
    model = adhsmm.Model.from_arrays(
        [1.0, 0.0, 0.0], [[0, 1, 0], [0, 0, 1], [0, 0, 0]],
        [[0.0], [1.0], [2.0]], [[[0.01]], [[0.02]], [[0.01]]],
        np.column_stack([mu, np.full(3, 0.05)]), 1, 0.1,
    )
    est = adhsmm.ADHSMM.from_model(model)
    assert est.get_params()["n_states"] == 3 and est.model_ is model
    samples = est.sample(400, random_state=1)
    _, var, dmax = model.durations()
    for i in range(3):
        lengths = np.array([np.sum(s == i) for s, _ in samples])
        # The model's own distribution of d: N(ln d | mu, var) over 1..dmax, normalised.
        d = np.arange(1, int(dmax[i]) + 1)
        w = np.exp(-0.5 * (np.log(d) - mu[i]) ** 2 / var[i])
        w /= w.sum()
        mean, sd = (w * d).sum(), math.sqrt((w * d * d).sum() - (w * d).sum() ** 2)
        # The sample mean within 4 standard errors; lengths within 1..dmax.
        assert abs(lengths.mean() - mean) < 4 * sd / math.sqrt(len(lengths)), (i, lengths.mean(), mean)
        assert lengths.min() >= 1 and lengths.max() <= dmax[i]
    # The states run 0, 1, 2 in order; the observations follow the emissions.
    states, obs = samples[0]
    assert np.all(np.diff(states) >= 0) and states[0] == 0 and states[-1] == 2
    every = np.concatenate([o[s == 1] for s, o in samples])
    assert abs(every.mean() - 1.0) < 0.01 and abs(every.var() - 0.02) < 0.003
    # The same seed, the same draws; a model without a final state needs steps.
    same(est.sample(3, random_state=7)[2][1], est.sample(3, random_state=7)[2][1])
    cycle = adhsmm.Model.from_arrays(
        [0.5, 0.5], [[0, 1], [1, 0]], [[0.0], [1.0]], [[[0.1]], [[0.1]]],
        [[1.5, 0.1], [1.5, 0.1]], 1, 0.1,
    )
    est = adhsmm.ADHSMM.from_model(cycle)
    with pytest.raises(ValueError, match="needs a number of steps"):
        est.sample(1)
    assert [len(s) for s, _ in est.sample(2, steps=50, random_state=0)] == [50, 50]
