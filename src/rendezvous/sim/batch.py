"""Batched trials: ``B`` independent runs advanced by one vectorized step.

A Monte-Carlo study runs many short trials of one scenario shape (Scenario 2: 30 robots,
~400 steps each); one at a time, every trial pays the Python cost of each of its steps.
:class:`BatchSimulation` concatenates the robots of ``B`` trials (trial ``b``'s robot
``u`` is row ``b n + u``) and advances them all with one call of the controller per
step.  The trials are disjoint forests, so their flattened parent and root arrays (ids
offset by ``b n``) form one forest that the unchanged controllers serve; who senses whom
is decided inside each trial's block of rows (:class:`BatchSensor`), never by moving
positions apart, so every floating-point operation on a robot is the one its own run
makes.  Each trial stops on its own (Eq. 15, R4, or the realizable rule): its state
(positions, tree, path lengths) is kept at its own ``k_stop`` and its metrics end there.

Bit-identical to running the trials one by one (``tests/test_batch.py`` compares every
field of each trial's :class:`~rendezvous.results.RunResult`): the per-robot arithmetic is
elementwise and the same; each trial's ``L(k)`` is summed over a ``(B, C)`` array along
its contiguous last axis, which numpy reduces row by row with the same pairwise sum as
the 1-D sum of one run; maxima do not depend on order; the controllers' ``bincount``
sums see each observer's neighbours in the same order.  At the end each trial's own
:class:`~rendezvous.sim.engine.Simulation` receives its state and log and builds its
result through :meth:`Simulation.finish` and :meth:`RunResult.from_log
<rendezvous.results.RunResult.from_log>`, the code every single run uses.

What can join a batch (:func:`batch_reason`): the single integrator without a barrier,
exact sensing (fixed local frames allowed), ``output.record: full``, the controllers
``hierarchical``, ``consensus`` and ``circumcenter``, and no events or herding.  Trials
with faults, herding, unicycles, barriers, noisy or bearing-only sensing, summary
recording or another controller run one by one (their events, random streams and
physical tracking act per run; batching them would not be clearer than running them).
Trials share a batch when their shapes agree (:func:`batch_key`: robots, groups, counted
robots, parameters, controller, meeting rule, obstacles).

References
----------
Eq. (1), (13)-(15); SEMANTICS R1, R2, R4, R6, R7, R19; issue 12 item 1.
"""

from __future__ import annotations

import copy
import time

import numpy as np

from ..controllers.base import Observation, Problem, saturate
from ..controllers.circumcenter import Circumcenter
from ..controllers.consensus import Consensus
from ..controllers.hierarchical import Hierarchical
from ..dynamics import SingleIntegrator
from ..sensing import Frames, Sensor
from .engine import Simulation

__all__ = ["BatchSimulation", "BatchSensor", "batch_reason", "batch_key", "run_batched",
           "BATCH_CONTROLLERS", "BATCH_ROBOTS"]

#: controllers whose step is elementwise per robot (or per observer, in neighbour order)
BATCH_CONTROLLERS = (Hierarchical, Consensus, Circumcenter)
#: ``--batch auto`` puts at most this many robots (trials x robots) in one batch
BATCH_ROBOTS = 8192
_CHUNK = 256  # steps per trajectory chunk


def batch_reason(sim: Simulation) -> str | None:
    """Why ``sim`` cannot join a batch, or ``None`` when it can (see the module notes)."""
    if type(sim.controller) not in BATCH_CONTROLLERS:
        return f"controller {getattr(sim.controller, 'name', type(sim.controller).__name__)}"
    if type(sim.dynamics) is not SingleIntegrator:
        return "dynamics other than the single integrator"
    if sim.barrier is not None:
        return "a barrier certificate"
    if len(sim.events) or sim.herding is not None:
        return "events or herding"
    if type(sim.sensor) is not Sensor:
        return f"sensing model {sim.sensor.model}"
    if sim.record != "full" or sim.log.trajectory is None \
            or getattr(sim, "_rec", None) is not None:
        return "no in-memory trajectory (output.record summary, output.every or a store)"
    if sim.k != 0:
        return "a run already started"
    if sim.q0.shape[0] < 2 or not sim._counted_idx.size:
        return "fewer than two robots or no counted robot"
    return None


def _controller_params(c) -> tuple:
    return (type(c),) + tuple(sorted(
        (k, repr(v)) for k, v in vars(c).items()
        if not k.startswith("_") and k not in ("problem", "rng")))


def _obstacle_key(obstacles):
    if obstacles is None:
        return None
    return tuple(tuple(map(tuple, np.asarray(v, dtype=float).tolist()))
                 for v in obstacles.vertices)


def batch_key(sim: Simulation) -> tuple:
    """What trials of one batch must share: sizes, parameters, controller, meeting rule,
    obstacles (R19), frames or none."""
    return (sim.q0.shape[0], sim.forest.leaders.size, sim._counted_idx.size, sim.dt,
            sim.max_speed, sim.sensing_range, sim.merge_radius, sim.k_max,
            sim.strict_range, sim.frames is None, sim.connectivity,
            _controller_params(sim.controller), repr(sim.meeting),
            _obstacle_key(sim.obstacles), None if sim.arena is None else sim.arena.tobytes())


class BatchSensor(Sensor):
    """The exact sensor over the concatenated robots of a batch.

    Relative measurements are the base class's, row by row.  Who senses whom
    (:meth:`neighbor_pairs`) is decided inside each trial's block of ``n`` rows: every
    pair ``i < j`` of a trial is tested with ``dx * dx + dy * dy <= S_R * S_R`` (the
    k-d tree's test in :func:`rendezvous.graph.disk_edges`), then line of sight (R19);
    robots of different trials never see each other.
    """

    def __init__(self, sensing_range, frames, strict_range, n: int, trials: int):
        super().__init__(sensing_range, frames, strict_range)
        iu, ju = np.triu_indices(n, 1)
        off = (np.arange(trials, dtype=np.intp) * n)[:, None]
        self._pi = (iu[None, :] + off).ravel()
        self._pj = (ju[None, :] + off).ravel()

    def neighbor_pairs(self, obstacles=None):
        if obstacles is None:
            obstacles = self.obstacles
        q = self._q
        x = q[:, 0]
        y = q[:, 1]
        i, j = self._pi, self._pj
        dx = x.take(i) - x.take(j)
        dy = y.take(i) - y.take(j)
        r = self.sensing_range
        keep = dx * dx + dy * dy <= r * r
        i, j = i[keep], j[keep]
        if obstacles is not None and i.size:
            vis = obstacles.visible(q, np.stack([i, j], axis=1))
            i, j = i[vis], j[vis]
        obs = np.concatenate([i, j])
        tgt = np.concatenate([j, i])
        order = np.lexsort((tgt, obs))
        return obs[order], tgt[order]


def _offset(a: np.ndarray, off: int) -> np.ndarray:
    a = np.asarray(a, dtype=np.intp)
    return np.where(a >= 0, a + off, -1)


class BatchSimulation:
    """``B`` trials of one shape advanced together (see the module notes).

    Parameters
    ----------
    sims : sequence of Simulation
        Fresh runs (``k = 0``) that may join a batch (:func:`batch_reason`) and share
        one :func:`batch_key`.  Each keeps its own log; :meth:`run` fills it.
    """

    def __init__(self, sims):
        sims = list(sims)
        if not sims:
            raise ValueError("a batch needs at least one trial")
        for s in sims:
            why = batch_reason(s)
            if why is not None:
                raise ValueError(f"this run cannot join a batch: {why}")
        key = batch_key(sims[0])
        if any(batch_key(s) != key for s in sims[1:]):
            raise ValueError("the trials of a batch must share their shape (batch_key)")
        self.sims = sims

    def run(self, progress=None, configs=None, seeds=None) -> list:
        """Run every trial to its own stop (or ``k_max``); one
        :class:`~rendezvous.results.RunResult` per trial, in order.

        ``progress(k, k_max, phase="simulate")`` is called every 200 batched steps;
        ``configs`` and ``seeds`` (one per trial) are stored in the results as given.
        """
        from ..results import RunResult

        t0 = time.perf_counter()
        self._loop(progress)
        wall = (time.perf_counter() - t0) / len(self.sims)
        out = []
        for b, sim in enumerate(self.sims):
            self._write_back(b, sim)
            log = sim.finish()
            out.append(RunResult.from_log(
                log, wall_time=wall, config=None if configs is None else configs[b],
                seed=None if seeds is None else seeds[b]))
        return out

    # ------------------------------------------------------------------ the loop --
    def _loop(self, progress) -> None:
        sims = self.sims
        s0 = sims[0]
        nb = len(sims)
        n = s0.q0.shape[0]
        c = s0._counted_idx.size
        k_max = s0.k_max
        offs = [b * n for b in range(nb)]
        q = np.concatenate([s.q for s in sims])
        parent = np.concatenate([_offset(s.parent, o) for s, o in zip(sims, offs)])
        root = np.concatenate([_offset(s.root, o) for s, o in zip(sims, offs)])
        active = np.ones(nb * n, dtype=bool)
        is_leader = np.concatenate([s.is_leader for s in sims])
        cidx = np.concatenate([s._counted_idx + o for s, o in zip(sims, offs)])
        croot = np.concatenate([s._counted_root + o for s, o in zip(sims, offs)])
        radii = np.stack([s._radii for s in sims])  # (B, C)
        rmin = np.array([s._rmin for s in sims])
        rmax = radii.max(axis=1)
        group = np.concatenate([_offset(s._group, o) for s, o in zip(sims, offs)])
        meeting = s0.meeting
        realizable = meeting.realizable
        eps = s0.merge_radius
        kmp = np.full(nb, -1, dtype=np.int64)  # first step Eq. 15 held
        kmr = np.full(nb, -1, dtype=np.int64)  # first step the realizable condition held
        bound = np.array([s._meet_bound for s in sims])
        frames = None
        if s0.frames is not None:
            frames = Frames(theta=np.concatenate([s.frames.theta for s in sims]),
                            origin=np.concatenate([s.frames.origin for s in sims]))
        sensor = BatchSensor(s0.sensing_range, frames, s0.strict_range, n, nb)
        sensor.obstacles = s0.obstacles
        ctrl = copy.deepcopy(s0.controller)
        ctrl.reset(Problem(
            n_robots=nb * n,
            leaders=np.concatenate([s.forest.leaders + o for s, o in zip(sims, offs)]),
            dt=s0.dt, max_speed=s0.max_speed, sensing_range=s0.sensing_range,
            merge_radius=eps, reach=meeting.reach if realizable else None), s0.rng)
        # same-group pairs of every trial, for the cluster stop's contact graph
        cpairs = None
        if meeting.cluster:
            iu, ju = np.triu_indices(n, 1)
            pi = (iu[None, :] + np.array(offs, dtype=np.intp)[:, None]).ravel()
            pj = (ju[None, :] + np.array(offs, dtype=np.intp)[:, None]).ravel()
            gi = group[pi]
            keep = (gi >= 0) & (gi == group[pj])
            cpairs = (pi[keep], pj[keep], pi[keep] // n)
        c2 = float(meeting.contact) * float(meeting.contact)
        dt = s0.dt
        vmax = s0.max_speed
        path = np.zeros(nb * n)
        chunks = [np.empty((_CHUNK, nb * n, 2))]
        chunks[0][0] = q
        lyap = np.empty((nb, k_max + 1))
        dmaxs = np.empty((nb, k_max + 1))
        alive = np.ones(nb, dtype=bool)
        self._end = np.full(nb, k_max, dtype=np.int64)
        self._stopped = np.zeros(nb, dtype=bool)
        self._final_q = [None] * nb
        self._final_parent = [None] * nb
        self._final_path = [None] * nb
        hand = []  # (k, robots, old, new), global ids
        k = 0
        while k < k_max and alive.any():
            k += 1
            sensor.update(q)
            cmd = ctrl.step(Observation(k, sensor, parent, root, active, is_leader, None))
            v, speed = saturate(sensor.to_world(cmd.velocity), vmax)
            q_next = np.multiply(v, dt)
            q_next += q
            q = q_next
            path += dt * speed
            new_parent = cmd.new_parent
            if new_parent is not None:
                changed = np.flatnonzero(new_parent != parent)
                if changed.size:
                    live = alive[changed // n]
                    if not live.all():
                        changed = changed[live]
                    if changed.size:
                        hand.append((k, changed, parent[changed],
                                     new_parent[changed].astype(np.intp)))
                    parent = np.array(new_parent, dtype=np.intp, copy=True)
            ci, cj = divmod(k, _CHUNK)
            if ci == len(chunks):
                chunks.append(np.empty((_CHUNK, nb * n, 2)))
            chunks[ci][cj] = q
            d = q.take(cidx, axis=0) - q.take(croot, axis=0)
            x = d[:, 0]
            y = d[:, 1]
            dl = np.sqrt(x * x + y * y).reshape(nb, c)
            lyap[:, k] = dl.sum(axis=1)
            dm = dl.max(axis=1)
            dmaxs[:, k] = dm
            cand = alive & (dm <= bound)
            if cand.any():
                stop = self._check(k, cand, dm, dl, q, eps, kmp, kmr, rmin, radii, rmax,
                                   bound, meeting, cpairs, c2, cidx, croot, n)
                if stop.size:
                    for b in stop.tolist():
                        self._freeze(b, k, q, parent, path, n, True)
                    alive[stop] = False
            if progress is not None and k % 200 == 0:
                progress(k, k_max, phase="simulate")
        for b in np.flatnonzero(alive).tolist():  # truncated at k_max (or never stepped)
            self._freeze(b, k, q, parent, path, n, False)
        self._chunks = chunks
        self._lyap = lyap
        self._dmaxs = dmaxs
        self._kmp = kmp
        self._kmr = kmr
        self._hand = hand
        self._n = n

    def _check(self, k, cand, dm, dl, q, eps, kmp, kmr, rmin, radii, rmax, bound, meeting,
               cpairs, c2, cidx, croot, n) -> np.ndarray:
        """The engine's ``_check_meeting`` for the trials within their bound, at once:
        returns the trials that stop at ``k``."""
        paper = cand & (kmp < 0) & (dm <= eps)
        kmp[paper] = k
        test = cand & (kmr < 0)
        test &= (dm <= rmin) | (dl <= radii).all(axis=1)
        if test.any():
            met = test.copy()
            if meeting.cluster:
                need = test & (dm >= meeting.contact)
                if need.any():
                    met[need] = self._clusters(need, q, cpairs, c2, cidx, croot, n)
            kmr[met] = k
        # _set_meet_bound for the checked trials
        b = np.flatnonzero(cand)
        nb_ = np.where(kmp[b] < 0, eps, -1.0)
        nb_ = np.where(kmr[b] < 0, np.maximum(nb_, rmax[b]), nb_)
        bound[b] = nb_
        km = kmr if meeting.realizable else kmp
        return b[km[b] == k]

    @staticmethod
    def _clusters(need, q, cpairs, c2, cidx, croot, n) -> np.ndarray:
        """:func:`rendezvous.sim.meeting.cluster_met` of the trials in ``need`` (their
        contact graphs are disjoint blocks of one graph)."""
        from scipy.sparse import coo_matrix
        from scipy.sparse.csgraph import connected_components

        pi, pj, pt = cpairs
        sel = need[pt]
        i, j = pi[sel], pj[sel]
        x = q[:, 0]
        y = q[:, 1]
        dx = x.take(i) - x.take(j)
        dy = y.take(i) - y.take(j)
        keep = dx * dx + dy * dy < c2
        i, j = i[keep], j[keep]
        m = q.shape[0]
        graph = coo_matrix((np.ones(i.size, dtype=np.int8), (i, j)), shape=(m, m))
        lab = connected_components(graph, directed=False)[1]
        nb = need.size
        same = (lab.take(cidx) == lab.take(croot)).reshape(nb, -1).all(axis=1)
        return same[need]

    def _freeze(self, b, k, q, parent, path, n, stopped) -> None:
        lo, hi = b * n, (b + 1) * n
        self._end[b] = k
        self._stopped[b] = stopped
        self._final_q[b] = q[lo:hi].copy()
        p = parent[lo:hi]
        self._final_parent[b] = np.where(p >= 0, p - lo, -1).astype(np.intp)
        self._final_path[b] = path[lo:hi].copy()

    # ------------------------------------------------------------- the trials --
    def _write_back(self, b: int, sim: Simulation) -> None:
        """Give trial ``b``'s own engine its state and log at its own end."""
        n = self._n
        lo, hi = b * n, (b + 1) * n
        k = int(self._end[b])
        log = sim.log
        traj = log.trajectory
        for ci, chunk in enumerate(self._chunks):
            a = ci * _CHUNK
            if a > k:
                break
            e = min(a + _CHUNK, k + 1)
            s = max(a, 1)
            if s < e:
                traj[s:e] = chunk[s - a:e - a, lo:hi]
        log.lyapunov[1:k + 1] = self._lyap[b, 1:k + 1]
        log.max_distance_to_leader[1:k + 1] = self._dmaxs[b, 1:k + 1]
        log.path_length[:] = self._final_path[b]
        hands = []
        for kk, r, o, nw in self._hand:
            if kk > k:
                break
            m = (r >= lo) & (r < hi)
            if m.any():
                hands.append((kk, r[m] - lo, o[m] - lo, nw[m] - lo))
        log.handovers = hands
        sim.k = k
        sim.q = self._final_q[b]
        sim.parent = self._final_parent[b]
        sim.dynamics.reset(sim.q)
        stopped = bool(self._stopped[b])
        sim.terminated = stopped
        sim.truncated = not stopped and k >= sim.k_max
        sim.k_stop = k if stopped else None
        kmp, kmr = int(self._kmp[b]), int(self._kmr[b])
        sim._k_meet_paper = kmp if kmp >= 0 else None
        sim._k_meet_real = kmr if kmr >= 0 else None


def run_batched(sims, progress=None, configs=None, seeds=None) -> list:
    """Results of ``sims`` (fresh :class:`Simulation` runs), in order: those that may join
    a batch run batched, grouped by :func:`batch_key`; the others one by one."""
    sims = list(sims)
    configs = [None] * len(sims) if configs is None else list(configs)
    seeds = [None] * len(sims) if seeds is None else list(seeds)
    out = [None] * len(sims)
    groups: dict = {}
    for i, s in enumerate(sims):
        if batch_reason(s) is None:
            groups.setdefault(batch_key(s), []).append(i)
        else:
            out[i] = s.run(config=configs[i], seed=seeds[i])
    for idx in groups.values():
        res = BatchSimulation([sims[i] for i in idx]).run(
            progress=progress, configs=[configs[i] for i in idx], seeds=[seeds[i] for i in idx])
        for i, r in zip(idx, res):
            out[i] = r
    return out
