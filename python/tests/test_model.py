"""A Model from its text, from arrays (parameters learned elsewhere), and
through pickle and copy: the same model file byte for byte, validated as
the file reader validates it."""

import copy
import json
import pickle

import numpy as np
import pytest

import adhsmm
from conftest import same, write_csv


def test_from_json_is_the_inverse_of_to_json(files):
    for path in (files["reach_model"], files["lasa_model"]):
        model = adhsmm.load(path)
        again = adhsmm.Model.from_json(model.to_json())
        assert again.to_json().encode() == path.read_bytes()
        assert again.training == model.training


def test_pickle_and_deepcopy_keep_the_model(files):
    model = adhsmm.load(files["reach_model"])
    for other in (pickle.loads(pickle.dumps(model)), copy.deepcopy(model), copy.copy(model)):
        assert other.to_json() == model.to_json()
        same(other.forward(steps=40, inputs=[1.0]), model.forward(steps=40, inputs=[1.0]))


def test_a_model_from_arrays_is_the_file_without_its_training(files, tmp_path, cli):
    model = adhsmm.load(files["reach_model"])
    built = adhsmm.Model.from_arrays(
        model.prior, model.transition, model.means, model.covariances,
        model.duration_models, model.nb_deriv, model.dt,
    )
    doc = json.loads(model.to_json())
    del doc["training"]
    assert json.loads(built.to_json()) == doc
    assert built.training is None and built.states_selection is None
    built.save(tmp_path / "built.json")
    assert adhsmm.load(tmp_path / "built.json").to_json() == built.to_json()
    # The command reads it as Python does.
    u = write_csv(tmp_path / "u.csv", ["u"], [[1.5]])
    _, h = cli.table("forward", "--model", tmp_path / "built.json", "--input", u, "--steps", 30)
    same(built.forward(inputs=[1.5], steps=30), h)


def test_parameters_from_another_toolbox_come_in():
    # An HMM as hmmlearn holds it (startprob_, transmat_, means_, covars_),
    # given lognormal durations of log d ~ N(ln 10, 0.1) per state.
    startprob = np.array([1.0, 0.0, 0.0])
    transmat = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [0.0, 0.0, 0.0]])
    means = np.array([[0.0, 0.0], [1.0, 0.5], [2.0, 0.0]])
    covars = np.stack([np.diag([0.05, 0.2])] * 3)
    durations = np.column_stack([np.full(3, np.log(10.0)), np.full(3, 0.1)])
    model = adhsmm.Model.from_arrays(startprob, transmat, means, covars, durations, 2, 0.1)
    assert (model.num_states, model.dim, model.nb_deriv, model.input_dim) == (3, 1, 2, 0)
    entries = model.duration_models
    assert entries == [{"type": "lognormal", "mu": np.log(10.0), "var": 0.1}] * 3
    states, reference, _ = model.reproduce()
    # Each state holds about its median, 10 steps; the reference goes 0 -> 2.
    assert states[0] == 0 and states[-1] == 2 and 25 <= len(states) <= 40
    assert abs(reference[0, 0]) < 0.3 and abs(reference[-1, 0] - 2.0) < 0.3
    same(
        adhsmm.Model.from_arrays(startprob, transmat, means, covars, entries, 2, 0.1).to_json(),
        model.to_json(),
    )


@pytest.mark.parametrize(
    "change, message",
    [
        ({"covariances": [[[-0.1]], [[0.1]]]}, "emissions[0].cov: not positive definite"),
        ({"prior": [0.5, 0.6]}, "prior: sums to 1.1, expected 1"),
        ({"means": [[0.0], [np.nan]]}, "means[1, 0]: nan is not a finite number"),
        ({"transition": [[0, 1]]}, "transition: 1 row, expected K = 2"),
        ({"durations": [[2.0], [1.0]]}, "durations: a (K, 2) array of (mu, var)"),
        ({"durations": [{"type": "x"}, {}]}, 'durations[0].type: "x" is not'),
        ({"dt": float("inf")}, "dt: inf is not finite"),
        ({"means": np.zeros((2, 1, 1))}, "means: a 3-D array, expected 2-D"),
    ],
)
def test_bad_parameters_are_refused_naming_the_field(change, message):
    args = dict(
        prior=[1, 0], transition=[[0, 1], [0, 0]], means=[[0.0], [1.0]],
        covariances=[[[0.1]], [[0.1]]], durations=[[2.0, 0.1], [2.0, 0.1]],
        nb_deriv=1, dt=0.1,
    )
    args.update(change)
    with pytest.raises(ValueError) as e:
        adhsmm.Model.from_arrays(**args)
    assert message in str(e.value)
