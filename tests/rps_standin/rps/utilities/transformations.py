"""Stand-in for ``rps.utilities.transformations`` (rps 2.1.0): the near-identity map.

``create_si_to_uni_mapping(projection_distance=0.05)`` returns ``(si_to_uni, uni_to_si)``
with the real semantics and shapes: ``si_to_uni(dxi, states)`` maps ``2 x N``
single-integrator velocities of the look-ahead points to ``2 x N`` ``[v; omega]``
(``v`` the heading component, ``omega`` the lateral component over the projection
distance), ``uni_to_si(states)`` gives the ``2 x N`` look-ahead points
``[x; y] + d [cos theta; sin theta]``.  The arithmetic is the project's
(``rendezvous.dynamics.si_to_uni`` and ``lookahead_points``), vectorized; the real
functions loop over robots with ``T @ R @ dxi`` and may differ in the last bit.
"""

import numpy as np

from rendezvous.dynamics import lookahead_points, si_to_uni as _si_to_uni

from .. import _standin


def create_si_to_uni_mapping(projection_distance=0.05):
    """``(si_to_uni, uni_to_si)`` at ``projection_distance`` (a positive int or float)."""
    assert isinstance(projection_distance, (int, float)) and projection_distance > 0, (
        "projection_distance must be a positive number.")
    d = float(projection_distance)
    _standin.record("create_si_to_uni_mapping")

    def si_to_uni(dxi, states):
        _standin.record("si_to_uni")
        M, N = dxi.shape
        M_states, N_states = states.shape
        assert M == 2, f"dxi must be 2xN. Got {M}x{N}."
        assert M_states == 3, f"states must be 3xN. Got {M_states}x{N_states}."
        assert N == N_states, (
            f"dxi and states must have the same number of columns ({N} vs {N_states}).")
        linear, angular = _si_to_uni(np.asarray(dxi, dtype=float).T, states[2], d)
        return np.vstack([linear, angular])

    def uni_to_si(states):
        _standin.record("uni_to_si")
        assert states.shape[0] == 3, f"states must be 3xN. Got {states.shape[0]}x{states.shape[1]}."
        return lookahead_points(states[:2].T, states[2], d).T.copy()

    return si_to_uni, uni_to_si
