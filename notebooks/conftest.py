"""nbval settings for the notebooks: stderr (warnings, progress) is not compared.

The notebook kernel is a separate process started in notebooks/: when this test
run imports hrg_symbolic from the source checkout (``python -m pytest`` from the
repository root puts the root first on sys.path), the kernel is given the same
checkout on PYTHONPATH, so that both run the same code.

One notebook, the quickest, is the smoke run of the default tier; the others are
``slow`` (``python -m pytest -m slow`` runs them).
"""
import os

import pytest

import hrg_symbolic

_ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
_HERE = os.path.dirname(os.path.abspath(__file__))
SMOKE_NOTEBOOK = "02_harmonic_tables.ipynb"

if os.path.dirname(os.path.abspath(hrg_symbolic.__file__)) == os.path.join(_ROOT, "hrg_symbolic"):
    _paths = [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p]
    if _ROOT not in _paths:
        os.environ["PYTHONPATH"] = os.pathsep.join([_ROOT] + _paths)


def pytest_collectstart(collector):
    path = getattr(collector, "path", None)
    if path is not None and str(path).endswith(".ipynb") and hasattr(collector, "skip_compare"):
        collector.skip_compare = tuple(collector.skip_compare) + ("stderr",)


@pytest.hookimpl(tryfirst=True)      # before the -m selection reads the markers
def pytest_collection_modifyitems(items):
    if not os.path.isfile(os.path.join(_HERE, SMOKE_NOTEBOOK)):
        raise pytest.UsageError(f"notebooks/conftest.py: SMOKE_NOTEBOOK {SMOKE_NOTEBOOK} not found")
    for item in items:
        path = str(getattr(item, "path", ""))
        if (path.endswith(".ipynb") and os.path.dirname(path) == _HERE
                and os.path.basename(path) != SMOKE_NOTEBOOK):
            item.add_marker(pytest.mark.slow)
