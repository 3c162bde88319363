"""`rendezvous leaders`: Algorithm 3 on a scenario's initial graph, from the command line."""

import json
import subprocess
import sys

from rendezvous.api import scenario_leaders, setup


def cli(*args):
    return subprocess.run([sys.executable, "-m", "rendezvous", *args], capture_output=True,
                          text=True, timeout=120)


def test_leaders_json_matches_setup_and_methods_agree():
    p = cli("leaders", "scenario5", "--json")
    assert p.returncode == 0, p.stderr
    d = json.loads(p.stdout)
    assert set(d) == {"leaders", "cost", "group_sizes", "ties", "evaluated", "method", "seconds"}
    s = setup("scenario5")
    assert d["leaders"] == s.forest.leaders.tolist()
    assert d["method"] == "brute_force" and sum(d["group_sizes"]) == 60
    assert all(6 <= g <= 45 for g in d["group_sizes"])
    exact = scenario_leaders("scenario5", method="exact")
    assert (list(exact.leaders), exact.cost, list(exact.group_sizes), exact.ties) == (
        d["leaders"], d["cost"], d["group_sizes"], d["ties"])


def test_leaders_table_seed_and_errors():
    p = cli("leaders", "scenario2_m3", "--seed", "4", "--method", "exact")
    assert p.returncode == 0, p.stderr
    for word in ("leaders", "group sizes", "tied optima", "exact", "time"):
        assert word in p.stdout
    sel = scenario_leaders("scenario2_m3", seed=4, method="exact")
    assert ", ".join(map(str, sel.leaders)) in p.stdout
    p = cli("leaders", "scenario5", "--method", "exct")
    assert p.returncode == 2 and "did you mean 'exact'" in p.stderr and "Traceback" not in p.stderr
    p = cli("leaders", "scenario55")
    assert p.returncode == 2 and "scenario5" in p.stderr
