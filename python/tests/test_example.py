"""The example script runs on the repository's LASA data, with or without
matplotlib."""

import subprocess
import sys
from pathlib import Path

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "lasa.py"


def test_lasa_example_runs(tmp_path):
    out = tmp_path / "lasa.png"
    p = subprocess.run(
        [sys.executable, str(EXAMPLE), "CShape", "--states", "6", "--out", str(out)],
        capture_output=True, text=True, cwd=tmp_path,
    )
    assert p.returncode == 0, p.stderr
    assert "CShape: 6 demonstrations" in p.stdout
    assert "held-out demonstration decoded: " in p.stdout
    assert "reproduction:" in p.stdout and "position gain up to" in p.stdout
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        assert "matplotlib is not installed" in p.stdout
    else:
        assert out.stat().st_size > 0
