"""ROS 2: every robot its own OS process (issue 10 items 3-5).

Each test runs ``rendezvous ros2`` in a private network namespace with only loopback
(``unshare -n``, ``ip link set lo up``), discovery on this host
(``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``) and a fixed ``ROS_DOMAIN_ID`` per test.
They need the ``ros`` extra and root (for ``unshare``).  Without rclpy (or root) they
are skipped, except under CI (the environment variable ``CI`` set, as ``.ci/run``
does): there a missing extra, root or ``unshare`` is a failure, never a skip.
"""

import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

_CI = bool(os.environ.get("CI"))
try:
    import rclpy  # noqa: F401
except ImportError:
    if _CI:
        pytest.fail("CI is set but rclpy is missing: pip install '.[test,ros]'", pytrace=False)
    pytest.skip("the ROS 2 tests need the 'ros' extra (rclpy)", allow_module_level=True)
if os.geteuid() != 0 or shutil.which("unshare") is None or shutil.which("ip") is None:
    if _CI:
        pytest.fail("the ROS 2 tests need root, unshare and ip (a private network namespace)",
                    pytrace=False)
    pytest.skip("the ROS 2 tests need root, unshare and ip", allow_module_level=True)

from rendezvous.agent.runtime import run_agents  # noqa: E402
from rendezvous.api import run  # noqa: E402
from rendezvous.results import RunResult  # noqa: E402

sys.path.insert(0, str(Path(__file__).parent))
from test_agent import kill_victim  # noqa: E402

ROBOT_MODULE = "rendezvous.agent.ros2.robot"


def ros2_cli(args, domain, timeout=1500, popen=False):
    """``rendezvous ros2 ARGS`` inside a fresh network namespace with only loopback; the
    processes carry ``RENDEZVOUS_TEST_TAG`` (see :func:`robot_pids`)."""
    env = dict(os.environ, RENDEZVOUS_TEST_TAG=f"ros2-{domain}-{os.getpid()}")
    script = ('ip link set lo up && export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST '
              f'ROS_DOMAIN_ID={domain} && exec "$@"')
    cmd = ["unshare", "-n", "bash", "-c", script, "bash", sys.executable, "-m", "rendezvous",
           "ros2", *args]
    if popen:
        return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                env=env)
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, env=env)


def robot_pids(domain):
    """Live robot processes started by this test's ``rendezvous ros2`` (by their tag)."""
    tag = f"RENDEZVOUS_TEST_TAG=ros2-{domain}-{os.getpid()}".encode()
    pids = []
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            cmd = (d / "cmdline").read_bytes().split(b"\0")
            stat = (d / "stat").read_text().rsplit(")", 1)[1].split()
            environ = (d / "environ").read_bytes().split(b"\0")
        except OSError:
            continue
        if ROBOT_MODULE.encode() in cmd and stat[0] != "Z" and tag in environ:
            pids.append(int(d.name))
    return pids


def test_lockstep_equals_in_process_and_run(tmp_path):
    out = tmp_path / "r"
    p = ros2_cli(["scenario1_n10", "--lockstep", "--json", "--out", str(out)], 41)
    assert p.returncode == 0, p.stderr
    d = json.loads(p.stdout)
    ref = run("scenario1_n10").to_dict()
    assert d["k_stop"] == ref["k_stop"] is not None
    assert d["d_sum"] == ref["d_sum"]
    assert set(ref) <= set(d)  # rendezvous run's keys, plus 'ros2'
    st = d["ros2"]
    inproc, ist = run_agents("scenario1_n10")
    # the records counted on the wire are those of the in-process runtime
    assert st["messages"] == ist["messages"]
    assert st["algorithm1_rounds"] == ist["algorithm1_rounds"]
    r = RunResult.load(out)
    np.testing.assert_allclose(r.trajectory, inproc.trajectory, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(r.final_parent, inproc.final_parent)
    assert json.loads((out / "ros2.json").read_text())["messages"] == st["messages"]
    assert not robot_pids(41)  # every robot process stopped


@pytest.mark.parametrize("name,domain", [("scenario1_n10", 42), ("scenario2_m2", 43)])
def test_sigkill_one_robot_the_others_meet(tmp_path, name, domain):
    step = 100
    victim = kill_victim(name, 0, step)
    out = tmp_path / "r"
    p = ros2_cli([name, "--lockstep", "--json", "--kill", f"{victim}@{step}",
                  "--heartbeat-timeout", "3", "--out", str(out)], domain)
    assert p.returncode == 0, p.stderr
    st = json.loads(p.stdout)["ros2"]
    assert st["killed"] == [victim]
    assert [k for k, _, _ in st["rebuilds"]] == [step + 3]  # seen after 3 silent steps
    r = RunResult.load(out)
    assert r.k_stop is not None
    leaders = {int(x) for x in r.leaders}
    for i in range(r.final_positions.shape[0]):
        if i == victim:
            assert int(r.final_root[i]) == -1
            continue
        lead = int(r.final_root[i])
        assert lead in leaders
        assert np.linalg.norm(r.final_positions[i] - r.final_positions[lead]) <= 0.1 + 1e-12
    # the same run as the in-process runtime's with the same fault
    inproc, ist = run_agents(name, 0, kill={victim: step}, heartbeat_timeout=3)
    np.testing.assert_allclose(r.trajectory, inproc.trajectory, rtol=0, atol=1e-12)
    assert st["messages"] == ist["messages"]
    assert not robot_pids(domain)


def test_realtime_robots_meet_and_late_commands_are_counted(tmp_path):
    out = tmp_path / "r"
    p = ros2_cli(["scenario1_n10", "--realtime", "30", "--json", "--heartbeat-timeout", "60",
                  "--out", str(out)], 45)
    assert p.returncode == 0, p.stderr
    d = json.loads(p.stdout)
    st = d["ros2"]
    assert st["mode"] == "realtime" and st["rate_hz"] == 30
    assert isinstance(st["late_commands"], int) and st["late_commands"] >= 0
    assert 0 <= st["late_fraction"] <= 1
    # the robots still meet: every non-leader within eps of its leader (Eq. 15)
    assert d["k_stop"] is not None
    r = RunResult.load(out)
    for i in range(r.final_positions.shape[0]):
        lead = int(r.final_root[i])
        assert lead in {int(x) for x in r.leaders}
        assert np.linalg.norm(r.final_positions[i] - r.final_positions[lead]) <= 0.1 + 1e-12
    # the wall clock paced the run: at least k / 30 s
    assert st["end_to_end_s"] - st["startup_s"] >= 0.95 * r.steps / 30
    assert not robot_pids(45)


def test_robot_crash_stops_every_process():
    p = ros2_cli(["scenario1_n10", "--lockstep", "--json"], 44, popen=True)
    try:
        deadline = time.monotonic() + 600
        kids = []
        while time.monotonic() < deadline and len(kids) < 10:
            time.sleep(0.5)
            kids = robot_pids(44)
        assert len(kids) == 10
        time.sleep(8)  # well into the run (or its start-up)
        os.kill(sorted(kids)[3], 9)
        _, err = p.communicate(timeout=300)
    finally:
        if p.poll() is None:
            p.kill()
    assert p.returncode == 2
    assert "error: robot" in err and "process ended" in err and "Traceback" not in err
    time.sleep(1)
    assert not robot_pids(44)
