"""Recording format of the instrument outputs, its loader and writer.

One CSV file per constant-rate run (section 1: the rate table turns the
instrument at a constant Omega_p; the instrument outputs the increments
dpsi and the rates Omega every cycle T_c, (2.2)-(2.5)).  The format::

    # hrg-recording: 1
    # table_rate: -4 deg/s
    # sample_period: 5 ms
    # K_nominal: 0.3027
    # instrument: HRG-17 channel X
    t,dpsi[arcsec],omega[deg/s],As,Ac
    0.005,-67.87,-3.77,96.20,146.88
    ...

* Leading lines ``# key: value unit`` (or ``value [unit]``) carry metadata:
  ``hrg-recording`` (format version, 1), ``table_rate`` (commanded Omega_p,
  signed), ``sample_period`` (T_c) or ``sample_rate``; optional ``K_nominal``
  (the coefficient the instrument divides by, (2.1)), ``instrument``,
  ``channel``, ``date``; other keys are kept as text.  No unit means SI.
* Then a header row and data rows.  Columns: ``t`` and at least one of
  ``dpsi`` (angle per cycle) and ``omega`` (rate); optionally the raw channels
  ``As``, ``Ac`` (any common unit, the same for both) and ``theta`` (the
  instrument's wave angle).  A column may carry a unit in brackets.

Everything is converted to SI on load (rad, s, rad/s).  ``dpsi`` in row i is
psi_meas(t_i) - psi_meas(t_{i-1}) (2.2); the first row's increment is from
the instant one cycle before the first row (t = 0 when t starts at T_c), so
``Recording.psi_meas`` = cumsum(dpsi) is psi_meas(t_i) - psi_meas(t_0 - T_c).
With only ``omega`` recorded, dpsi = omega * T_c (2.4)-(2.5).

Bad input raises ``RecordingError`` whose message is one line
``<file>:<line>: <problem>``.  Dropped samples (a time step of k > 1 sample
periods) are kept as they are -- t stays the true time, nothing is
interpolated -- and reported in ``Recording.gaps`` and ``warnings``; each gap
is classified by the increment recorded after it (``Gap.kind``).  Nothing in
this module opens an input file for writing, and ``write_recording`` writes
through the guarded writer ``safe_io`` (never over or through a loaded input,
never through a symlink, never over an existing file unless asked).

Plausibility: the loader also refuses what no instrument can have
recorded -- a sample period outside [``MIN_SAMPLE_PERIOD``, ``MAX_SAMPLE_PERIOD``],
a table rate or an increment whose per-sample step of the Lissajous angle
2 K |Omega_p| T_c (K = K_nominal, or 1 when it is not given: K < 1 for any
resonator) reaches the section-3 tracker's bound arctg(1/(1+Pi)) (taken at
Pi = 0, pi/4, the widest for any Pi >= 0: ``tracker.max_safe_step``), constant
raw channels, a constant theta column or a channel sample whose Lissajous radius is
more than 100 times the median -- and lists in ``Recording.doubts``
(a subset of ``warnings``) the findings that make any fit of the run
untrustworthy: a recorded mean rate of the wrong sign or size against
``table_rate``.  Size caps: lines of at most ``MAX_LINE`` characters, cells of
at most ``MAX_CELL``, at most ``MAX_COLUMNS`` columns; FIFOs and devices are
refused before they are opened.

>>> import os, tempfile
>>> import numpy as np
>>> d = tempfile.mkdtemp()
>>> path = os.path.join(d, "run.csv")
>>> t = np.arange(1, 6) * 0.01
>>> write_recording(path, {"t": t, "dpsi": np.full(5, 1e-3)},
...                 {"table_rate": 0.1, "sample_period": 0.01, "K_nominal": 0.3})
>>> rec = load_recording(path)
>>> rec.table_rate, rec.sample_period, rec.K_nominal, len(rec.t)
(0.1, 0.01, 0.3, 5)
>>> float(rec.psi_meas[-1])
0.005
>>> write_recording(path, rec)  # doctest: +ELLIPSIS
Traceback (most recent call last):
    ...
hrg_symbolic.recording.record.RecordingError: ...run.csv: is the input ...run.csv (same file); refusing to overwrite it
>>> import shutil; shutil.rmtree(d)
"""
from .loader import (RECORDING_SUFFIXES, Recording, binary_format, load_campaign, load_recording,
                     recording_from_columns, write_recording)
from .record import (COLUMNS, FORMAT_VERSION, Gap, MAX_CELL, MAX_COLUMNS, MAX_LINE,
                     MAX_SAMPLE_PERIOD, METADATA, MIN_SAMPLE_PERIOD, RecordingError, SI_UNITS,
                     TEXT_METADATA, ZERO_RATE_TOLERANCE)
__all__ = ['FORMAT_VERSION', 'RecordingError', 'Recording', 'Gap', 'load_recording', 'load_campaign', 'write_recording', 'recording_from_columns', 'RECORDING_SUFFIXES', 'binary_format', 'SI_UNITS', 'COLUMNS', 'METADATA', 'MAX_LINE', 'MAX_CELL', 'MAX_COLUMNS', 'MIN_SAMPLE_PERIOD', 'MAX_SAMPLE_PERIOD', 'ZERO_RATE_TOLERANCE']
