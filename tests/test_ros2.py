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


def events_scenario(path):
    """scenario1_n10 with Scenario 3's kinds of events on 10 robots: a communication
    fault and its reconnection, a mobility fault, a link failure inside a group and its
    recovery (written as a YAML file for the command)."""
    import yaml

    from rendezvous.api import setup
    from rendezvous.scenarios import load_scenario

    d = load_scenario("scenario1_n10").resolved()
    s = setup(d, 0)
    g = s.graph.tocoo()
    lead = set(int(x) for x in s.forest.leaders)
    a, b = next((int(i), int(j)) for i, j in zip(g.row, g.col)
                if i < j and i not in lead and j not in lead
                and s.forest.root[i] == s.forest.root[j])
    d["name"] = "scenario1_n10_events"
    d["events"] = [
        {"t": 25, "kind": "comm_fault", "robot": "random", "label": "x"},
        {"t": 30, "kind": "link_failure", "link": [a, b]},
        {"t": 40, "kind": "mobility_fault", "robot": "random"},
        {"t": 100, "kind": "reconnect", "robot_of": "x"},
        {"t": 120, "kind": "link_recovery", "link": [a, b]},
    ]
    path.write_text(yaml.safe_dump(d))
    return path


def test_scheduled_events_over_ros2_equal_in_process(tmp_path):
    """Scenario 3's events in lockstep: the concerned robot's notice, every robot's
    membership, Algorithm 1 and the regeneration, all over topics; the same run as the
    in-process runtime's (hence the engine's) and the trees the robots hold after each
    event equal the engine's own regeneration."""
    sc = events_scenario(tmp_path / "events.yaml")
    out = tmp_path / "r"
    p = ros2_cli([str(sc), "--lockstep", "--json", "--out", str(out)], 47)
    assert p.returncode == 0, p.stderr
    st = json.loads(p.stdout)["ros2"]
    inproc, ist = run_agents(str(sc), 0, heartbeat_timeout=3)
    assert [k for k, _ in st["regenerations"]] == [26, 31, 41, 101, 121]
    assert st["regenerations"] == ist["regenerations"]
    assert st["regen_mismatches"] == []
    assert st["messages"] == ist["messages"] and st["messages"]["Topology"] == 7  # 2 per link event
    r = RunResult.load(out)
    assert r.k_stop == inproc.k_stop is not None
    np.testing.assert_allclose(r.trajectory, inproc.trajectory, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(r.final_root, inproc.final_root)
    ref = run(str(sc)).to_dict()
    assert r.to_dict()["k_stop"] == ref["k_stop"] and r.to_dict()["d_sum"] == ref["d_sum"]
    assert not robot_pids(47)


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


# a stand-in for a real robot's surroundings: its relative-position sensor (publishing
# /robot_<i>/sensing with S = -1) and its driver (taking /robot_<i>/cmd_vel), no world node
_SURROUNDINGS = r'''
import json, subprocess, sys, time
import numpy as np
import rclpy
from geometry_msgs.msg import Twist
from std_msgs.msg import Float64MultiArray
from rendezvous.agent.ros2.common import Waiter, qos

w = json.load(open(sys.argv[1]))
cfg, n, rate = sys.argv[2], int(w["n"]), 30.0
q = np.array(w["q0"], dtype=float)
root = np.array(w["root"])
procs = [subprocess.Popen([sys.executable, "-m", "rendezvous", "ros2-robot", str(i),
                           "--config", cfg], stdin=subprocess.DEVNULL) for i in range(n)]
rclpy.init()
node = rclpy.create_node("surroundings")
pubs = [node.create_publisher(Float64MultiArray, f"/robot_{i}/sensing", qos()) for i in range(n)]
cmd = np.zeros((n, 2))
subs = []
for i in range(n):
    def cb(m, i=i):
        cmd[i] = (m.linear.x, m.linear.y)
    subs.append((node.create_subscription(Twist, f"/robot_{i}/cmd_vel", cb, qos()), cb))
ex = Waiter(node, subs)
t0 = time.monotonic()
while not (all(p.get_subscription_count() >= 1 for p in pubs)
           and all(s.get_publisher_count() >= 1 for s, _ in subs)):
    ex.spin_once(0.05)
    assert time.monotonic() - t0 < 120, "matching"
time.sleep(1.0)  # the robots' own matching among themselves
met, k = None, 0
for k in range(1, 1501):
    t_next = time.monotonic() + 1.0 / rate
    for i in range(n):
        rel = q - q[i]
        d = np.sqrt((rel * rel).sum(axis=1))
        nb = [j for j in range(n) if j != i and d[j] <= w["sr"]]
        ids = [j for j in range(n) if j != i]
        trip = [x for j in ids for x in (float(j), rel[j, 0], rel[j, 1])]
        pubs[i].publish(Float64MultiArray(data=[float(k), -1.0, float(len(nb))]
                                          + [float(j) for j in nb] + [float(n - 1)] + trip))
    while time.monotonic() < t_next:
        ex.spin_once(t_next - time.monotonic())
    sp = np.sqrt((cmd * cmd).sum(axis=1))
    v = cmd * np.minimum(1.0, w["sm"] / np.maximum(sp, 1e-300))[:, None]
    q = q + w["dt"] * v
    far = max(float(np.linalg.norm(q[i] - q[root[i]])) for i in range(n))
    if far <= w["eps"]:
        met = k
        break
for p in procs:
    p.terminate()
for p in procs:
    p.wait(timeout=10)
print(json.dumps({"met": met, "steps": k, "codes": [p.returncode for p in procs]}))
'''


def test_robot_nodes_alone_with_only_sensing_and_cmd_vel_bridged(tmp_path):
    """`rendezvous ros2-robot` on "real robots": no world node and no ticks; a stand-in
    sensor publishes each robot's relative positions (S = -1) at 30 Hz and a stand-in
    driver integrates its cmd_vel; the robots learn the graph, build the forest and
    meet their leaders by themselves."""
    from rendezvous.agent.ros2.common import agent_config
    from rendezvous.api import setup
    from rendezvous.scenarios import load_scenario

    d = load_scenario("scenario1_n10").resolved()
    d["robots"]["count"] = 5
    s = setup(load_scenario(d), 0)
    cfg = agent_config(s, heartbeat_timeout=None)
    cfg["world"] = False
    (tmp_path / "robot.json").write_text(json.dumps(cfg))
    (tmp_path / "world.json").write_text(json.dumps({
        "n": 5, "q0": s.positions.tolist(), "root": s.forest.root.tolist(),
        "sr": s.scenario.robots.sensing_range, "sm": s.scenario.robots.max_speed,
        "dt": s.scenario.dt, "eps": s.scenario.merge_radius}))
    (tmp_path / "surroundings.py").write_text(_SURROUNDINGS)
    script = ('ip link set lo up && export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST '
              'ROS_DOMAIN_ID=46 && exec "$@"')
    p = subprocess.run(["unshare", "-n", "bash", "-c", script, "bash", sys.executable,
                        str(tmp_path / "surroundings.py"), str(tmp_path / "world.json"),
                        str(tmp_path / "robot.json")], capture_output=True, text=True,
                       timeout=300)
    assert p.returncode == 0, p.stderr
    out = json.loads(p.stdout.strip().splitlines()[-1])
    assert out["met"] is not None, out  # every robot within eps of its leader
