"""The example scripts run as a user would run them (small settings)."""

import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


@pytest.mark.parametrize("script, args, expect", [
    ("scenario2_multipoint.py", ["0", "s2.png"], "s2.png"),
    ("scenario3_faults.py", ["0", "s3"], "s3/fault_trajectories.png"),
    ("scenario4_herding.py", ["s4.png"], "s4.png"),
    ("scenario1_compare.py", ["1", "s1"], "s1/table.csv"),
    ("scenario5_monte_carlo.py", ["1", "s5"], "s5/aggregate.md"),
    ("robotarium_unicycle_compare.py", ["1", "rc", "--k-max", "200", "--diagnose"],
     "rc/unicycle/table.csv"),
])
def test_example_runs(tmp_path, script, args, expect):
    p = subprocess.run([sys.executable, str(EXAMPLES / script), *args], cwd=tmp_path,
                       capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    assert (tmp_path / expect).is_file()
