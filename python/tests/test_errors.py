"""Bad input raises ValueError with the message the CLI prints for the same
input (a file's path replaced by the argument's name), never a crash."""

import json
import os

import numpy as np
import pytest

import adhsmm
from conftest import write_csv


def refused(call, *args, **kwargs):
    with pytest.raises(ValueError) as e:
        call(*args, **kwargs)
    message = str(e.value)
    assert "\n" not in message and message
    return message


def test_bad_model_files(files, tmp_path, cli):
    doc = json.loads(files["lasa_model"].read_text())
    doc["emissions"][3]["cov"] = [[1.0, 2.0], [2.0, 1.0]] + doc["emissions"][3]["cov"][2:]
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(doc))
    expected = cli.error("forward", "--model", bad, "--steps", 3)
    assert "emissions[3].cov" in expected
    assert refused(adhsmm.load, bad) == expected
    missing = tmp_path / "missing.json"
    assert refused(adhsmm.load, missing) == cli.error("forward", "--model", missing, "--steps", 3)
    text = tmp_path / "text.json"
    text.write_text("not json")
    assert refused(adhsmm.load, str(text)) == cli.error("forward", "--model", text, "--steps", 3)


def test_forward_errors(files, tmp_path, cli):
    m = files["reach_model"]
    model = adhsmm.load(m)
    obs = np.zeros((5, 3))
    opath = write_csv(tmp_path / "obs", ["a", "b", "c"], obs)
    assert refused(model.forward, obs=obs) == cli.error(
        "forward", "--model", m, "--obs", opath
    ).replace(str(opath), "obs")
    u = np.ones((4, 1))
    upath = write_csv(tmp_path / "inputs", ["u"], u)
    assert refused(model.forward, inputs=u, steps=7) == cli.error(
        "forward", "--model", m, "--input", upath, "--steps", 7
    )
    assert refused(model.forward, inputs=np.ones((4, 2))) == cli.error(
        "forward", "--model", m,
        "--input", write_csv(tmp_path / "inputs", ["u", "v"], np.ones((4, 2))),
    ).replace(str(tmp_path / "inputs"), "inputs")
    assert refused(model.forward) == cli.error("forward", "--model", m)
    assert refused(model.forward, inputs=[1.0], steps=0) == cli.error(
        "forward", "--model", m, "--input", write_csv(tmp_path / "u1", ["u"], [[1.0]]),
        "--steps", 0,
    )
    lasa = adhsmm.load(files["lasa_model"])
    assert refused(lasa.forward, steps=20000) == cli.error(
        "forward", "--model", files["lasa_model"], "--steps", 20000
    )
    assert "vanish" in refused(lasa.forward, steps=20000)
    # Not CSV-expressible: values the CLI's parser refuses, shapes, types.
    assert "is not a finite number" in refused(model.forward, inputs=[[1.0], [np.nan]])
    assert "inputs[1, 0]: nan is not a finite number" in refused(model.forward, inputs=[[1.0], [np.nan]])
    assert "3-D" in refused(model.forward, obs=np.zeros((2, 2, 2)))
    assert "obs" in refused(model.forward, obs=[["a", "b"]])
    assert "steps" in refused(model.forward, inputs=[1.0], steps=-1)


def test_retrieve_and_lqr_errors(files, tmp_path, cli):
    m = files["lasa_model"]
    model = adhsmm.load(m)
    states = np.array([0, 1, 6, 2])
    spath = write_csv(tmp_path / "states", ["state"], states[:, None])
    expected = cli.error("retrieve", "--model", m, "--states", spath)
    assert refused(model.retrieve, states) == expected.as_rows(spath, "states")
    assert refused(model.retrieve, [0, 1.5]).startswith("states[1]: 1.5 is not a state index")
    assert refused(model.retrieve, [0, -1]).startswith("states[1]: -1 is not a state index")
    assert "1-D" in refused(model.retrieve, [[0, 1]])
    ok = write_csv(tmp_path / "ok", ["state"], [[0], [1], [1]])
    assert refused(model.retrieve, [0, 1, 1], scale=-1.0) == cli.error(
        "retrieve", "--model", m, "--states", ok, "--scale", -1
    )
    assert refused(model.lqr_gains, [0, 1, 1], 0.0) == cli.error(
        "lqr", "--model", m, "--states", ok, "--r", 0
    )
    assert refused(model.lqr_gains, [0, 1, 1], float("nan")) == cli.error(
        "lqr", "--model", m, "--states", ok, "--r", "NaN"
    )


def test_durations_and_reproduce_errors(files, tmp_path, cli):
    m = files["reach_model"]
    model = adhsmm.load(m)
    upath = write_csv(tmp_path / "u", ["u", "v"], [[1.0, 2.0]])
    assert refused(model.durations, [1.0, 2.0]) == cli.error(
        "durations", "--model", m, "--input", upath
    ).replace(str(upath), "u")
    assert "u: 0 columns" in refused(model.durations)
    # Without its learned range, an input that far overflows eq. (5)-(9) ...
    doc = json.loads(m.read_text())
    for d in doc["durations"]:
        del d["learned_range"]
    bare = tmp_path / "bare.json"
    bare.write_text(json.dumps(doc))
    huge = write_csv(tmp_path / "huge", ["u"], [[1e300]])
    assert refused(adhsmm.load(bare).durations, [1e300]) == cli.error(
        "durations", "--model", bare, "--input", huge
    ).replace(str(huge), "u")
    # ... with it, the input is clamped to the range + 50 % of its width.
    far = model.durations([1e300])
    assert np.all(np.isfinite(far)) and np.array_equal(far, model.durations([1e6]))
    lasa = files["lasa_model"]
    assert refused(adhsmm.load(lasa).reproduce, steps=0) == cli.error(
        "reproduce", "--model", lasa, "--steps", 0
    )
    assert refused(model.reproduce, inputs=[[1.0, 2.0]]) == cli.error(
        "reproduce", "--model", m, "--input", upath
    ).replace(str(upath), "inputs")


def test_fit_errors(files, tmp_path, cli):
    demos = files["lasa_demos"]
    dt = files["lasa_dt"]
    fargs = ["--dt", dt, "--out", tmp_path / "x.json", *files["lasa_files"]]
    assert refused(adhsmm.fit, demos, 0, 2, dt) == cli.error(
        "fit", "--states", 0, "--nb-deriv", 2, *fargs
    )
    assert refused(adhsmm.fit, demos, 4, 4, dt) == cli.error(
        "fit", "--states", 4, "--nb-deriv", 4, *fargs
    )
    assert refused(adhsmm.fit, demos, 4, 2, -1.0) == cli.error(
        "fit", "--states", 4, "--nb-deriv", 2, "--dt", -1, "--out", tmp_path / "x.json",
        *files["lasa_files"],
    )
    assert refused(adhsmm.fit, demos, 4, 2, dt, duration_components=0) == cli.error(
        "fit", "--states", 4, "--nb-deriv", 2, "--duration-components", 0, *fargs
    )
    assert "topology" in refused(adhsmm.fit, demos, 4, 2, dt, topology="ring")
    assert refused(adhsmm.fit, demos, 4, 2, dt, input_cols=[5]) == cli.error(
        "fit", "--states", 4, "--nb-deriv", 2, "--input-cols", "5", *fargs
    ).replace(str(files["lasa_files"][0]), "demos[0]")
    assert refused(adhsmm.fit, [], 4, 2, dt) == "no demonstration given"
    assert "states" in refused(adhsmm.fit, demos, -3, 2, dt)
    assert "demos[1]" in refused(adhsmm.fit, [demos[0], demos[1][:, 0]], 4, 2, dt)
    assert "demos[0][0, 0]: inf is not a finite number" in refused(
        adhsmm.fit, [np.full((30, 2), np.inf)], 2, 2, dt
    )


def test_filter_errors(files):
    model = adhsmm.load(files["reach_model"])
    f = adhsmm.Filter(model)
    assert "input" in refused(f.step)
    assert "observation" in refused(f.step, observation=[1.0, 2.0, 3.0], input=[1.0])
    assert "observation" in refused(f.step, observation=[np.nan, 0.0], input=[1.0])
    # The samples are keywords: a positional one is a TypeError.
    with pytest.raises(TypeError):
        f.step([0.0, 0.0], [1.0])
    # Refused steps leave the filter as it was.
    assert f.steps == 0
    f.step(observation=[0.0, 0.0], input=[1.0])
    assert f.steps == 1


def test_empty_arrays_are_files_without_rows(files, tmp_path, cli):
    m = files["lasa_model"]
    model = adhsmm.load(m)
    opath = write_csv(tmp_path / "obs", ["a", "b", "c", "d"], np.zeros((0, 4)))
    assert refused(model.forward, obs=np.zeros((0, 4))) == cli.error(
        "forward", "--model", m, "--obs", opath
    ).replace(str(opath), "obs")
    spath = tmp_path / "states"
    spath.write_text("state\n")
    assert refused(model.retrieve, []) == cli.error(
        "retrieve", "--model", m, "--states", spath
    ).replace(str(spath), "states")


def test_arrays_are_checked_before_they_are_copied(files):
    model = adhsmm.load(files["reach_model"])
    # Shapes far over the memory budget: refused from the shape alone (a
    # zero-width or broadcast array takes no memory until it is copied).
    huge = refused(adhsmm.fit, [np.empty((10**12, 0))], 2, 1, 0.1)
    assert "memory budget" in huge and "shape [1000000000000, 0]" in huge
    wide = np.broadcast_to(np.zeros(2), (10**9, 2))
    assert "memory budget" in refused(model.forward, obs=wide)
    # Complex, boolean and text arrays are not real numbers.
    for bad in (np.zeros((3, 2), dtype=complex), np.zeros((3, 2), dtype=bool), [["a", "b"]]):
        message = refused(model.forward, obs=bad)
        assert message.startswith("obs: an array of") and "expected real numbers" in message


LIMITED = r"""
import resource, sys
import numpy as np
import adhsmm
held = next(int(l.split()[1]) * 1024 for l in open("/proc/self/status") if l.startswith("VmSize:"))
resource.setrlimit(resource.RLIMIT_AS, (held + MARGIN, held + MARGIN))
model = adhsmm.load(sys.argv[1])
calls = {
    "fit_zero_width": lambda: adhsmm.fit([np.empty((10**12, 0))], 2, 1, 0.1),
    "forward_broadcast": lambda: model.forward(obs=np.broadcast_to(np.zeros(2), (10**9, 2))),
    "retrieve_long": lambda: model.retrieve(np.zeros(3 * 10**7, dtype=np.int64)),
    "load_many_values": lambda: adhsmm.load(sys.argv[2]),
}
for name, call in calls.items():
    try:
        call()
        print(name, "ran")
    except ValueError as e:
        print(name, "refused:", e)
"""


def test_hostile_inputs_are_refused_within_an_address_space_limit(files, tmp_path):
    """Run in a child interpreter whose address space is capped (1.5 GB
    over what it holds at start): an allocation that is not checked first
    aborts the child, and the test sees the signal."""
    import subprocess
    import sys

    values = tmp_path / "values.json"
    zeros = ",".join(["0"] * 20_000_000)
    values.write_text('{"format": "adhsmm/1", "nb_deriv": 1, "dt": 0.1, "prior": [' + zeros + "]}")
    script = LIMITED.replace("MARGIN", str(3 << 29))
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1")
    run = subprocess.run(
        [sys.executable, "-c", script, str(files["reach_model"]), str(values)],
        capture_output=True, text=True, env=env, timeout=300,
    )
    assert run.returncode == 0, run.stderr[-2000:]
    lines = dict(line.split(" ", 1) for line in run.stdout.splitlines())
    assert set(lines) == {"fit_zero_width", "forward_broadcast", "retrieve_long", "load_many_values"}
    for name, said in lines.items():
        assert said.startswith("refused:") and "memory budget" in said, (name, said)
    assert "20000005 JSON values" in lines["load_many_values"]


def test_interrupts_and_bools_are_not_taken_for_values(files):
    model = adhsmm.load(files["reach_model"])

    class Raising:
        def __init__(self, error):
            self.error = error

        def __array__(self, dtype=None, copy=None):
            raise self.error

    # Ctrl-C and an exhausted interpreter propagate as they are; an error
    # about the value becomes the ValueError naming the argument.
    with pytest.raises(KeyboardInterrupt):
        model.forward(obs=Raising(KeyboardInterrupt()))
    with pytest.raises(MemoryError):
        model.retrieve(Raising(MemoryError()))
    assert refused(model.forward, obs=Raising(RuntimeError("bad"))) == "obs: RuntimeError: bad"
    # A bool is not a whole number, though Python counts it as an int.
    for call in (
        lambda: model.forward(steps=True),
        lambda: model.reproduce(steps=False),
        lambda: adhsmm.fit([np.zeros((20, 1))], 2, True, 0.1),
        lambda: adhsmm.OnlineController(model, 0.1, past=True),
    ):
        with pytest.raises(TypeError, match="not a bool"):
            call()
