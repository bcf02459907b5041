"""``python -m hrg_symbolic.cli COMMAND ...``: the same as the console script ``hrg``."""
import sys

from . import main

if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
