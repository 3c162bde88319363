"""The stand-in's call log (test infrastructure: module state on purpose).

:data:`CALLS` lists ``(name, iteration)`` for every API call, ``iteration`` being the
number of completed ``Robotarium.step`` calls of the newest simulator at that moment.
Environment variables read by ``Robotarium.debug``:

``RPS_STANDIN_REPORT``
    Path of a JSON report (counts of errors and warnings, iterations, flags, and under
    ``calls`` the names of every call up to ``debug``, in order).
``RPS_STANDIN_POSES``
    Path of an ``.npy`` file with the pose history, shape ``(K + 1, 3, N)``.
"""

CALLS: list[tuple[str, int]] = []
ITERATION = [0]


def record(name: str) -> None:
    CALLS.append((name, ITERATION[0]))


def reset() -> None:
    """Forget the log (tests call this between simulators)."""
    CALLS.clear()
    ITERATION[0] = 0
