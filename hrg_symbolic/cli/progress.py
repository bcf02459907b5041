"""A tqdm progress bar over a command's stages, on stderr; off with ``-q/--quiet`` or when
stderr is not a terminal (so pipes, logs and tests see no bar); with ``-v/--verbose`` and
no terminal, each stage as one line ``hrg fit: fit`` on stderr instead."""
from __future__ import annotations

import sys

__all__ = ["Stages", "add_quiet_option"]


def add_quiet_option(parser) -> None:
    """``-q/--quiet`` and ``-v/--verbose``, the same in every command."""
    parser.add_argument("-q", "--quiet", action="store_true",
                        help="no progress bar or progress messages on stderr")
    parser.add_argument("-v", "--verbose", action="store_true",
                        help="progress as lines on stderr when it is not a terminal, and "
                             "after an error's line where it was raised (for a bug report)")


class Stages:
    """``with Stages(["load", "fit"], quiet) as st: st.next("fit") ...``"""

    def __init__(self, stages, quiet: bool = False, desc: str = "hrg"):
        from tqdm import tqdm

        self.names = list(stages)
        self.enabled = not quiet and sys.stderr.isatty()
        self.bar = tqdm(total=len(self.names), file=sys.stderr, disable=not self.enabled,
                        desc=desc, leave=False, unit="step",
                        bar_format="{desc}: {n_fmt}/{total_fmt} {bar} {elapsed}")
        self.desc = desc
        from .messages import verbose
        self.lines = not quiet and not self.enabled and verbose()
        if self.names:
            self._start(self.names[0])

    def _start(self, name):
        self.bar.set_description_str(f"{self.desc}: {name}")
        if self.lines:
            print(f"{self.desc}: {name}", file=sys.stderr, flush=True)

    def next(self, name: str | None = None) -> None:
        """The current stage is done; ``name`` (or the next listed one) starts."""
        self.bar.update(1)
        i = min(self.bar.n, len(self.names) - 1)
        self._start(name or self.names[i])

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.bar.close()
        return False
