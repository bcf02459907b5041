"""Recording types and limits: the columns, units, metadata keys, errors and gaps of the format."""
from __future__ import annotations

from typing import NamedTuple

FORMAT_VERSION = 1

# column name -> kind of quantity (units.KINDS), in the order they are written
COLUMNS = {"t": "time", "dpsi": "angle", "omega": "rate", "As": "signal", "Ac": "signal",
           "theta": "angle"}
#: the unit each kind of column has once loaded (SI; the raw channels keep theirs)
SI_UNITS = {"time": "s", "angle": "rad", "rate": "rad/s", "signal": "as recorded"}
# metadata keys with a numeric value -> kind
METADATA = {"table_rate": "rate", "sample_period": "time", "sample_rate": "frequency",
            "K_nominal": "dimensionless"}
TEXT_METADATA = ("instrument", "channel", "date")

VOLTAGE = {"v": 1.0, "mv": 1e-3, "uv": 1e-6, "µv": 1e-6, "μv": 1e-6, "kv": 1e3}
MAX_HEADER_LINES = 10000
JITTER = 0.25          # a time step must be within 0.25 T_c of a whole number of periods
PERIOD_ERROR = 1e-2    # median time step vs sample_period: error above 1 %
PERIOD_WARN = 1e-3     # ... warning above 0.1 %
MAX_LINE = 65536        # characters per line (metadata, header and data)
MAX_CELL = 100          # characters per data cell (a float needs < 30)
MAX_COLUMNS = 64        # the format has 6 columns; extra ones are ignored, within reason
MIN_SAMPLE_PERIOD = 1e-7   # s: 10 MHz, beyond any HRG output rate
MAX_SAMPLE_PERIOD = 1e3    # s: one sample per 17 min
# |recorded mean rate| a run with table_rate 0 may show (bias + Earth rate): 1e-3 rad/s
# = 206 deg/h, far above the bias of any rate-integrating HRG
ZERO_RATE_TOLERANCE = 1e-3
# the Lissajous radius A_avg |Z(2 theta)| varies by the ratio a1/a2 = (2 + gamma)/(2 - gamma)
# at most: a ratio of 100 would need |gamma| > 1.96
MAX_RADIUS_RATIO = 100.0
K_MAX = 1.0            # K < 1 for any resonator (Bryan's factor); used without K_nominal


def q(text, limit=40):
    """repr of a piece of the file, cut so that a message stays one short line."""
    text = str(text)
    if len(text) <= limit:
        return repr(text)
    return repr(text[:limit])[:-1] + f"...' ({len(text)} characters)"


class RecordingError(ValueError):
    """Bad recording: one-line message ``<file>:<line>: <problem>``."""

    def __init__(self, file, problem, line=None):
        self.file = None if file is None else str(file)
        problem = " ".join(str(problem).split())
        self.line = line
        self.problem = problem
        where = self.file or "<recording>"
        if line is not None:
            where += f":{line}"
        super().__init__(f"{where}: {problem}")


class Gap(NamedTuple):
    """Dropped samples before array index ``index`` (file line ``line``).

    ``kind`` says what the increment recorded after the gap covers:
    ``'spanning'`` -- the whole gap (dpsi[index] is ~ missing + 1 cycles'
    worth: psi_meas = cumsum(dpsi) stays right); ``'own_cycle'`` -- only its
    own cycle (the dropped increments are lost: psi_meas after the gap is off
    by an unknown angle, a segment break); ``'unknown'`` -- the noise does not
    tell (treated as a break).
    """
    index: int
    line: int
    t_before: float
    t_after: float
    missing: int
    kind: str
