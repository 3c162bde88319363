"""Stand-in for ``rps.utilities``: ``transformations`` and ``barrier_certificates``."""
