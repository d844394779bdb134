"""Every function against the `adhsmm` command line on the same inputs:
the same numbers to the last bit, the same model file byte for byte."""

import json
import logging
import threading

import numpy as np
import pytest

import adhsmm
from conftest import same, write_csv


def test_fit_writes_the_cli_model_file_byte_for_byte(files, tmp_path):
    model = adhsmm.fit(files["lasa_demos"], 6, 2, files["lasa_dt"])
    model.save(tmp_path / "py.json")
    assert (tmp_path / "py.json").read_bytes() == files["lasa_model"].read_bytes()
    assert model.to_json().encode() == files["lasa_model"].read_bytes()


def test_fit_with_input_columns_and_options(files, tmp_path, cli):
    model = adhsmm.fit(files["reach_demos"], 3, 2, 0.04, input_cols=[0], seed=5)
    model.save(tmp_path / "py.json")
    assert (tmp_path / "py.json").read_bytes() == files["reach_model"].read_bytes()
    assert model.input_dim == 1
    cli_full = tmp_path / "full.json"
    cli.ok(
        "fit", "--states", 2, "--nb-deriv", 1, "--dt", 0.04, "--input-cols", "u",
        "--duration-components", 2, "--topology", "full", "--seed", 9,
        "--out", cli_full, *files["reach_files"],
    )
    py_full = adhsmm.fit(
        files["reach_demos"], 2, 1, 0.04, input_cols=[0],
        duration_components=2, topology="full", seed=9,
    )
    assert py_full.to_json().encode() == cli_full.read_bytes()
    # The cap on the variance of ln d: recorded, and the same as the CLI's.
    cli_cap = tmp_path / "cap.json"
    cli.ok(
        "fit", "--states", 3, "--nb-deriv", 2, "--dt", 0.04, "--input-cols", "u",
        "--duration-var-max", 0.2, "--out", cli_cap, *files["reach_files"],
    )
    py_cap = adhsmm.fit(files["reach_demos"], 3, 2, 0.04, input_cols=[0], duration_var_max=0.2)
    assert py_cap.to_json().encode() == cli_cap.read_bytes()
    assert py_cap.training["duration_var_max"] == 0.2
    assert adhsmm.ADHSMM(n_states=3, dt=0.04, input_cols=[0], duration_var_max=0.2).fit(
        files["reach_demos"]
    ).model_.to_json() == py_cap.to_json()
    with pytest.raises(ValueError, match="duration_var_max"):
        adhsmm.fit(files["reach_demos"], 3, 2, 0.04, input_cols=[0], duration_var_max=-1.0)


def test_load_save_round_trip_and_properties(files, tmp_path):
    model = adhsmm.load(files["reach_model"])
    model.save(tmp_path / "again.json")
    assert (tmp_path / "again.json").read_bytes() == files["reach_model"].read_bytes()
    doc = json.loads(files["reach_model"].read_text())
    assert (model.num_states, model.nb_deriv, model.dt) == (3, 2, doc["dt"])
    assert (model.input_dim, model.dim, model.emission_dim) == (1, 1, 2)
    same(model.prior, doc["prior"])
    same(model.transition, doc["transition"])
    same(model.means, [e["mean"] for e in doc["emissions"]])
    same(model.covariances, [e["cov"] for e in doc["emissions"]])
    assert "num_states=3" in repr(model)


def test_durations(files, tmp_path, cli):
    model = adhsmm.load(files["reach_model"])
    us = [0.5, 1.7, 3.0]
    upath = write_csv(tmp_path / "u.csv", ["u"], np.array(us)[:, None])
    header, rows = cli.table("durations", "--model", files["reach_model"], "--input", upath)
    assert header == ["t", "state", "mu", "var", "dmax"]
    for t, u in enumerate(us):
        mu, var, dmax = model.durations(np.array([u]))
        expected = rows[rows[:, 0] == t]
        same(mu, expected[:, 2])
        same(var, expected[:, 3])
        same(dmax, expected[:, 4])
    lognormal = adhsmm.load(files["lasa_model"])
    upath = write_csv(tmp_path / "none.csv", ["z"], [[0.0]])
    _, rows = cli.table("durations", "--model", files["lasa_model"], "--input", upath)
    mu, var, dmax = lognormal.durations()
    same(np.column_stack([mu, var, dmax]), rows[:, 2:])


def test_forward_with_and_without_observations(files, tmp_path, cli):
    model = adhsmm.load(files["reach_model"])
    demo = files["reach_demos"][2]
    x = demo[:, 1]
    obs = np.column_stack([x[:-1], np.diff(x) / 0.04])
    u = demo[:-1, :1]
    opath = write_csv(tmp_path / "o.csv", ["x0", "dx0"], obs)
    upath = write_csv(tmp_path / "u.csv", ["u"], u)
    _, h = cli.table("forward", "--model", files["reach_model"], "--obs", opath, "--input", upath)
    same(model.forward(obs=obs, inputs=u), h)
    # A one-row input is constant; the length comes from --steps.
    upath1 = write_csv(tmp_path / "u1.csv", ["u"], [[1.2]])
    _, h = cli.table("forward", "--model", files["reach_model"], "--input", upath1, "--steps", 40)
    same(model.forward(inputs=[1.2], steps=40), h)
    same(model.forward(inputs=[[1.2]], steps=40), h)
    _, h = cli.table("forward", "--model", files["lasa_model"], "--steps", 300)
    same(adhsmm.load(files["lasa_model"]).forward(steps=300), h)


def test_filter_steps_are_the_forward_variable(files):
    model = adhsmm.load(files["reach_model"])
    demo = files["reach_demos"][1]
    x = demo[:, 1]
    obs = np.column_stack([x[:-1], np.diff(x) / 0.04])
    u = demo[:-1, :1]
    h = model.forward(obs=obs, inputs=u)
    f = adhsmm.Filter(model)
    same(f.h, model.prior)
    for t in range(len(obs)):
        same(f.step(observation=obs[t], input=u[t]), h[t])
        assert not f.vanished
    assert f.steps == len(obs)
    g = adhsmm.Filter(model)
    free = model.forward(inputs=[2.0], steps=30)
    for t in range(30):
        same(g.step(input=[2.0]), free[t])


def test_filter_keeps_h_when_the_forward_variable_vanishes(files):
    model = adhsmm.load(files["lasa_model"])
    f = adhsmm.Filter(model)
    last = None
    for _ in range(20000):
        h = f.step()
        if f.vanished:
            break
        last = h
    assert f.vanished
    same(h, last)
    assert np.all(np.isfinite(h))


def test_reproduce(files, tmp_path, cli):
    for name, inputs, args in [
        ("reach_model", [1.5], ["--input", write_csv(tmp_path / "u.csv", ["u"], [[1.5]])]),
        ("lasa_model", None, []),
        ("lasa_model", None, ["--steps", 500, "--scale", 0.5]),
    ]:
        model = adhsmm.load(files[name])
        header, rows = cli.table("reproduce", "--model", files[name], *args)
        kw = {}
        if "--steps" in args:
            kw = {"steps": 500, "scale": 0.5}
        states, ref, cov = model.reproduce(inputs=inputs, **kw)
        assert states.dtype == np.int64
        d, e = model.dim, model.emission_dim
        same(states, rows[:, 0].astype(np.int64))
        same(ref, rows[:, 1 : 1 + e])
        same(cov, rows[:, 1 + e :].reshape(-1, d, d))
        assert header[0] == "state"


def test_reproduce_between_given_ends(files, cli):
    model = adhsmm.load(files["lasa_model"])
    demos = files["lasa_demos"]
    start, end = np.mean([d[0] for d in demos], axis=0), np.mean([d[-1] for d in demos], axis=0)
    plain = model.reproduce()[1]
    states, ref, cov = model.reproduce(start=start, end=end)
    # The anchored trajectory passes at the ends; eq. (19) alone starts
    # near the first state's mean.
    assert np.abs(ref[0, :2] - start).max() < 1e-3 < np.abs(plain[0, :2] - start).max()
    assert np.abs(ref[-1, :2] - end).max() < 1e-3
    args = ["--start", ",".join(repr(float(v)) for v in start),
            "--end", ",".join(repr(float(v)) for v in end)]
    _, rows = cli.table("reproduce", "--model", files["lasa_model"], *args)
    same(states, rows[:, 0].astype(np.int64))
    same(ref, rows[:, 1:5])
    same(cov, rows[:, 5:].reshape(-1, 2, 2))
    with pytest.raises(ValueError, match="start: 3 values, but the model's positions have D = 2"):
        model.reproduce(start=[0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match=r"end\[1\]: nan is not a finite number"):
        model.reproduce(end=[0.0, np.nan])
    assert cli.error("reproduce", "--model", files["lasa_model"], "--start", "0,inf") == (
        "start[1]: inf is not a finite number"
    )
    assert cli.error("reproduce", "--model", files["lasa_model"], "--end", "1") == (
        "end: 1 value, but the model's positions have D = 2"
    )
    est = adhsmm.ADHSMM(n_states=6, nb_deriv=2, dt=files["lasa_dt"]).fit(demos)
    same(est.start_, start)
    same(est.end_, end)
    same(est.reproduce(start=est.start_, end=est.end_)[1], ref)


def test_retrieve_and_lqr_gains(files, tmp_path, cli):
    model = adhsmm.load(files["lasa_model"])
    states = np.repeat(np.arange(6), 40)
    spath = write_csv(tmp_path / "s.csv", ["state"], states[:, None])
    _, rows = cli.table("retrieve", "--model", files["lasa_model"], "--states", spath, "--scale", 2.0)
    ref, cov = model.retrieve(states, scale=2.0)
    same(ref, rows[:, :4])
    same(cov, rows[:, 4:].reshape(-1, 2, 2))
    _, rows = cli.table("lqr", "--model", files["lasa_model"], "--states", spath, "--r", 0.01)
    k = model.lqr_gains(states, 0.01)
    assert k.shape == (240, 2, 4)
    same(k, rows.reshape(-1, 2, 4))
    # A list of ints or floats is the same state sequence.
    same(model.retrieve(list(map(float, states)), scale=2.0)[0], ref)


def test_arrays_are_read_only(files):
    model = adhsmm.load(files["reach_model"])
    for a in (model.prior, model.transition, model.means, model.covariances):
        assert not a.flags.writeable
        try:
            a.flat[0] = 1.0
        except ValueError:
            pass
        else:
            raise AssertionError("a model array could be written")


def test_long_computations_release_the_gil(files):
    model = adhsmm.load(files["lasa_model"])
    done = threading.Event()
    ticks = []

    states = np.repeat(np.arange(6), 50000)

    def work():
        model.retrieve(states)
        done.set()

    t = threading.Thread(target=work)
    t.start()
    while not done.is_set():
        ticks.append(1)
        done.wait(0.001)
    t.join()
    # With the GIL held through the computation this thread could not run.
    assert len(ticks) > 20, len(ticks)


def test_fit_auto_states_matches_the_cli_and_says_it_through_logging(
    files, tmp_path, cli, caplog, capfd
):
    cli_auto = tmp_path / "auto.json"
    code, _, cli_said = cli.run(
        "fit", "--states", "auto:2-3", "--nb-deriv", 2, "--dt", 0.04,
        "--input-cols", "u", "--out", cli_auto, *files["reach_files"],
    )
    assert code == 0, cli_said
    capfd.readouterr()
    with caplog.at_level(logging.INFO, logger="adhsmm"):
        py_auto = adhsmm.fit(files["reach_demos"], "auto:2-3", 2, 0.04, input_cols=[0])
    assert py_auto.to_json().encode() == cli_auto.read_bytes()
    # Nothing on the file descriptors; the notes are log records.
    assert capfd.readouterr() == ("", "")
    said = [r.getMessage() for r in caplog.records if r.name == "adhsmm"]
    assert said[0] == "fit: choosing K by BIC = -2 ln L + p ln N (HSMM likelihood)"
    assert "fit: K,log_likelihood,parameters,bic" in said
    # The command prints the same lines on stderr.
    for line in said:
        text = line[len("fit: "):]
        assert text in cli_said, (text, cli_said)
    training = py_auto.training
    assert training == json.loads(py_auto.to_json())["training"]
    records = py_auto.states_selection
    assert [r["states"] for r in records] == [2, 3]
    best = min(records, key=lambda r: r["bic"])
    assert training["states_selection"]["chosen"] == best["states"] == py_auto.num_states
    for r in records:
        assert f"{r['states']},{r['log_likelihood']!r},{r['parameters']},{r['bic']!r}" in cli_said
    # K = 3 is the top of 2-3 (the three-segment reach): said as a warning.
    warnings = [r for r in caplog.records if r.levelno == logging.WARNING]
    assert [w.getMessage().startswith("fit: K = 3 is the top of the range 2-3") for w in warnings] == [
        best["states"] == 3
    ]
    assert adhsmm.fit(files["reach_demos"], 3, 2, 0.04, input_cols=[0]).states_selection is None
