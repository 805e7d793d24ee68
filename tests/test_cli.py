"""The command line: the README's main job and its errors."""

import subprocess
import sys

import pytest

from sklearn_mocap.cli import main


def test_demo_fits_labels_and_prints_the_table(capsys):
    code = main(["demo", "--people", "4", "--held-out", "1", "--frames", "80", "--max-solver-size", "4",
                 "--max-candidates", "8", "--target-hit-rate", "0.9"])
    out = capsys.readouterr().out
    assert code == 0
    assert "FA %" in out and "FO %" in out and "recall %" in out
    for marker in ("LASI", "RTOE", "Average", "Overall"):
        assert marker in out
    assert "held-out frames" in out and "frames/s" in out


def test_demo_rejects_impossible_split(capsys):
    with pytest.raises(SystemExit):
        main(["demo", "--people", "2", "--held-out", "2"])
    assert "--held-out must be smaller" in capsys.readouterr().err


def test_module_entry_point_shows_help():
    done = subprocess.run([sys.executable, "-m", "sklearn_mocap", "--help"], capture_output=True, text=True)
    assert done.returncode == 0
    assert "demo" in done.stdout
