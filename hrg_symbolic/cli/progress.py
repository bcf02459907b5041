"""A tqdm progress bar over a command's stages, on stderr; off with ``--quiet`` or when
stderr is not a terminal (so pipes, logs and tests see no bar)."""
from __future__ import annotations

import sys

__all__ = ["Stages", "add_quiet_option"]


def add_quiet_option(parser) -> None:
    parser.add_argument("--quiet", action="store_true", help="no progress bar on stderr")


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
        if self.names:
            self.bar.set_description_str(f"{desc}: {self.names[0]}")

    def next(self, name: str | None = None) -> None:
        """The current stage is done; ``name`` (or the next listed one) starts."""
        self.bar.update(1)
        i = min(self.bar.n, len(self.names) - 1)
        self.bar.set_description_str(f"{self.desc}: {name or self.names[i]}")

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.bar.close()
        return False
