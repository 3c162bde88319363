"""The trial store: a sweep folder, its trial files, and resuming.

``OUT/sweep.json`` holds the resolved base config, the grid, the base seed, the trial
seeds and the package version; ``OUT/config.yaml`` the base config.  Every finished trial
is written atomically to ``OUT/trials/<point label>__t<trial>.json``.  Started again on
the same folder, a sweep skips the trials whose file holds that trial's record, so an
interrupted sweep resumes where it stopped and loses nothing; a file that cannot be read
(cut short by a full disk, edited by hand) is run again, and the sweep says so.  A folder
that holds a different sweep is refused.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

import yaml

from ..errors import ScenarioError
from ..io import atomic_write_json, atomic_write_text
from .grid import SweepSpec, point_label

__all__ = ["trial_path", "check_folder", "prepare_folder", "read_trial", "pending_tasks",
           "load_trials", "check_batch", "batch_sizes", "write_trials", "record_text"]


def trial_path(out: Path, label: str, trial: int) -> Path:
    """``OUT/trials/<label>__t<trial:05d>.json``."""
    return Path(out) / "trials" / f"{label}__t{trial:05d}.json"


def check_folder(out: Path, spec: SweepSpec) -> None:
    """Refuse a folder that holds another sweep (or stray trial files without a sweep)."""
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
        verb = "differs" if len(diff) == 1 else "differ"
        raise ScenarioError(
            f"{out} holds a different sweep (its {', '.join(diff)} {verb}): resume it with "
            "the same scenario, --set and --seed, or use a new --out"
        )


def prepare_folder(out: Path, spec: SweepSpec) -> None:
    """Check, create and describe the folder: ``sweep.json``, ``config.yaml``, ``trials/``."""
    check_folder(out, spec)
    out.mkdir(parents=True, exist_ok=True)
    (out / "trials").mkdir(exist_ok=True)
    for stale in (out / "trials").glob(".*.tmp"):  # left by a kill during a write
        stale.unlink()
    atomic_write_json(out / "sweep.json", spec.to_dict())
    atomic_write_text(out / "config.yaml", yaml.safe_dump(spec.config, sort_keys=False))


def read_trial(path: Path, point: dict, seed: int) -> tuple[dict | None, str | None]:
    """``(record, None)`` when ``path`` holds the record of that trial, else
    ``(None, why)`` (``why`` is ``None`` when the file does not exist)."""
    try:
        text = path.read_text()
    except FileNotFoundError:
        return None, None
    except OSError as exc:
        return None, exc.strerror or str(exc)
    try:
        rec = json.loads(text)
    except ValueError:
        return None, "not valid JSON"
    if not isinstance(rec, dict) or rec.get("status") not in ("ok", "error"):
        return None, "not a trial record"
    if rec.get("seed") != seed or json.dumps(rec.get("overrides"), sort_keys=True) != \
            json.dumps(point, sort_keys=True):
        return None, "the record of another trial"
    if rec["status"] == "ok" and not isinstance(rec.get("lyapunov"), list):
        return None, "an incomplete record"
    return rec, None


def record_text(record: dict) -> str:
    """A trial record as JSON text: one top-level key a line, each value on its line.

    Written by the C encoder (``json.dumps`` without ``indent``), about ten times faster
    than the indented text of :func:`rendezvous.io.atomic_write_json`, whose per-value
    lines put each of a trial's hundreds of Lyapunov values on a line of its own (the
    largest part of a sweep's writing before).  ``json.loads`` reads the same record.

    Examples
    --------
    >>> print(record_text({"status": "ok", "k_stop": 3, "lyapunov": [1.5, 0.25]}), end="")
    {
      "status": "ok",
      "k_stop": 3,
      "lyapunov": [1.5, 0.25]
    }
    """
    if not record:
        return "{}\n"
    lines = ",\n".join(f"  {json.dumps(str(k))}: {json.dumps(v)}" for k, v in record.items())
    return "{\n" + lines + "\n}\n"


def write_trials(folder: Path, items) -> list[str]:
    """Write trial records ``[(file name, record), ...]`` into ``folder``, atomically, and
    return the texts written (:func:`record_text`), in order.

    Each file holds :func:`record_text` and is published as
    :func:`rendezvous.io.atomic_write_bytes` would (a temporary file synced to disk,
    then moved into place, the same file mode), but the records of a batch are first
    all written, then all synced, then all moved: the disk commits most of them at once
    instead of one by one (a batch of 250 files in a fraction of the time).
    """
    import os
    import tempfile

    from ..io import publish

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    open_files: list = []
    texts: list[str] = []
    try:
        for name, record in items:
            fd, tmp = tempfile.mkstemp(prefix=f".{name}.", suffix=".tmp", dir=folder)
            open_files.append([fd, tmp, folder / name])
            texts.append(record_text(record))
            data = texts[-1].encode("utf-8")
            view = memoryview(data)
            while view:
                view = view[os.write(fd, view):]
        for entry in open_files:
            os.fsync(entry[0])
        for entry in open_files:
            os.close(entry[0])
            entry[0] = None
            publish(entry[1], entry[2])
        return texts
    except BaseException:
        for fd, tmp, _ in open_files:
            if fd is not None:
                os.close(fd)
            if os.path.exists(tmp):
                os.unlink(tmp)
        raise


def check_batch(batch) -> str | int:
    """``--batch``: ``"auto"``, ``"off"`` or a positive trial count (one clear line else)."""
    if isinstance(batch, str):
        text = batch.strip().lower()
        if text in ("auto", "off"):
            return text
        try:
            batch = int(text)
        except ValueError:
            raise ScenarioError(f"--batch must be auto, off or a positive number of trials, "
                                f"got {batch!r}") from None
    if isinstance(batch, bool) or not isinstance(batch, int) or batch < 1:
        raise ScenarioError(f"--batch must be auto, off or a positive number of trials, "
                            f"got {batch!r}")
    return batch


def batch_sizes(pending: int, batch, jobs: int, n_robots: int | None,
                k_max: int | None = None) -> list[int]:
    """How ``pending`` trials of one grid point are cut into tasks.

    ``off``: one trial a task (sizes all 1).  A number: tasks of that many trials.
    ``auto``: as few tasks as keep every worker busy for two rounds (so that trial files
    arrive while the sweep runs, and a Ctrl-C keeps the finished rounds), each at most
    :func:`rendezvous.sim.batch.auto_batch` trials (robots and trajectory bytes bounded).

    Examples
    --------
    >>> batch_sizes(1000, "auto", 2, 30, 1000)
    [250, 250, 250, 250]
    >>> batch_sizes(8, "auto", 2, 60, 10000), batch_sizes(50, "auto", 2, 60, 10000)
    ([2, 2, 2, 2], [13, 13, 13, 11])
    >>> batch_sizes(5, 2, 1, 30), batch_sizes(3, "off", 4, 30)
    ([2, 2, 1], [1, 1, 1])
    """
    from ..sim.batch import auto_batch

    if pending <= 0:
        return []
    if batch == "off":
        return [1] * pending
    if batch == "auto":
        cap = auto_batch(n_robots or 100, k_max or 1000)
        tasks = max(min(2 * jobs, pending), -(-pending // cap))
        tasks = -(-tasks // jobs) * jobs if tasks > jobs else tasks  # whole rounds of workers
        size = -(-pending // tasks)
    else:
        size = int(batch)
    full, rest = divmod(pending, size)
    return [size] * full + ([rest] if rest else [])


def _shape(config: dict, point: dict) -> tuple[int | None, int | None]:
    """Robots and ``k_max`` of a grid point (``None`` where unknown)."""
    from ..scenarios import load_scenario

    try:
        sc = load_scenario(config, point)
    except Exception:  # noqa: BLE001 - the trials will say what is wrong
        return None, None
    d = sc.robots.deployment
    n = sc.robots.count
    if n is None and getattr(d, "positions", None) is not None:
        n = len(d.positions)
    return (None if n is None else int(n)), int(sc.k_max)


def pending_tasks(out: Path, spec: SweepSpec, notify: Callable[[str], None],
                  batch="off", jobs: int = 1) -> tuple[list, int]:
    """The tasks still to run and the number of trials already done.

    A trial file that cannot be read is run again: ``notify`` gets one line naming it.
    Trial 0 of every grid point keeps its deployment, for the deployment figure.  With
    ``batch`` other than ``"off"`` the pending trials of a grid point are grouped into
    batch tasks (:func:`batch_sizes`, :func:`rendezvous.sweep.trial.run_trials`); each
    trial's file is still its own, so a sweep resumes trial by trial.
    """
    batch = check_batch(batch)
    tasks, skipped = [], 0
    for pi, point in enumerate(spec.points):
        label = point_label(pi, point)
        todo = []
        for t, s in enumerate(spec.seeds):
            path = trial_path(out, label, t)
            rec, why = read_trial(path, point, s)
            if rec is not None:
                skipped += 1
                continue
            if why is not None:
                notify(f"{path} is unreadable ({why}): running trial {t} of point {pi} again")
            todo.append((path.name, s, t == 0))
        if batch == "off":
            tasks += [(name, spec.config, point, s, dep) for name, s, dep in todo]
            continue
        start = 0
        for size in batch_sizes(len(todo), batch, jobs, *_shape(spec.config, point)):
            tasks.append(("batch", spec.config, point, todo[start:start + size]))
            start += size
    return tasks, skipped


def load_trials(out, spec: SweepSpec | None = None, known: dict | None = None) -> list[dict]:
    """Every readable trial record of a sweep folder, in (grid point, trial) order, with
    its ``point`` index, ``label`` and ``trial`` index added.

    ``known``: ``{file name: record}`` of trial files this process has just written
    (:func:`write_trials` returns their texts; the record is that text read back), used
    instead of reading those files again.
    """
    out = Path(out)
    known = known or {}
    if spec is None:
        from .grid import trial_seeds

        spec_d = json.loads((out / "sweep.json").read_text())
        points = [(p["label"], p["overrides"]) for p in spec_d["points"]]
        seeds = spec_d.get("seeds") or trial_seeds(spec_d["base_seed"], spec_d["trials"])
    else:
        points = [(point_label(i, p), p) for i, p in enumerate(spec.points)]
        seeds = spec.seeds
    rows = []
    for pi, (label, point) in enumerate(points):
        for t, s in enumerate(seeds):
            path = trial_path(out, label, t)
            rec = known.get(path.name)
            if rec is None:
                rec, _ = read_trial(path, point, s)
            if rec is not None:
                rows.append({"point": pi, "label": label, "trial": t, **rec})
    return rows
