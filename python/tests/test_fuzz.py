"""A seeded slice of the array fuzz (`fuzz_arrays.py`; `cargo xtask fuzz`
runs it for minutes), in a child interpreter under its address-space
limit."""

import re
import subprocess
import sys
from pathlib import Path


def test_a_seeded_slice_of_the_array_fuzz_finds_nothing():
    script = Path(__file__).with_name("fuzz_arrays.py")
    run = subprocess.run(
        [sys.executable, str(script), "--cases", "3000", "--seconds", "120", "--seed", "2016"],
        capture_output=True, text=True, timeout=300,
    )
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-3000:]
    calls, refused = map(int, re.search(r"(\d+) calls, (\d+) refused", run.stdout).groups())
    # Both outcomes are reached, so the slice tests something.
    assert calls == 3000 and 300 < refused < 2700, run.stdout
