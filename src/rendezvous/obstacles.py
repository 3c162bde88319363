"""Polygon obstacles and line of sight (R19).

With obstacles, two robots sense each other only when they are within ``S_R`` *and* the
segment between them neither touches nor crosses an obstacle (SEMANTICS R19; Sec. III-B:
"we assume that there is a collision-free path (i.e., no obstacles blocking the line of
sight) in every edge"; Sec. V-H, Scenario 5).  Obstacles are closed sets: a segment that
only grazes a vertex or runs along an edge is blocked, and a robot on an obstacle's
boundary is inside it.

Every query is vectorized with shapely 2: the segments of all robot pairs are built in one
:func:`shapely.linestrings` call and tested against an :class:`shapely.STRtree` of the
polygons in one bulk query, so there is no Python loop over robot pairs.

A scenario lists obstacles as vertex lists::

    obstacles:
      polygons:
        - [[8, 8], [17, 8], [17, 12], [8, 12]]
        - [[30, 5], [40, 5], [35, 13]]

Vertex order may be clockwise or counter-clockwise (it is normalized to
counter-clockwise); a closing vertex equal to the first is dropped.  A polygon with fewer
than three distinct vertices, zero area or a self-intersecting boundary is rejected with
a message naming it.

References
----------
Sec. III-B and Sec. V-H (Scenario 5) of the paper; SEMANTICS R19.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import shapely
from shapely import STRtree

from .errors import ScenarioError

__all__ = ["Obstacles", "normalize_polygon"]


def normalize_polygon(vertices, index: int = 0) -> np.ndarray:
    """Validate one obstacle's vertex list and return it counter-clockwise.

    Parameters
    ----------
    vertices : (V, 2) array-like
        The boundary, open (a closing vertex equal to the first is dropped).
    index : int
        The obstacle's position in its list, used in error messages.

    Returns
    -------
    (V, 2) float ndarray
        Counter-clockwise vertices, starting at the given first vertex when it already was.

    Raises
    ------
    ScenarioError
        Fewer than 3 distinct vertices, non-finite numbers, zero area, or a boundary that
        crosses or touches itself.

    Examples
    --------
    >>> normalize_polygon([[0, 0], [0, 1], [1, 1], [1, 0]]).tolist()   # clockwise in
    [[1.0, 0.0], [1.0, 1.0], [0.0, 1.0], [0.0, 0.0]]
    """
    try:
        v = np.asarray(vertices, dtype=float)
    except (TypeError, ValueError):
        raise ScenarioError(
            f"obstacle {index}: vertices must be a list of [x, y] pairs"
        ) from None
    if v.ndim != 2 or v.shape[1] != 2:
        raise ScenarioError(
            f"obstacle {index}: vertices must be a list of [x, y] pairs, got shape {v.shape}"
        )
    if not np.isfinite(v).all():
        raise ScenarioError(f"obstacle {index}: vertices must be finite numbers")
    if len(v) > 1 and np.array_equal(v[0], v[-1]):
        v = v[:-1]
    # consecutive repeats add nothing and would look like a degenerate edge
    keep = np.ones(len(v), dtype=bool)
    if len(v) > 1:
        keep[1:] = np.any(v[1:] != v[:-1], axis=1)
    v = v[keep]
    if len(np.unique(v, axis=0)) < 3:
        raise ScenarioError(
            f"obstacle {index}: a polygon needs at least 3 distinct vertices, got {len(v)}"
        )
    if np.linalg.matrix_rank(v - v[0]) < 2:
        raise ScenarioError(f"obstacle {index}: the polygon has zero area (collinear vertices)")
    poly = shapely.Polygon(v)
    if not poly.is_valid:
        reason = shapely.is_valid_reason(poly)
        raise ScenarioError(
            f"obstacle {index}: invalid polygon, its boundary crosses or touches itself "
            f"({reason}); list the vertices in order around the boundary"
        )
    if not poly.area > 0.0:  # pragma: no cover - a valid non-collinear ring has area
        raise ScenarioError(f"obstacle {index}: the polygon has zero area")
    if not poly.exterior.is_ccw:
        v = v[::-1].copy()
    return v


class Obstacles:
    """A fixed set of polygon obstacles with vectorized line-of-sight queries (R19).

    Parameters
    ----------
    polygons : sequence of (V, 2) array-like
        Vertex lists (see :func:`normalize_polygon`).  Obstacles may overlap.

    Attributes
    ----------
    vertices : list of (V, 2) float ndarray
        Counter-clockwise vertex lists.
    geometries : (P,) ndarray of shapely.Polygon

    Examples
    --------
    >>> obs = Obstacles([[[1, -1], [2, -1], [2, 1], [1, 1]]])
    >>> q = np.array([[0.0, 0.0], [3.0, 0.0], [0.0, 2.0], [3.0, 2.0]])
    >>> obs.visible(q, np.array([[0, 1], [2, 3], [0, 2]])).tolist()
    [False, True, True]
    >>> obs.contains(np.array([[1.5, 0.0], [1.0, 0.0], [0.0, 0.0]])).tolist()
    [True, True, False]
    """

    def __init__(self, polygons: Sequence):
        if isinstance(polygons, Obstacles):
            polygons = polygons.vertices
        self.vertices = [normalize_polygon(p, i) for i, p in enumerate(polygons)]
        self.geometries = np.array([shapely.Polygon(v) for v in self.vertices], dtype=object)
        shapely.prepare(self.geometries)
        self._tree = STRtree(self.geometries)
        self._union = shapely.union_all(self.geometries) if len(self.geometries) else None
        if self._union is not None:
            shapely.prepare(self._union)
        self._bounds = (
            shapely.bounds(self.geometries) if len(self.geometries) else np.empty((0, 4))
        )

    # ------------------------------------------------------------------ properties --
    def __len__(self) -> int:
        return len(self.vertices)

    def __repr__(self) -> str:
        return f"Obstacles({len(self)} polygons, area {self.area:.6g})"

    @property
    def area(self) -> float:
        """Area covered by the obstacles (overlaps counted once)."""
        return 0.0 if self._union is None else float(self._union.area)

    def to_list(self) -> list[list[list[float]]]:
        """Vertex lists as plain nested lists (JSON/YAML friendly)."""
        return [v.tolist() for v in self.vertices]

    @classmethod
    def from_config(cls, config) -> "Obstacles | None":
        """From a scenario's ``obstacles`` section (model or mapping); ``None`` if empty."""
        if config is None:
            return None
        polys = config.get("polygons") if isinstance(config, dict) else config.polygons
        return cls(polys) if polys else None

    # --------------------------------------------------------------------- queries --
    def visible_segments(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Whether each segment ``a[e] -> b[e]`` is clear of every obstacle.

        Parameters
        ----------
        a, b : (E, 2) float arrays
            Segment end points.

        Returns
        -------
        (E,) bool ndarray
            ``False`` where the closed segment touches or crosses an obstacle (R19).
        """
        a = np.asarray(a, dtype=float).reshape(-1, 2)
        b = np.asarray(b, dtype=float).reshape(-1, 2)
        clear = np.ones(len(a), dtype=bool)
        if not len(a) or not len(self.geometries):
            return clear
        # only segments whose box meets an obstacle's box are turned into geometries
        idx = np.flatnonzero(self.near_segments(a, b))
        if not idx.size:
            return clear
        coords = np.stack([a[idx], b[idx]], axis=1)
        segments = shapely.linestrings(coords)
        hit, _ = self._tree.query(segments, predicate="intersects")
        clear[idx[hit]] = False
        return clear

    def near_segments(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Whether each segment meets an obstacle's bounding box: ``(E,)`` bool.

        A cheap numpy prefilter (box-box overlap, then the exact segment-box slab test,
        on boxes widened by a hair so that rounding never drops a touching segment): a
        segment that is not near is certainly clear.
        """
        a = np.asarray(a, dtype=float).reshape(-1, 2)
        b = np.asarray(b, dtype=float).reshape(-1, 2)
        near = np.zeros(len(a), dtype=bool)
        lo = np.minimum(a, b)
        hi = np.maximum(a, b)
        d = b - a
        for x0, y0, x1, y1 in self._bounds.tolist():  # loop over the few obstacles
            pad = 1e-9 * max(1.0, abs(x0), abs(x1), abs(y0), abs(y1))
            x0, y0, x1, y1 = x0 - pad, y0 - pad, x1 + pad, y1 + pad
            cand = np.flatnonzero(
                (lo[:, 0] <= x1) & (hi[:, 0] >= x0) & (lo[:, 1] <= y1) & (hi[:, 1] >= y0)
            )
            if not cand.size:
                continue
            s_lo = np.zeros(cand.size)
            s_hi = np.ones(cand.size)
            for k, (c0, c1) in enumerate(((x0, x1), (y0, y1))):
                ak = a[cand, k]
                dk = d[cand, k]
                flat = dk == 0.0
                with np.errstate(divide="ignore", invalid="ignore"):
                    t0 = (c0 - ak) / dk
                    t1 = (c1 - ak) / dk
                inside = (ak >= c0) & (ak <= c1)
                s_lo = np.maximum(s_lo, np.where(flat, np.where(inside, -np.inf, np.inf),
                                                 np.minimum(t0, t1)))
                s_hi = np.minimum(s_hi, np.where(flat, np.where(inside, np.inf, -np.inf),
                                                 np.maximum(t0, t1)))
            near[cand[s_lo <= s_hi]] = True
        return near

    def visible(self, positions: np.ndarray, edges: np.ndarray) -> np.ndarray:
        """Line-of-sight mask of robot pairs (R19).

        Parameters
        ----------
        positions : (N, 2) float array
        edges : (E, 2) int array
            Robot pairs ``(i, j)``.

        Returns
        -------
        (E,) bool ndarray
            ``True`` where the segment ``q_i q_j`` neither touches nor crosses an obstacle.
        """
        q = np.asarray(positions, dtype=float)
        e = np.asarray(edges, dtype=np.intp).reshape(-1, 2)
        return self.visible_segments(q[e[:, 0]], q[e[:, 1]])

    def contains(self, positions: np.ndarray) -> np.ndarray:
        """Whether each point lies in an obstacle, boundary included: ``(..., 2) -> (...)``."""
        p = np.asarray(positions, dtype=float)
        shape = p.shape[:-1]
        if self._union is None:
            return np.zeros(shape, dtype=bool)
        flat = p.reshape(-1, 2)
        return shapely.intersects_xy(self._union, flat[:, 0], flat[:, 1]).reshape(shape)

    def count_inside(self, trajectory: np.ndarray) -> np.ndarray:
        """Robots inside an obstacle at each step: ``(K+1, N, 2) -> (K+1,)`` int array.

        One vectorized point-in-polygon call on the flattened trajectory.
        """
        t = np.asarray(trajectory, dtype=float)
        return self.contains(t).sum(axis=-1).astype(np.intp)


# ------------------------------------------------------------------ run results --
def obstacle_fields(obstacles: Obstacles | None, trajectory, final_positions,
                    counted=None) -> dict:
    """The obstacle fields of a :class:`~rendezvous.results.RunResult`.

    ``inside_obstacle`` (K+1,) counts robots inside an obstacle after each step: computed
    after the run from the trajectory in one vectorized call, or, with summary recording
    (no trajectory), taken from ``counted``, the engine's count during the run.
    ``inside_obstacle_final`` is the count at the final positions.
    """
    if obstacles is None:
        return {}
    inside = counted if trajectory is None else obstacles.count_inside(trajectory)
    return {
        "obstacles": obstacles.to_list(),
        "inside_obstacle": inside,
        "inside_obstacle_final": int(obstacles.contains(final_positions).sum()),
    }


def obstacle_summary(result) -> dict:
    """JSON keys about obstacles (stable; present with and without obstacles).

    ``inside_obstacle_checked`` says what was checked: ``"every_step"`` (from the
    trajectory, or counted during a summary-recorded run), ``"final_positions"`` (only the
    final count is known: ``max_robots_inside_obstacle`` is then the final count and
    ``steps_with_robot_inside_obstacle`` is ``null``), or ``null`` (no obstacles).
    """
    polys = getattr(result, "obstacles", None)
    inside = getattr(result, "inside_obstacle", None)
    final = getattr(result, "inside_obstacle_final", None)
    if not polys:
        return {
            "n_obstacles": 0,
            "inside_obstacle_checked": None,
            "robots_inside_obstacle_final": 0,
            "max_robots_inside_obstacle": 0,
            "steps_with_robot_inside_obstacle": 0,
        }
    every = inside is not None
    return {
        "n_obstacles": len(polys),
        "inside_obstacle_checked": "every_step" if every else "final_positions",
        "robots_inside_obstacle_final": int(final or 0),
        "max_robots_inside_obstacle": int(inside.max()) if every else int(final or 0),
        "steps_with_robot_inside_obstacle": int((inside > 0).sum()) if every else None,
    }
