"""A stand-in for the Robotarium's ``rps`` package (V2 API, setup.py 2.1.0) for the tests.

Issue 9 item 5: CI runs an exported experiment script against this package instead of the
real simulator: ``PYTHONPATH=tests/rps_standin python experiment.py``.  It offers the part
of the API a submission uses (``ROBOTARIUM.md``):

* ``rps.robotarium.Robotarium(number_of_robots=..., show_figure=..., initial_conditions=...,
  sim_in_real_time=...)`` with ``get_poses``, ``set_velocities``, ``step``, ``debug``;
* ``rps.utilities.transformations.create_si_to_uni_mapping``;
* ``rps.utilities.barrier_certificates.create_si_barrier_certificate_with_boundary``.

It keeps the real API's shapes (MATLAB-style ``2 x N`` / ``3 x N`` arrays), its input
checks and call-order rules, and integrates unicycle motion with the project's own
functions (``rendezvous.dynamics``), which do what the real ``step`` does; every call is
recorded in :data:`rps._standin.CALLS` so that a test can check the order.  Where the
real simulator and this one differ, see :mod:`rps.robotarium`.
"""

__version__ = "2.1.0+standin"
