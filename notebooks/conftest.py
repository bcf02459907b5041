"""nbval settings for the notebooks: stderr (warnings, progress) is not compared.

The notebook kernel is a separate process started in notebooks/: when this test
run imports hrg_symbolic from the source checkout (``python -m pytest`` from the
repository root puts the root first on sys.path), the kernel is given the same
checkout on PYTHONPATH, so that both run the same code.
"""
import os

import hrg_symbolic

_ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

if os.path.dirname(os.path.abspath(hrg_symbolic.__file__)) == os.path.join(_ROOT, "hrg_symbolic"):
    _paths = [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p]
    if _ROOT not in _paths:
        os.environ["PYTHONPATH"] = os.pathsep.join([_ROOT] + _paths)


def pytest_collectstart(collector):
    path = getattr(collector, "path", None)
    if path is not None and str(path).endswith(".ipynb") and hasattr(collector, "skip_compare"):
        collector.skip_compare = tuple(collector.skip_compare) + ("stderr",)
