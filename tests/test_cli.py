import json
import subprocess
import sys

import numpy as np
import pytest
import yaml

from rendezvous.results import RunResult

from conftest import tiny_scenario

JSON_KEYS = {
    "converged", "truncated", "k_stop", "steps", "d_sum", "n_robots", "leaders", "groups",
    "group_sizes", "initial_parent", "final_max_distance_to_leader", "final_lyapunov",
    "group_graph_connected_every_step", "group_graph_connected_fraction",
    "max_parent_distance", "max_parent_distance_over_sensing_range",
    "max_path_over_tree_distance", "handovers", "controller", "seed", "version",
}


def cli(*args):
    return subprocess.run(
        [sys.executable, "-m", "rendezvous", *args], capture_output=True, text=True, timeout=120
    )


def test_run_preset_json():
    p = cli("run", "scenario2_m2", "--seed", "0", "--json")
    assert p.returncode == 0, p.stderr
    d = json.loads(p.stdout)
    assert JSON_KEYS <= set(d)
    assert d["n_robots"] == 30 and len(d["leaders"]) == 2 and d["seed"] == 0
    assert sum(d["group_sizes"]) == 30
    assert sorted(sum(d["groups"], [])) == list(range(30))


def test_run_out_writes_everything(tmp_path):
    out = tmp_path / "run"
    p = cli("run", "scenario1_n10", "--out", str(out))
    assert p.returncode == 0, p.stderr
    for f in ("config.yaml", "metrics.json", "result.npz", "run.json",
              "trajectories.png", "convergence.png"):
        assert (out / f).is_file(), f
    cfg = yaml.safe_load((out / "config.yaml").read_text())
    assert cfg["seed"] == 0
    assert json.loads((out / "run.json").read_text())["version"]
    r = RunResult.load(out)
    assert r.n_robots == 10 and r.trajectory.shape[1:] == (10, 2)
    assert json.loads((out / "metrics.json").read_text()) == r.to_dict()
    # the saved config reproduces the run bit for bit
    p2 = cli("run", str(out / "config.yaml"), "--json")
    assert json.loads(p2.stdout)["d_sum"] == r.d_sum


def test_presets_and_show():
    p = cli("presets")
    assert p.returncode == 0 and "scenario2_m4" in p.stdout
    p = cli("show", "scenario1_n20")
    assert p.returncode == 0 and yaml.safe_load(p.stdout)["robots"]["count"] == 20
    p = cli("show", "scenario1_n20", "--seed", "7")
    assert p.returncode == 0 and yaml.safe_load(p.stdout)["seed"] == 7


def test_show_refuses_what_run_refuses_beyond_the_file(tmp_path):
    # checks made by the set-up, not by the file's model: a huge full trajectory, a
    # controller that cannot be built, a random event robot with no non-leader to pick
    from rendezvous.api import validate
    from rendezvous.errors import ScenarioError

    data = {"robots": {"count": 40000, "deployment": {"kind": "grid", "spacing": 0.5}},
            "leaders": {"ids": [0]}, "controller": {"name": "hierarchical", "safe_range": 0.4},
            "k_max": 20000}
    path = tmp_path / "big.yaml"
    path.write_text(yaml.safe_dump(data))
    p = cli("show", str(path))
    assert p.returncode == 2 and "output.record: summary" in p.stderr and p.stdout == ""
    with pytest.raises(ScenarioError, match="output.record: summary"):
        validate(data)


@pytest.mark.parametrize(
    "mutate, needle",
    [
        (lambda d: d["robots"].update(sensing_rnage=1), "did you mean 'sensing_range'"),
        (lambda d: d["leaders"].update(ids=[12]), "leader 12 does not exist"),
        (lambda d: d["robots"]["deployment"].update(positions=[[0, 0], [5, 5]]), "disconnected"),
        (lambda d: d["robots"]["deployment"].update(positions=[[0, 0], [0, 0]]), "share the position"),
        (lambda d: d.update(leaders={"count": 3, "min_group_size": 2}), "min_group_size"),
    ],
)
@pytest.mark.parametrize("command", ["run", "show"])
def test_user_mistakes_exit_2_without_traceback(tmp_path, mutate, needle, command):
    # `show` validates exactly what `run` does (issue 8 item 9)
    data = tiny_scenario()
    mutate(data)
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump(data))
    p = cli(command, str(path))
    assert p.returncode == 2
    assert "Traceback" not in p.stderr
    assert needle in p.stderr
    assert len([ln for ln in p.stderr.strip().splitlines() if ln.strip()]) <= 2
    assert p.stdout == ""


def test_unknown_preset_exit_2():
    p = cli("run", "scenario9")
    assert p.returncode == 2 and "Traceback" not in p.stderr and "presets" in p.stderr


def test_delayed_progress_bar_appears_only_after_the_delay():
    from rendezvous.cli import DelayedProgress

    quiet = DelayedProgress("x", delay=3600)
    quiet(10, 100)
    assert quiet.bar is None
    shown = DelayedProgress("x", delay=0.0)
    shown(10, 100)
    assert shown.bar is not None
    shown(100, 100)
    shown.close()
    off = DelayedProgress("x", delay=0.0, enabled=False)
    off(10, 100)
    assert off.bar is None


def test_error_text_is_printed_verbatim_not_as_markup(tmp_path):
    bad = tmp_path / "arena.yaml"
    data = tiny_scenario()
    data["arena"] = {"x": [1, 0], "y": [0, 1]}
    bad.write_text(yaml.safe_dump(data))
    p = cli("run", str(bad))
    assert p.returncode == 2 and "x: [x0, x1], y: [y0, y1]" in p.stderr
    p = cli("run", "nosuch[/x]")
    assert p.returncode == 2 and "Traceback" not in p.stderr and "nosuch[/x]" in p.stderr


def test_bad_out_folder_fails_before_the_run(tmp_path):
    f = tmp_path / "file.txt"
    f.write_text("x")
    p = cli("run", "scenario1_n10", "--out", str(f))
    assert p.returncode == 2 and "is a file, not a folder" in p.stderr
    assert "Traceback" not in p.stderr


def test_result_files_are_readable_by_others(tmp_path):
    import os
    import stat

    from rendezvous.io import atomic_write_text

    old = os.umask(0o022)
    try:
        atomic_write_text(tmp_path / "a.txt", "hi")
    finally:
        os.umask(old)
    assert stat.S_IMODE(os.stat(tmp_path / "a.txt").st_mode) == 0o644
