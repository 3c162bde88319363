"""Stand-in for ``rps.utilities.barrier_certificates`` (rps 2.1.0).

``create_si_barrier_certificate_with_boundary(safety_radius=0.15, barrier_gain=100.0,
magnitude_limit=0.2, boundary_points=None)`` returns ``barrier_certificate(dxi, x)``
(``2 x N`` velocities, positions ``x[:2, :]``), with the real constraints: pairs
``-2 d^T (u_i - u_j) <= gain h^3``, walls ``0.4 gain (wall - r/2 - x)^3``, the inscribed
octagon; a lone robot's command is returned unchanged; an infeasible QP warns and gives
zeros.  Solved by the project's :class:`rendezvous.safety.BarrierCertificate` (exact),
where the real one runs CVXOPT with ``reltol = feastol = 1e-2``: the real answers can
differ from these by that tolerance.  The default boundary ``[-1.7, 1.7, -1.1, 1.1]`` lies
outside the arena (``ROBOTARIUM.md``): using it is recorded in the call log as
``barrier_default_boundary``.
"""

import warnings

import numpy as np

from rendezvous.safety import BarrierCertificate

from .. import _standin

_DEFAULT_BOUNDARY = np.array([-1.7, 1.7, -1.1, 1.1])


def create_si_barrier_certificate_with_boundary(safety_radius=0.15, barrier_gain=100.0,
                                                magnitude_limit=0.2, boundary_points=None):
    """Single-integrator barrier certificate with walls (real signature and defaults)."""
    _standin.record("create_si_barrier_certificate_with_boundary")
    if boundary_points is None:
        _standin.record("barrier_default_boundary")
        bp = _DEFAULT_BOUNDARY
    else:
        bp = np.asarray(boundary_points, dtype=float)
        assert bp.shape == (4,), f"boundary_points must be 4 numbers, got shape {bp.shape}"
    bc = BarrierCertificate(safety_radius=safety_radius, gain=barrier_gain,
                            boundary=tuple(bp), magnitude_limit=magnitude_limit)

    def barrier_certificate(dxi, x):
        _standin.record("barrier_certificate")
        assert dxi.ndim == 2 and dxi.shape[0] == 2, f"dxi must be 2xN, got {dxi.shape}"
        assert x.ndim == 2 and x.shape[0] >= 2 and x.shape[1] == dxi.shape[1], (
            f"x must be 2xN or 3xN with N = {dxi.shape[1]}, got {x.shape}")
        N = dxi.shape[1]
        if N < 2:
            return dxi
        before = bc.infeasible_steps
        out = bc.filter(np.asarray(x[:2, :], dtype=float).T, np.asarray(dxi, dtype=float).T)
        if bc.infeasible_steps > before:
            warnings.warn("create_si_barrier_certificate_with_boundary: QP failed. "
                          "Commanding zero velocities.")
            return np.zeros((2, N))
        return out.T.copy()

    barrier_certificate.certificate = bc  # for the tests: the project's object behind it
    return barrier_certificate
