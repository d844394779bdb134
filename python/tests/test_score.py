"""Model.score and Model.decode against an enumeration of every
segmentation written here in numpy from the conventions (sections 1-3),
against the command line (the same numbers to the last bit), and on
demonstrations that outlast the model (a partial result, never nothing)."""

import itertools
import json
import math

import numpy as np
import pytest

import adhsmm
from conftest import same, write_csv


def lse(xs):
    xs = [x for x in xs if x > -math.inf]
    if not xs:
        return -math.inf
    m = max(xs)
    return m + math.log(sum(math.exp(x - m) for x in xs))


def log_pdf(x, mean, cov):
    d = np.asarray(x) - np.asarray(mean)
    cov = np.asarray(cov)
    quad = d @ np.linalg.solve(cov, d)
    return -0.5 * (quad + len(d) * math.log(2 * math.pi) + math.log(np.linalg.det(cov)))


def log_duration(mu, var, d):
    """ln N^D_d: the density of ln d over 1..dmax, normalised (section 2)."""
    dmax = max(1, math.floor(math.exp(mu + 2 * math.sqrt(var))))
    if d > dmax:
        return -math.inf
    dens = lambda n: -0.5 * (math.log(n) - mu) ** 2 / var
    return dens(d) - lse([dens(n) for n in range(1, dmax + 1)])


def random_model(rng, k, left_right):
    if left_right:
        prior = [1.0] + [0.0] * (k - 1)
        trans = [[1.0 if i == j + 1 else 0.0 for i in range(k)] for j in range(k)]
    else:
        w = rng.uniform(0.2, 1.0, k)
        prior = list(w / w.sum())
        trans = []
        for j in range(k):
            w = rng.uniform(0.2, 1.0, k)
            w[j] = 0.0
            trans.append(list(w / w.sum()) if k > 1 else [1.0])
    emissions = []
    for i in range(k):
        a, b = rng.uniform(0.2, 1.0), rng.uniform(0.5, 3.0)
        c = rng.uniform(-0.5, 0.5) * math.sqrt(a * b)
        emissions.append({"mean": [i + 0.3 * rng.standard_normal(), 0.5 * rng.standard_normal()],
                          "cov": [[a, c], [c, b]]})
    durations = [{"type": "lognormal", "mu": rng.uniform(0.0, 1.3), "var": rng.uniform(0.05, 0.8)}
                 for _ in range(k)]
    return {"format": "adhsmm/1", "nb_deriv": 2, "dt": 0.1, "prior": prior,
            "transition": trans, "emissions": emissions, "durations": durations}


def segmentations(doc, obs):
    """Every segmentation: (states, ln P(states, obs), ends in a final state
    or the model has none)."""
    k, T = len(doc["prior"]), len(obs)
    em = [[log_pdf(z, e["mean"], e["cov"]) for e in doc["emissions"]] for z in obs]
    final = [all(a == 0.0 for a in row) for row in doc["transition"]]
    ln = lambda p: math.log(p) if p > 0 else -math.inf
    out = []

    def go(path, lp):
        t0 = len(path)
        for i in range(k):
            enter = ln(doc["prior"][i]) if not path else ln(doc["transition"][path[-1]][i])
            dur = doc["durations"][i]
            for d in range(1, T - t0 + 1):
                v = lp + enter + log_duration(dur["mu"], dur["var"], d)
                v += sum(em[s][i] for s in range(t0, t0 + d))
                if v == -math.inf:
                    continue
                if t0 + d == T:
                    out.append((path + [i] * d, v, final[i] or not any(final)))
                else:
                    go(path + [i] * d, v)

    go([], 0.0)
    return out


@pytest.mark.parametrize("seed", range(8))
def test_score_and_decode_match_every_segmentation(seed, tmp_path):
    rng = np.random.default_rng(seed)
    k, left_right, rows = 1 + seed % 3, seed % 2 == 0, 3 + seed % 5
    doc = random_model(rng, k, left_right)
    (tmp_path / "m.json").write_text(json.dumps(doc))
    model = adhsmm.load(tmp_path / "m.json")
    x = np.array([t * k // rows for t in range(rows)], float) + 0.2 * rng.standard_normal(rows)
    obs = [[x[t], (x[t + 1] - x[t]) / 0.1] for t in range(rows - 1)]
    paths = segmentations(doc, obs)
    for prefix in (False, True):
        pool = [p for p in paths if prefix or p[2]]
        want = lse([p[1] for p in pool])
        s = model.score([x[:, None]], prefix=prefix)
        assert s.per_demo.shape == (1,) and s.steps.tolist() == [rows - 1]
        if want == -math.inf:
            assert s.log_likelihood == -math.inf
            continue
        assert math.isclose(float(s), want, rel_tol=1e-9), (float(s), want)
        assert s.vanished_at == [None]
        d = model.decode(x[:, None], prefix=prefix)
        best = max(pool, key=lambda p: p[1])
        assert d.states.tolist() == best[0]
        assert math.isclose(d.log_probability, best[1], rel_tol=1e-9)
        assert math.isclose(d.log_likelihood, want, rel_tol=1e-9)
        post = np.zeros((rows - 1, k))
        for path, v, _ in pool:
            post[np.arange(rows - 1), path] += math.exp(v - want)
        np.testing.assert_allclose(d.posteriors, post, atol=1e-9)
        covered = [s for s, start, n in d.segments.tolist() for _ in range(n)]
        assert covered == best[0]


def test_score_and_decode_are_the_command_lines(files, cli, tmp_path):
    model = adhsmm.load(files["reach_model"])
    demos = files["reach_demos"]
    s = model.score(demos, input_cols=[0])
    header, table = cli.table("score", "--model", files["reach_model"], "--input-cols", "u",
                              *files["reach_files"])
    assert header == ["demo", "steps", "scored_steps", "log_likelihood", "prefix_log_likelihood"]
    same(s.per_demo, table[:, 3])
    same(s.prefix_log_likelihood, table[:, 4])
    same(s.steps, table[:, 1].astype(np.int64))
    assert s.observations == int(table[:, 1].sum())
    # The model's own training data: its score is the fit's log-likelihood.
    trained = json.loads(files["reach_model"].read_text())["training"]["log_likelihood"]
    assert math.isclose(s.log_likelihood, trained, rel_tol=1e-9)
    n, p = s.observations, s.parameters
    assert math.isclose(s.bic, -2 * s.log_likelihood + p * math.log(n), rel_tol=1e-12)
    assert math.isclose(s.aic, -2 * s.log_likelihood + 2 * p, rel_tol=1e-12)
    d = model.decode(demos[2], input_cols=[0])
    header, table = cli.table("decode", "--model", files["reach_model"], "--input-cols", "u",
                              files["reach_files"][2])
    assert header == ["t", "state", "segment", "p0", "p1", "p2"]
    same(d.states, table[:, 1].astype(np.int64))
    same(d.posteriors, table[:, 3:])
    assert d.segments[:, 0].tolist() == [0, 1, 2] and d.segments[:, 2].sum() == len(d.states)
    assert d.vanished_at is None and "3 segments" in repr(d)


def short_chain(tmp_path):
    """Two states of about 3 steps each (dmax 4): 12 steps outlast them."""
    doc = {"format": "adhsmm/1", "nb_deriv": 1, "dt": 0.1, "prior": [1.0, 0.0],
           "transition": [[0.0, 1.0], [0.0, 0.0]],
           "emissions": [{"mean": [0.0], "cov": [[0.1]]}, {"mean": [1.0], "cov": [[0.1]]}],
           "durations": [{"type": "lognormal", "mu": 1.0, "var": 0.05}] * 2}
    (tmp_path / "short.json").write_text(json.dumps(doc))
    return adhsmm.load(tmp_path / "short.json")


def test_a_run_that_vanishes_gives_what_it_computed(tmp_path):
    model = short_chain(tmp_path)
    x = (np.arange(12) >= 3).astype(float)[:, None]
    with pytest.raises(adhsmm.VanishedError) as caught:
        model.forward(obs=x)
    err = caught.value
    assert isinstance(err, ValueError) and f"step {err.step}" in str(err)
    assert 2 < err.step < 12 and err.h.shape == (err.step, 2)
    same(err.h, model.forward(obs=x[: err.step]))
    s = model.score([x, x[:6]])
    assert s.vanished_at == [err.step, None]
    assert s.per_demo[0] == -math.inf and np.isfinite(s.prefix_log_likelihood).all()
    assert float(s) == -math.inf
    prefix = model.score([x[: err.step]], prefix=True)
    assert math.isclose(prefix.log_likelihood, s.prefix_log_likelihood[0], rel_tol=1e-12)
    d = model.decode(x)
    assert d.vanished_at == err.step and len(d.states) == err.step
    assert d.posteriors.shape == (err.step, 2)
    with pytest.raises(ValueError, match="prefix=True"):
        model.decode(x[:1])
    assert model.decode(x[:1], prefix=True).states.tolist() == [0]
