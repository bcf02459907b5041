"""Benchmark of the finder on physics outside the registry: ``hrg bench oor``.

    python tests/bench_out_of_registry.py [--per-kind 15] [--seed S] [--jobs 2] [--json FILE]

The same as ``python -m hrg_symbolic.cli bench oor ...``: the suite (generator
and blind scorer) is ``hrg_symbolic.bench.out_of_registry``; this script runs it.
"""
from __future__ import annotations

import sys

from hrg_symbolic.cli import main

if __name__ == "__main__":
    sys.exit(main(["bench", "oor"] + sys.argv[1:]))
