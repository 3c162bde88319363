import doctest
import importlib

import pytest

MODULES = ["rendezvous.graph", "rendezvous.grouping", "rendezvous.leaders", "rendezvous.distributed"]


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name):
    try:
        mod = importlib.import_module(name)
    except ImportError:
        pytest.skip(f"{name} not present")
    res = doctest.testmod(mod, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert res.failed == 0
