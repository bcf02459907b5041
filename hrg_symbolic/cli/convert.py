"""``hrg convert IN... -o OUT [--to FORMAT] [--force]``: recordings in another file format.

IN: recording files or campaign directories, in any format the loader reads
(CSV, HDF5, MATLAB v5/v7.3, Parquet: the file's first bytes decide).  OUT: a
file (one recording; the format from its ending, or ``--to``) or a directory
(a campaign: one file per recording, ``<stem>.<ending>``, ``--to`` needed
when OUT has no format ending).  ``hrg convert IN... OUT`` (OUT last, as ``cp``
takes it) means the same.  Every input is validated as a recording
first; the copy holds the same float64 values and metadata bit for bit
(``formats.same_recording``, checked on the written files unless
``--no-check``).  Never writes into or through an input, over a symbolic link, or
over an existing file without ``--force``.
"""
from __future__ import annotations

from . import UsageError
from .progress import Stages

__all__ = ["add_arguments", "run", "EXAMPLES"]

EXAMPLES = """
hrg convert camp -o camp-h5 --to hdf5
hrg convert camp/rate_p8dps.csv -o run.parquet
"""


def add_arguments(p):
    from ..recording.binary import FORMATS
    from . import INPUT_FORMATS, add_output_option
    p.add_argument("paths", nargs="+", metavar="PATH",
                   help=f"input recordings ({INPUT_FORMATS}) or campaign directories (and "
                        "OUT last when -o is not given)")
    add_output_option(p, "OUT", "the file (one recording) or directory (a campaign) to write")
    p.add_argument("--to", choices=list(FORMATS), default=None,
                   help="output format (default: from OUT's ending; .mat is MATLAB v5, "
                        "mat7.3 the HDF5-based MATLAB format)")
    p.add_argument("--force", action="store_true", help="replace existing output files (never an input)")
    p.add_argument("--no-check", action="store_true",
                   help="do not read the written files back to check they are bit-exact")


def run(args) -> int:
    import os

    from ..recording.formats import convert, same_recording
    from ..recording.record import RecordingError
    from ..recording.loader import load_recording
    from . import reading

    if args.output:
        inputs, out = list(args.paths), args.output
    elif len(args.paths) < 2:
        raise UsageError("give the inputs and -o OUT (a file or a directory)")
    else:
        *inputs, out = args.paths
    if out in inputs:
        raise UsageError(f"-o {out}: is also an input")
    with Stages(["load", "write", "check"], args.quiet, "hrg convert") as st:
        recordings = reading.load(args, inputs)
        st.next()
        written = convert(recordings, out, args.to, overwrite=args.force,
                          inputs=inputs + [str(r.path) for r in recordings])
        st.next()
        if not args.no_check:
            for rec, path in zip(recordings, written):
                try:
                    same = same_recording(rec, load_recording(path))
                except RecordingError as exc:
                    raise ValueError(f"{path}: written, but does not read back ({exc})") from None
                if not same:
                    raise ValueError(f"{path}: written, but does not read back bit for bit")
    for rec, path in zip(recordings, written):
        print(f"{rec.path} -> {path}")
    print(f"{len(written)} recording{'s' if len(written) != 1 else ''} converted"
          + ("" if args.no_check else "; each read back bit for bit identical")
          + f" ({os.path.dirname(os.path.abspath(written[0])) if written else out})")
    return 0
