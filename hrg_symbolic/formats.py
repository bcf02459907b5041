"""Deprecated alias of ``hrg_symbolic.recording.formats`` (kept for one version): import from there.

This module only re-exports the names it had; nothing in the package imports it.
"""
from .recording.binary import (FORMATS, SUFFIXES, _CANONICAL, _MATLAB_NAME, _VERSION_KEYS,
                               _decode_attr, _h5_text, _is_column, _key, _put, _read_hdf5,
                               _read_mat5, _read_parquet, format_of)
from .recording.formats import (_MAT73_HEADER, _contents, _matlab_names, _write_hdf5, _write_mat5,
                                _write_mat73, _write_parquet, convert, same_recording,
                                write_recording_as)
from .recording.loader import read_binary
__all__ = ['FORMATS', 'SUFFIXES', 'format_of', 'read_binary', 'write_recording_as', 'same_recording', 'convert']
