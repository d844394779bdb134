"""Shared helpers: the `adhsmm` binary (the reference every test compares
with), CSV files in and out, and a few models fitted once per session."""

import os
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

import adhsmm

ROOT = Path(__file__).resolve().parents[2]
LASA = ROOT / "data" / "lasa"


def _binary():
    env = os.environ.get("ADHSMM_BIN")
    if env:
        return Path(env)
    for profile in ("release", "debug"):
        path = ROOT / "target" / profile / "adhsmm"
        if path.exists():
            return path
    found = shutil.which("adhsmm")
    if found:
        return Path(found)
    pytest.exit(
        "the adhsmm binary is needed to compare with: `cargo build` at the "
        "repository root, or set ADHSMM_BIN",
        returncode=2,
    )


class Cli:
    """Runs the `adhsmm` command line."""

    def __init__(self, path):
        self.path = path

    def run(self, *args):
        p = subprocess.run(
            [str(self.path), *map(str, args)], capture_output=True, text=True
        )
        return p.returncode, p.stdout, p.stderr

    def ok(self, *args):
        code, out, err = self.run(*args)
        assert code == 0, err
        return out

    def table(self, *args):
        """The CSV on stdout: header and a float64 array (numbers read back
        exactly: the CLI prints the shortest text that round-trips)."""
        lines = self.ok(*args).strip().splitlines()
        header = lines[0].split(",")
        rows = [[float(v) for v in line.split(",")] for line in lines[1:]]
        return header, np.array(rows, dtype=np.float64).reshape(len(rows), len(header))

    def error(self, *args):
        """The one-line message of a refused run, without the `adhsmm: ` prefix."""
        code, out, err = self.run(*args)
        assert code == 2, (code, out, err)
        # (stdout may hold a header written before the error)
        lines = err.strip().splitlines()
        assert len(lines) == 1, err
        assert lines[0].startswith("adhsmm: ")
        return Printed(lines[0][len("adhsmm: "):])


# The CLI prints a word longer than 64 characters (a long path) as its first
# 48 characters, "...", and its length (adhsmm::printable).
LONG_WORD, KEPT = 64, 48


class Printed(str):
    """A message as the CLI printed it: `replace(path, name)` also replaces
    the shortened form in which a long path was printed (alone or followed
    by a colon), so that a message about a file can be compared with the
    Python one about the argument."""

    def replace(self, old, new, count=-1):
        out = str(self)
        for suffix in (":", ""):
            word = old + suffix
            if len(word) > LONG_WORD:
                out = out.replace(f"{word[:KEPT]}... ({len(word)} characters)", new + suffix)
        return Printed(str.replace(out, old, new, count))

    def as_rows(self, path, name):
        """The message about the file `path` as Python says it about the
        array `name`: its line n (the header is line 1) is `name[n - 2]`."""
        out = str(self.replace(str(path), "\0"))
        out = re.sub(r"\0 line (\d+)", lambda m: f"{name}[{int(m.group(1)) - 2}]", out)
        return Printed(out.replace("\0", name))


@pytest.fixture(scope="session")
def cli():
    return Cli(_binary())


def write_csv(path, header, rows):
    """A CSV file as the CLI reads it: a header row, then one row per step,
    numbers at full precision (repr)."""
    rows = np.atleast_2d(np.asarray(rows, dtype=np.float64))
    with open(path, "w") as f:
        f.write(",".join(header) + "\n")
        for row in rows:
            f.write(",".join(repr(float(v)) for v in row) + "\n")
    return path


def read_csv(path):
    return np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)


def same(a, b):
    """Equal to the last bit (and the same shape)."""
    a, b = np.asarray(a), np.asarray(b)
    assert a.shape == b.shape, (a.shape, b.shape)
    assert np.array_equal(a, b), np.max(np.abs(a - b))


def reach_demos():
    """Demonstrations with an input: a 1-D reach in three segments whose
    middle hold lasts about 10 + 10 u steps (u = the demo's input)."""
    demos = []
    rng = np.random.default_rng(7)
    for n, u in enumerate([0.5, 1.0, 1.5, 2.0, 2.5, 0.8]):
        hold = int(10 + 10 * u) + n % 2
        x = np.concatenate(
            [np.linspace(0.0, 1.0, 12), np.full(hold, 1.0), np.linspace(1.0, 2.0, 12)]
        )
        x = x + 0.002 * rng.standard_normal(x.size)
        demos.append(np.column_stack([np.full(x.size, u), x]))
    return demos


@pytest.fixture(scope="session")
def files(tmp_path_factory, cli):
    """Demonstration files, and the models the CLI fits from them."""
    d = tmp_path_factory.mktemp("adhsmm")
    out = {"dir": d}
    lasa = [read_csv(LASA / "Sshape" / f"demo_{i}.csv") for i in range(3)]
    out["lasa_demos"] = lasa
    out["lasa_files"] = [
        write_csv(d / f"s{i}.csv", ["x", "y"], demo) for i, demo in enumerate(lasa)
    ]
    out["lasa_dt"] = 0.004622234108395177
    out["lasa_model"] = d / "lasa.json"
    cli.ok(
        "fit", "--states", 6, "--nb-deriv", 2, "--dt", out["lasa_dt"],
        "--out", out["lasa_model"], *out["lasa_files"],
    )
    reach = reach_demos()
    out["reach_demos"] = reach
    out["reach_files"] = [
        write_csv(d / f"r{i}.csv", ["u", "x"], demo) for i, demo in enumerate(reach)
    ]
    out["reach_model"] = d / "reach.json"
    cli.ok(
        "fit", "--states", 3, "--nb-deriv", 2, "--dt", 0.04, "--input-cols", "u",
        "--seed", 5, "--out", out["reach_model"], *out["reach_files"],
    )
    return out
