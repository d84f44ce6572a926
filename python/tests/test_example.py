"""examples/python_mmdet3d.py runs and its calibration helps on new frames."""

import os
import pathlib
import subprocess
import sys

EXAMPLE = pathlib.Path(__file__).resolve().parents[2] / "examples" / "python_mmdet3d.py"


def test_example_calibrates_new_frames():
    done = subprocess.run([sys.executable, str(EXAMPLE)], capture_output=True, text=True,
                          env=dict(os.environ), timeout=600)
    assert done.returncode == 0, done.stderr
    figures = {}
    for line in done.stdout.splitlines():
        name, _, before, _, after = line.split()
        figures[name] = (float(before), float(after))
    assert set(figures) == {"dece", "nll", "mca_xyz"}
    # The simulated detector is overconfident and its variances too small:
    # calibration fitted on other frames must lower every figure.
    for name, (before, after) in figures.items():
        assert after < before, (name, before, after)
