"""A seeded fuzz of the Python package's array readers: arrays of every
shape, dtype, layout and extreme value handed to every function that reads
one, in this interpreter under an address-space limit (what it holds at
start plus MARGIN bytes) and a 64 MiB memory budget.

A call passes when it returns finite arrays or raises ValueError or
TypeError. Anything else (another exception, an abort of the interpreter,
a non-finite number returned) is a finding. Run it as a script:

    python python/tests/fuzz_arrays.py --seconds 200 --seed 1

`cargo xtask fuzz` does so; `test_fuzz.py` runs a seeded slice in CI.
"""

import argparse
import os
import resource
import sys
import time

os.environ.setdefault("ADHSMM_MEMORY_MB", "64")
os.environ.setdefault("ADHSMM_WORK_MTERMS", "50")
os.environ.setdefault("ADHSMM_FIT_MTERMS", "200")

import numpy as np  # noqa: E402

import adhsmm  # noqa: E402

MARGIN = 1 << 30

MODEL = """{"format": "adhsmm/1", "nb_deriv": 2, "dt": 0.04,
  "prior": [1.0, 0.0], "transition": [[0.0, 1.0], [0.0, 0.0]],
  "emissions": [{"mean": [0.5, 0.0], "cov": [[0.1, 0.0], [0.0, 0.2]]},
                {"mean": [1.0, 0.0], "cov": [[0.1, 0.0], [0.0, 0.2]]}],
  "durations": [{"type": "lognormal", "mu": 2.3, "var": 0.05},
    {"type": "gmm", "input_dim": 1, "weights": [1.0],
     "means": [[12.5, 2.1]], "covs": [[[0.4, 0.02], [0.02, 0.03]]]}]}"""

VALUES = [0.0, -0.0, 1.0, 0.5, 12.5, 1e308, -1e308, 5e-324, 1e-320, np.nan, np.inf, -np.inf, 1e200]
DTYPES = [np.float64, np.float32, np.int64, np.uint8, np.int8, np.bool_, np.complex128, object]


def limit_address_space():
    with open("/proc/self/status") as f:
        held = next(int(line.split()[1]) * 1024 for line in f if line.startswith("VmSize:"))
    resource.setrlimit(resource.RLIMIT_AS, (held + MARGIN, held + MARGIN))


def draw_array(rng):
    """An array-like: a shape (some huge, by broadcasting), a dtype, values
    (some extreme), a layout (contiguous, strided, transposed), or not an
    array at all."""
    kind = rng.integers(10)
    if kind == 0:
        return [None, "x", [[1.0, "a"]], [[1.0], [1.0, 2.0]], 3.0, [], [[]]][rng.integers(7)]
    ndim = int(rng.integers(0, 4))
    shape = tuple(int(rng.choice([0, 1, 2, 3, 5, 40])) for _ in range(ndim))
    if kind == 1 and ndim > 0:
        # A broadcast view: a huge shape that holds one row.
        big = tuple(int(rng.choice([10**6, 10**9, 10**12])) if i == 0 else s for i, s in enumerate(shape))
        base = np.full(shape[1:] or (1,), float(rng.choice(VALUES)))
        return np.broadcast_to(base, big if len(big) > 1 else big + base.shape[-1:])
    dtype = DTYPES[rng.integers(len(DTYPES))]
    a = rng.choice(VALUES, size=shape) if kind < 6 else rng.normal(size=shape) + 0.5
    with np.errstate(all="ignore"):
        a = np.asarray(a).astype(dtype)
    if kind == 7 and a.ndim >= 1 and a.shape[0] > 1:
        a = a[::2]
    if kind == 8 and a.ndim == 2:
        a = a.T
    return a


def near_valid(rng, shape, low, high, integer=False):
    """An array of the shape a call expects, sometimes with one extreme
    value, another dtype or a strided layout: the accepted path, fuzzed."""
    a = rng.integers(low, high, size=shape) if integer else rng.uniform(low, high, size=shape)
    a = np.asarray(a, dtype=np.float64)
    pick = rng.integers(6)
    if pick == 0 and a.size:
        a.flat[rng.integers(a.size)] = rng.choice(VALUES)
    elif pick == 1:
        a = a.astype([np.float32, np.int64, np.uint8][rng.integers(3)])
    elif pick == 2 and a.ndim == 2:
        a = np.asfortranarray(a)
    elif pick == 3 and a.ndim >= 1 and a.shape[0] > 2:
        a = np.repeat(a, 2, axis=0)[::2]
    return a


def finite(out):
    if isinstance(out, tuple):
        return all(finite(o) for o in out)
    if isinstance(out, np.ndarray) and out.dtype.kind in "fc":
        return bool(np.isfinite(out).all())
    return True


def fuzz(seconds, seed, cases=None):
    rng = np.random.default_rng(seed)
    path = os.path.join(os.environ.get("TMPDIR", "/tmp"), f"fuzz-model-{os.getpid()}.json")
    with open(path, "w") as f:
        f.write(MODEL)
    model = adhsmm.load(path)
    os.remove(path)
    calls = {
        "forward(obs)": lambda a, b: model.forward(obs=a, inputs=b),
        "forward(inputs)": lambda a, b: model.forward(inputs=a, steps=5),
        "reproduce": lambda a, b: model.reproduce(inputs=a, steps=int(rng.integers(0, 30))),
        "retrieve": lambda a, b: model.retrieve(a),
        "lqr_gains": lambda a, b: model.lqr_gains(a, 0.1),
        "durations": lambda a, b: model.durations(a),
        "fit": lambda a, b: adhsmm.fit([a], 2, 1, 0.1),
        # -inf is a score's answer for a demonstration the model cannot produce; NaN never is.
        "score": lambda a, b: tuple(
            np.where(np.isneginf(x), 0.0, x)
            for s in [model.score([a], input_cols=[1], prefix=bool(rng.integers(2)))]
            for x in (s.per_demo, s.prefix_log_likelihood)
        ),
        "decode": lambda a, b: (lambda d: (d.posteriors, d.states))(
            model.decode(a, input_cols=[1], prefix=bool(rng.integers(2)))
        ),
        "Filter.step": lambda a, b: adhsmm.Filter(model).step(observation=a, input=b),
        "OnlineController.step": lambda a, b: adhsmm.OnlineController(model, 0.1).step(a, input=b),
    }
    # The shapes each call expects: (first argument, second argument).
    valid = {
        "forward(obs)": lambda t: (near_valid(rng, (t, 2), 0, 1.5), near_valid(rng, (t, 1), 11, 14)),
        "forward(inputs)": lambda t: (near_valid(rng, (t, 1), 11, 14), None),
        "reproduce": lambda t: (near_valid(rng, (1, 1), 11, 14), None),
        "retrieve": lambda t: (np.sort(near_valid(rng, (t,), 0, 2, True)), None),
        "lqr_gains": lambda t: (np.sort(near_valid(rng, (t,), 0, 2, True)), None),
        "durations": lambda t: (near_valid(rng, (1,), 11, 14), None),
        "fit": lambda t: (near_valid(rng, (t + 10, 1), 0, 2), None),
        "score": lambda t: (np.column_stack([near_valid(rng, (t + 2,), 0, 1.5), near_valid(rng, (t + 2,), 11, 14)]), None),
        "decode": lambda t: (np.column_stack([near_valid(rng, (t + 2,), 0, 1.5), near_valid(rng, (t + 2,), 11, 14)]), None),
        "Filter.step": lambda t: (near_valid(rng, (2,), 0, 1.5), near_valid(rng, (1,), 11, 14)),
        "OnlineController.step": lambda t: (near_valid(rng, (2,), 0, 1.5), near_valid(rng, (1,), 11, 14)),
    }
    names = list(calls)
    findings, done, refused = [], 0, 0
    start = time.monotonic()
    while time.monotonic() - start < seconds and (cases is None or done < cases):
        name = names[rng.integers(len(names))]
        if rng.integers(2):
            a, b = valid[name](int(rng.integers(1, 60)))
        else:
            a, b = draw_array(rng), draw_array(rng)
        done += 1
        try:
            out = calls[name](a, b)
        except (ValueError, TypeError):
            refused += 1
            continue
        except Exception as e:  # noqa: BLE001 - every other exception is a finding
            findings.append(f"{name}: {type(e).__name__}: {e} on {describe(a)}, {describe(b)}")
            continue
        if not finite(out):
            findings.append(f"{name}: non-finite output on {describe(a)}, {describe(b)}")
    return done, refused, findings


def describe(a):
    if isinstance(a, np.ndarray):
        return f"array shape {a.shape} dtype {a.dtype} strides {a.strides}"
    return repr(a)[:60]


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--seconds", type=float, default=60.0)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--cases", type=int, default=None)
    args = parser.parse_args()
    limit_address_space()
    done, refused, findings = fuzz(args.seconds, args.seed, args.cases)
    print(f"fuzz_arrays: {done} calls, {refused} refused, {len(findings)} findings")
    for f in findings:
        print("  " + f)
    sys.exit(1 if findings else 0)


if __name__ == "__main__":
    main()
