"""Deprecated alias of ``hrg_symbolic.recording.formats`` (kept for one version): import from there.

This module only re-exports the names it had; nothing in the package imports it.
"""
from .recording.binary import FORMATS, SUFFIXES, format_of
from .recording.formats import convert, same_recording, write_recording_as
from .recording.loader import read_binary
__all__ = ['FORMATS', 'SUFFIXES', 'format_of', 'read_binary', 'write_recording_as', 'same_recording', 'convert']
