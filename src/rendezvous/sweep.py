"""Monte-Carlo sweeps: many seeded trials of a scenario over a grid of overrides.

A sweep runs ``trials`` trials at every point of a grid of dotted-key overrides (``--set
leaders.selection=optimal,random``).  Trial ``i`` gets the ``i``-th child of
``numpy.random.SeedSequence(base_seed)``, the same at every grid point (so grid points are
compared on the same deployments) and whatever the backend or the number of workers: a
trial's result is a pure function of ``(config, overrides, seed)``.

Every finished trial is written atomically to ``OUT/trials/`` as one small JSON file named
by its grid point and trial index; ``OUT/sweep.json`` holds the resolved base config, the
grid, the base seed, the trial seeds and the package version.  Started again on the same
folder, a sweep skips the trials whose file exists, so an interrupted sweep resumes where
it stopped and loses nothing; a folder that holds a different sweep is refused.  The
tables (``results.csv``, ``aggregate.csv``, ``aggregate.md``, and ``results.parquet`` when
pyarrow is installed) are always rebuilt from the trial files, so an interrupted and
resumed sweep ends with the same tables as an uninterrupted one.

Backends: ``local`` (a process pool, default, nothing to install), ``ray`` and ``dask``
(optional extras ``rendezvous[ray]``, ``rendezvous[dask]``), for clusters.

References
----------
Sec. V-H of the paper (Scenario 5: 50 Monte-Carlo trials, Table III, Fig. 9-10).
"""

from __future__ import annotations

import csv
import io
import itertools
import json
import os
import math
import re
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from . import __version__
from .errors import RendezvousError, ScenarioError, did_you_mean
from .io import atomic_write_bytes, atomic_write_json, atomic_write_text

__all__ = [
    "SweepSpec",
    "SweepResult",
    "parse_set",
    "make_spec",
    "trial_seeds",
    "run_trial",
    "run_sweep",
    "load_trials",
    "PAPER_TABLE3",
]

BACKENDS = ("local", "ray", "dask")
CURVE_POINTS = 1000  # L(k) is stored at about this many steps per trial

# Table III of the paper (Scenario 5): D_sum and k_stop, mean and STD over 50 trials.
PAPER_TABLE3 = {
    "random": {"d_sum_mean": 1747, "d_sum_std": 584, "k_stop_mean": 2316, "k_stop_std": 751},
    "optimal": {"d_sum_mean": 1160, "d_sum_std": 134, "k_stop_mean": 1234, "k_stop_std": 129},
}

# per-trial scalars copied from RunResult.to_dict() into the trial file and the table
_TRIAL_KEYS = (
    "converged", "k_stop", "steps", "d_sum", "final_lyapunov", "final_max_distance_to_leader",
    "group_graph_connected_every_step", "max_parent_distance", "max_path_over_tree_distance",
    "handovers", "leaders", "group_sizes", "n_obstacles", "inside_obstacle_checked",
    "max_robots_inside_obstacle", "steps_with_robot_inside_obstacle",
)


# ----------------------------------------------------------------------- the grid --
def _split_values(text: str) -> list[str]:
    """Split ``v1,v2,...`` at commas outside brackets (``[1, 2],[3, 4]`` is two values)."""
    out, depth, cur = [], 0, []
    for ch in text:
        if ch in "[{(":
            depth += 1
        elif ch in "]})":
            depth -= 1
        if ch == "," and depth == 0:
            out.append("".join(cur))
            cur = []
        else:
            cur.append(ch)
    out.append("".join(cur))
    return [v.strip() for v in out]


def _key_exists(cfg: dict, key: str) -> str | None:
    """``None`` when the dotted key names a setting of the resolved config, else a hint."""
    node: Any = cfg
    parts = key.split(".")
    for depth, p in enumerate(parts):
        if not isinstance(node, dict):
            return f"'{'.'.join(parts[:depth])}' is not a section"
        if p not in node:
            where = ".".join(parts[:depth]) or "the scenario"
            return f"no key '{p}' in {where}{did_you_mean(p, list(node))}"
        node = node[p]
    return None


def parse_set(items: Sequence[str], base_config: dict | None = None) -> dict[str, list]:
    """Parse ``--set key=v1,v2,...`` options into an ordered grid ``{key: [values]}``.

    Values are read as YAML scalars (``10`` an int, ``0.5`` a float, ``true`` a bool,
    ``[1, 2]`` a list).  With ``base_config`` (a resolved scenario) unknown keys are
    refused with a "did you mean" hint.

    Examples
    --------
    >>> parse_set(["leaders.selection=optimal,random", "robots.count=20,30"])
    {'leaders.selection': ['optimal', 'random'], 'robots.count': [20, 30]}
    """
    grid: dict[str, list] = {}
    for item in items:
        if "=" not in item:
            raise ScenarioError(f"--set needs key=value[,value...], got {item!r}")
        key, _, text = item.partition("=")
        key = key.strip()
        if not re.fullmatch(r"[A-Za-z_][\w]*(\.[A-Za-z_][\w]*)*", key):
            raise ScenarioError(f"--set: {key!r} is not a dotted key such as robots.count")
        if key == "seed":
            raise ScenarioError("--set seed=...: trial seeds come from the sweep's base seed; "
                                "use --seed to change it")
        if key in grid:
            raise ScenarioError(f"--set {key} is given twice")
        if base_config is not None:
            hint = _key_exists(base_config, key)
            if hint is not None:
                raise ScenarioError(f"--set: unknown key '{key}': {hint}")
        raw = _split_values(text)
        if not raw or any(v == "" for v in raw):
            raise ScenarioError(f"--set {key}: empty value in {text!r}")
        try:
            values = [yaml.safe_load(v) for v in raw]
        except yaml.YAMLError:
            raise ScenarioError(f"--set {key}: cannot read the values {text!r}") from None
        if len({json.dumps(v, sort_keys=True) for v in values}) != len(values):
            raise ScenarioError(f"--set {key}: a value is repeated in {text!r}")
        grid[key] = values
    return grid


def _slug(value) -> str:
    text = value if isinstance(value, str) else json.dumps(value)
    return re.sub(r"[^A-Za-z0-9.+-]+", "_", text).strip("_")[:40] or "_"


def grid_points(grid: dict[str, list]) -> list[dict[str, Any]]:
    """Every combination of the grid, in the order of the keys (the last varies fastest)."""
    keys = list(grid)
    return [dict(zip(keys, combo)) for combo in itertools.product(*(grid[k] for k in keys))]


def point_label(index: int, point: dict) -> str:
    """File-name label of a grid point: ``p00`` or ``p01-leaders.selection=random``."""
    parts = [f"{k}={_slug(v)}" for k, v in point.items()]
    return f"p{index:02d}" + ("-" + "-".join(parts) if parts else "")


def trial_seeds(base_seed: int, trials: int) -> list[int]:
    """Trial ``i``'s seed: 63 bits drawn from ``SeedSequence(base_seed).spawn(trials)[i]``.

    Spawned children are defined by their index, so the first ``T`` seeds do not depend
    on how many trials are asked for.
    """
    children = np.random.SeedSequence(int(base_seed)).spawn(int(trials))
    return [int(c.generate_state(1, dtype=np.uint64)[0] >> np.uint64(1)) for c in children]


# ----------------------------------------------------------------------- the spec --
@dataclass(frozen=True)
class SweepSpec:
    """What a sweep runs: a resolved base config, a grid, trials and a base seed."""

    config: dict
    grid: dict[str, list]
    trials: int
    base_seed: int

    @property
    def points(self) -> list[dict[str, Any]]:
        return grid_points(self.grid)

    @property
    def seeds(self) -> list[int]:
        return trial_seeds(self.base_seed, self.trials)

    def identity(self) -> dict:
        """What must match for a folder to be resumed (the trial count may grow)."""
        return {"config": self.config, "grid": self.grid, "base_seed": self.base_seed,
                "version": __version__}

    def to_dict(self) -> dict:
        return {
            "scenario": self.config.get("name"),
            "version": __version__,
            "base_seed": self.base_seed,
            "trials": self.trials,
            "grid": self.grid,
            "points": [
                {"label": point_label(i, p), "overrides": p} for i, p in enumerate(self.points)
            ],
            "seeds": self.seeds,
            "config": self.config,
        }


def make_spec(scenario, trials: int, *, sets: Sequence[str] = (), grid: dict | None = None,
              seed: int | None = None) -> SweepSpec:
    """Validate a sweep: the scenario, every grid point's config, the trial count."""
    from .scenarios import Scenario, load_scenario

    if isinstance(trials, bool) or not isinstance(trials, int) or trials < 1:
        raise ScenarioError(f"--trials must be a positive integer, got {trials!r}")
    base = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    config = base.resolved()
    base_seed = config["seed"] if seed is None else int(seed)
    if base_seed < 0:
        raise ScenarioError(f"seed must be a non-negative integer, got {base_seed}")
    config["seed"] = base_seed
    full = dict(grid or {})
    for key, values in parse_set(sets, config).items():
        if key in full:
            raise ScenarioError(f"--set {key} is given twice")
        full[key] = values
    for key in full:
        hint = _key_exists(config, key)
        if hint is not None:
            raise ScenarioError(f"--set: unknown key '{key}': {hint}")
    spec = SweepSpec(config=config, grid=full, trials=int(trials), base_seed=base_seed)
    for point in spec.points:  # fail before any trial runs
        load_scenario(config, point)
    return spec


# --------------------------------------------------------------------- one trial --
def _curve(lyapunov: np.ndarray, k_max: int) -> tuple[int, list[float]]:
    every = max(1, math.ceil(k_max / CURVE_POINTS))
    pts = np.asarray(lyapunov, dtype=float)
    idx = np.arange(0, pts.size, every)
    if idx[-1] != pts.size - 1:
        idx = np.append(idx, pts.size - 1)
    return every, [float(v) for v in pts[idx]]


def run_trial(config: dict, overrides: dict, seed: int) -> dict:
    """Run one trial and return its record (JSON-friendly).

    A trial whose set-up fails with a :class:`RendezvousError` (say, infeasible leader
    bounds on that deployment) is recorded with ``status: "error"`` and its message; the
    sweep goes on.
    """
    from .api import run
    from .scenarios import load_scenario

    t0 = time.perf_counter()
    record: dict[str, Any] = {"overrides": overrides, "seed": int(seed), "version": __version__}
    try:
        result = run(load_scenario(config, overrides), seed=int(seed))
    except RendezvousError as exc:
        record.update(status="error", error=str(exc), wall_time=time.perf_counter() - t0)
        return record
    d = result.to_dict()
    every, curve = _curve(result.lyapunov, result.k_max)
    record.update(status="ok", **{k: d.get(k) for k in _TRIAL_KEYS})
    record.update(lyapunov_every=every, lyapunov=curve, wall_time=time.perf_counter() - t0)
    return record


def _run_task(task) -> tuple[str, dict]:
    name, config, overrides, seed = task
    return name, run_trial(config, overrides, seed)


# ---------------------------------------------------------------------- backends --
def _local(tasks, jobs, on_done):
    if jobs <= 1 or len(tasks) <= 1:
        for t in tasks:
            on_done(*_run_task(t))
        return
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor, as_completed

    # fork is cheap and safe here: workers only run pure trial functions
    ctx = mp.get_context("fork") if "fork" in mp.get_all_start_methods() else None
    with ProcessPoolExecutor(max_workers=jobs, mp_context=ctx, initializer=_exit_with_parent,
                             initargs=(os.getpid(),)) as pool:
        futures = [pool.submit(_run_task, t) for t in tasks]
        try:
            for f in as_completed(futures):
                on_done(*f.result())
        except BaseException:
            for f in futures:
                f.cancel()
            raise


def _exit_with_parent(parent_pid: int, period: float = 0.5) -> None:
    """Pool initializer: a worker ends itself once the sweep process is gone.

    A sweep killed with SIGKILL cannot shut its pool down; without this its workers
    would live on, re-parented, waiting for work that never comes.
    """
    import threading
    import time

    def watch():
        while os.getppid() == parent_pid:
            time.sleep(period)
        os._exit(1)

    threading.Thread(target=watch, name="exit-with-parent", daemon=True).start()


def _ray(tasks, jobs, on_done, address=None):
    from .errors import require

    ray = require("ray", "ray")
    if not ray.is_initialized():
        if address:
            ray.init(address=address, log_to_driver=False)
        else:
            ray.init(num_cpus=jobs, include_dashboard=False, log_to_driver=False)
    remote = ray.remote(num_cpus=1)(_run_task)
    pending = [remote.remote(t) for t in tasks]
    try:
        while pending:
            done, pending = ray.wait(pending, num_returns=1)
            for ref in done:
                on_done(*ray.get(ref))
    except BaseException:
        for ref in pending:
            ray.cancel(ref, force=True)
        raise


def _dask(tasks, jobs, on_done, address=None):
    from .errors import require

    distributed = require("distributed", "dask")
    client = None
    own = False
    try:
        client = distributed.get_client() if address is None else None
    except ValueError:
        client = None
    if client is None:
        if address:
            client = distributed.Client(address)
        else:
            cluster = distributed.LocalCluster(n_workers=jobs, threads_per_worker=1,
                                               processes=True, dashboard_address=None)
            client = distributed.Client(cluster)
        own = True
    try:
        futures = [client.submit(_run_task, t, pure=False) for t in tasks]
        for f in distributed.as_completed(futures):
            on_done(*f.result())
    finally:
        if own:
            cluster = getattr(client, "cluster", None)
            client.close()
            if cluster is not None:
                cluster.close()


# ------------------------------------------------------------------- the folder --
@dataclass(frozen=True)
class SweepResult:
    """What a finished sweep wrote: the folder, the rows and the aggregate."""

    directory: Path
    rows: list[dict]
    aggregate: list[dict]
    ran: int
    skipped: int
    wall_time: float


def _trial_path(out: Path, label: str, trial: int) -> Path:
    return out / "trials" / f"{label}__t{trial:05d}.json"


def _check_folder(out: Path, spec: SweepSpec) -> None:
    meta = out / "sweep.json"
    if not meta.exists():
        if (out / "trials").exists() and any((out / "trials").glob("*.json")):
            raise ScenarioError(f"{out} holds trial files but no sweep.json: use a new --out")
        return
    try:
        old = json.loads(meta.read_text())
    except (OSError, ValueError) as exc:
        raise ScenarioError(f"{meta} is unreadable ({exc}): use a new --out") from None
    mine = spec.identity()
    theirs = {k: old.get(k) for k in ("config", "grid", "base_seed", "version")}
    if json.loads(json.dumps(mine)) != theirs:
        diff = [k for k in mine if json.loads(json.dumps(mine[k])) != theirs.get(k)]
        raise ScenarioError(
            f"{out} holds a different sweep (its {', '.join(diff)} {'differs' if len(diff) == 1 else 'differ'}): resume it with the "
            "same scenario, --set and --seed, or use a new --out"
        )


def load_trials(out, spec: SweepSpec | None = None) -> list[dict]:
    """Every trial file of a sweep folder, in (grid point, trial) order."""
    out = Path(out)
    if spec is None:
        spec_d = json.loads((out / "sweep.json").read_text())
        labels = [p["label"] for p in spec_d["points"]]
        trials = spec_d["trials"]
    else:
        labels = [point_label(i, p) for i, p in enumerate(spec.points)]
        trials = spec.trials
    rows = []
    for pi, label in enumerate(labels):
        for t in range(trials):
            p = _trial_path(out, label, t)
            if p.exists():
                rec = json.loads(p.read_text())
                rows.append({"point": pi, "label": label, "trial": t, **rec})
    return rows


def _table_rows(records: list[dict], grid_keys: list[str]) -> list[dict]:
    rows = []
    for r in records:
        row = {"point": r["point"], **{k: r["overrides"].get(k) for k in grid_keys},
               "trial": r["trial"], "seed": r["seed"], "status": r["status"]}
        for k in _TRIAL_KEYS:
            v = r.get(k)
            row[k] = json.dumps(v) if isinstance(v, (list, dict)) else v
        row["error"] = r.get("error")
        rows.append(row)
    return rows


def _stats(values) -> tuple[float | None, float | None]:
    v = np.asarray([x for x in values if x is not None], dtype=float)
    if not v.size:
        return None, None
    return float(v.mean()), (float(v.std(ddof=1)) if v.size > 1 else None)


def aggregate(records: list[dict], spec: SweepSpec) -> list[dict]:
    """Mean, sample STD (ddof = 1) and converged count of every grid point.

    ``k_stop`` statistics are over converged trials; ``d_sum`` and ``steps`` over every
    trial that ran (a truncated trial counts its ``D_sum`` up to ``k_max``, R5).
    """
    from .scenarios import load_scenario

    out = []
    for pi, point in enumerate(spec.points):
        rs = [r for r in records if r["point"] == pi]
        ok = [r for r in rs if r["status"] == "ok"]
        conv = [r for r in ok if r["converged"]]
        row = {"point": pi, **point, "trials": len(rs), "ran": len(ok),
               "errors": len(rs) - len(ok), "converged": len(conv)}
        for key, pool in (("d_sum", ok), ("k_stop", conv), ("steps", ok)):
            row[f"{key}_mean"], row[f"{key}_std"] = _stats(r[key] for r in pool)
        row["max_robots_inside_obstacle"] = max(
            (r["max_robots_inside_obstacle"] or 0 for r in ok), default=None)
        cfg = load_scenario(spec.config, point).resolved()
        ref = _paper_reference(cfg)
        for k in ("d_sum_mean", "d_sum_std", "k_stop_mean", "k_stop_std"):
            row[f"paper_{k}"] = None if ref is None else ref[k]
        out.append(row)
    return out


def _paper_reference(cfg: dict) -> dict | None:
    """Table III's row for a Scenario 5 config (by its leader selection), else ``None``."""
    if not str(cfg.get("name", "")).startswith("scenario5"):
        return None
    ld = cfg.get("leaders") or {}
    if ld.get("ids") is not None:
        return None
    return PAPER_TABLE3.get(ld.get("selection"))


def _csv_text(rows: list[dict]) -> str:
    if not rows:
        return ""
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(rows[0]), lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: ("" if v is None else v) for k, v in r.items()})
    return buf.getvalue()


def _fmt(v, digits=1) -> str:
    if v is None:
        return "-"
    if isinstance(v, float):
        return f"{v:.{digits}f}"
    return str(v)


def _markdown(agg: list[dict], spec: SweepSpec) -> str:
    keys = list(spec.grid)
    head = keys + ["converged", "D_sum mean (m)", "D_sum STD", "k_stop mean", "k_stop STD"]
    has_ref = any(r["paper_d_sum_mean"] is not None for r in agg)
    if has_ref:
        head += ["paper D_sum mean", "paper D_sum STD", "paper k_stop mean", "paper k_stop STD"]
    lines = [
        f"# Sweep of {spec.config.get('name')}: {spec.trials} trials per point, "
        f"base seed {spec.base_seed}, rendezvous {__version__}",
        "",
        "STD is the sample standard deviation (ddof = 1); k_stop over converged trials.",
        "",
        "| " + " | ".join(head) + " |",
        "|" + "---|" * len(head),
    ]
    for r in agg:
        cells = [str(r[k]) for k in keys] + [
            f"{r['converged']}/{r['trials']}", _fmt(r["d_sum_mean"]), _fmt(r["d_sum_std"]),
            _fmt(r["k_stop_mean"]), _fmt(r["k_stop_std"]),
        ]
        if has_ref:
            cells += [_fmt(r[f"paper_{k}"]) for k in
                      ("d_sum_mean", "d_sum_std", "k_stop_mean", "k_stop_std")]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def write_tables(out: Path, spec: SweepSpec, records: list[dict]) -> tuple[list, list]:
    """``results.csv`` (+ ``.parquet``), ``aggregate.csv``, ``aggregate.md``, atomically."""
    rows = _table_rows(records, list(spec.grid))
    agg = aggregate(records, spec)
    atomic_write_text(out / "results.csv", _csv_text(rows))
    atomic_write_text(out / "aggregate.csv", _csv_text(agg))
    atomic_write_text(out / "aggregate.md", _markdown(agg, spec))
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        pass
    else:
        buf = pa.BufferOutputStream()
        pq.write_table(pa.Table.from_pylist(rows), buf)
        atomic_write_bytes(out / "results.parquet", buf.getvalue().to_pybytes())
    return rows, agg


def mean_curves(records: list[dict], spec: SweepSpec) -> list[tuple[dict, np.ndarray, np.ndarray]]:
    """Mean ``L(k)`` per grid point over its trials (a finished trial holds its last value).

    Returns ``[(point, k, mean_L), ...]``.
    """
    out = []
    for pi, point in enumerate(spec.points):
        rs = [r for r in records if r["point"] == pi and r["status"] == "ok"]
        if not rs:
            continue
        every = rs[0]["lyapunov_every"]
        k_end = max(r["steps"] for r in rs)
        k = np.arange(0, k_end + every, every)
        k[-1] = min(k[-1], k_end)
        curves = np.empty((len(rs), k.size))
        for i, r in enumerate(rs):
            ks = np.arange(len(r["lyapunov"])) * every
            ks[-1] = r["steps"]
            curves[i] = np.interp(k, ks, r["lyapunov"], right=r["lyapunov"][-1])
        out.append((point, k, curves.mean(axis=0)))
    return out


def write_figures(out: Path, spec: SweepSpec, records: list[dict]) -> list[Path]:
    """``convergence.png`` (mean L(k) per point, Fig. 10 style) and ``deployment.png``
    (the first trial's deployment with its obstacles and sensing links, Fig. 9 style)."""
    from . import plotting
    from .api import setup
    from .scenarios import load_scenario

    paths = []
    curves = mean_curves(records, spec)
    if curves:
        p = out / "convergence.png"
        plotting.save_sweep_convergence(curves, p, trials=spec.trials,
                                        title=f"{spec.config.get('name')}: mean L(k)")
        paths.append(p)
    point = spec.points[0]
    try:
        s = setup(load_scenario(spec.config, point), seed=spec.seeds[0])
    except RendezvousError:
        return paths
    p = out / "deployment.png"
    plotting.save_deployment(s.positions, s.graph, s.obstacles, p,
                             arena=(spec.config["arena"]["x"], spec.config["arena"]["y"]),
                             title=f"{spec.config.get('name')}, trial 0 (seed {spec.seeds[0]})",
                             leaders=s.forest.leaders)
    paths.append(p)
    return paths


def run_sweep(
    scenario,
    trials: int,
    out,
    *,
    sets: Sequence[str] = (),
    grid: dict | None = None,
    seed: int | None = None,
    jobs: int = 1,
    backend: str = "local",
    address: str | None = None,
    progress: Callable[[int, int], None] | None = None,
    figures: bool = True,
) -> SweepResult:
    """Run (or resume) a sweep into the folder ``out``.

    Parameters
    ----------
    scenario : str, path, mapping or Scenario
    trials : int
        Trials per grid point.
    out : path
        The sweep folder (created; resumed when it holds the same sweep).
    sets : sequence of str
        ``key=v1,v2,...`` overrides forming the grid (see :func:`parse_set`).
    seed : int, optional
        Base seed (default: the scenario's).
    jobs : int
        Parallel workers (local processes; Ray CPUs or Dask workers of a local cluster).
    backend : {"local", "ray", "dask"}
    address : str, optional
        Ray or Dask cluster to connect to instead of starting a local one.
    progress : callable, optional
        ``progress(done, total)`` after every finished trial.

    Returns
    -------
    SweepResult
    """
    t0 = time.perf_counter()
    if backend not in BACKENDS:
        raise ScenarioError(f"unknown backend {backend!r}{did_you_mean(backend, BACKENDS)}; "
                            f"choose one of {', '.join(BACKENDS)}")
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise ScenarioError(f"--jobs must be a positive integer, got {jobs!r}")
    spec = make_spec(scenario, trials, sets=sets, grid=grid, seed=seed)
    out = Path(out)
    _check_folder(out, spec)
    out.mkdir(parents=True, exist_ok=True)
    (out / "trials").mkdir(exist_ok=True)
    for stale in (out / "trials").glob(".*.tmp"):  # left by a kill during a write
        stale.unlink()
    atomic_write_json(out / "sweep.json", spec.to_dict())
    atomic_write_text(out / "config.yaml", yaml.safe_dump(spec.config, sort_keys=False))

    seeds = spec.seeds
    tasks, skipped = [], 0
    for pi, point in enumerate(spec.points):
        label = point_label(pi, point)
        for t, s in enumerate(seeds):
            path = _trial_path(out, label, t)
            if path.exists():
                skipped += 1
                continue
            tasks.append((path.name, spec.config, point, s))
    total = len(spec.points) * spec.trials
    done = [skipped]
    if progress is not None:
        progress(done[0], total)

    def on_done(name: str, record: dict) -> None:
        atomic_write_json(out / "trials" / name, record)
        done[0] += 1
        if progress is not None:
            progress(done[0], total)

    if tasks:
        if backend == "local":
            _local(tasks, jobs, on_done)
        elif backend == "ray":
            _ray(tasks, jobs, on_done, address)
        else:
            _dask(tasks, jobs, on_done, address)
    records = load_trials(out, spec)
    rows, agg = write_tables(out, spec, records)
    if figures:
        write_figures(out, spec, records)
    return SweepResult(out, rows, agg, ran=len(tasks), skipped=skipped,
                       wall_time=time.perf_counter() - t0)
