"""Run data of the fit: runs as the likelihood sees them (``RunData``), made from recordings."""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from ..recording.loader import Recording
from ..ripple import K_from_ripple
from ..stats import noise_sigma


@dataclass
class RunData:
    """One constant-rate run, reduced to what the fit needs (SI units)."""
    name: str
    t: np.ndarray            # s, sample times (t = 0 is the reference instant)
    theta_obs: np.ndarray    # rad, wave angle as recorded (see ``fit.model``)
    table_rate: float        # rad/s, commanded Omega_p
    K_nominal: float
    absolute: bool = False   # theta_obs is the absolute tracker angle (raw channels)
    As: np.ndarray | None = None
    Ac: np.ndarray | None = None
    extra: dict = field(default_factory=dict)
    _uniform: tuple | None = field(default=None, init=False, repr=False, compare=False)

    @property
    def n(self) -> int:
        return len(self.t)

    def uniform_step(self):
        """(T, deviation): the step of t_0 + i T through the first and last sample and
        the largest |t_i - t_0 - i T| [s] (computed once; T is None below 2 samples)."""
        if self._uniform is None:
            n = self.n
            if n < 2:
                self._uniform = (None, math.inf)
            else:
                t0 = float(self.t[0])
                T = (float(self.t[-1]) - t0) / (n - 1)
                block = 8192                   # pieces in cache
                ramp = np.arange(block) * T
                dev = 0.0
                for a in range(0, n, block):
                    d = self.t[a:a + block] - (t0 + a * T)
                    d -= ramp[:len(d)]
                    dev = max(dev, float(np.max(np.abs(d, out=d))))
                self._uniform = (T, dev)
        return self._uniform

    def every(self, step: int, channels: bool = True, contiguous: bool = True) -> "RunData":
        """This run on every ``step``-th sample: the one decimator of the fit and the diagnosis.

        ``channels=False`` drops the raw channels; ``contiguous`` copies the strided samples
        into contiguous arrays (a pass over strided views is ~2x slower), else they stay views.

        >>> import numpy as np
        >>> run = RunData("r", np.arange(1, 7) * 0.01, np.zeros(6), 0.1, 0.3, As=np.ones(6))
        >>> half = run.every(2)
        >>> half.t.tolist(), half.As.flags.c_contiguous, run.every(3, channels=False).As
        ([0.01, 0.03, 0.05], True, None)
        """
        def pick(a):
            if a is None:
                return None
            return np.ascontiguousarray(a[::step]) if contiguous else a[::step]
        return replace(self, t=pick(self.t), theta_obs=pick(self.theta_obs),
                       As=pick(self.As) if channels else None, Ac=pick(self.Ac) if channels else None)

    @property
    def sample_period(self) -> float:
        """T_c [s]: the median time step (one sample has none: ValueError)."""
        if self.n < 2:
            raise ValueError(f"{self.name}: one sample has no sample period")
        return float(np.median(np.diff(self.t)))

    @property
    def rho(self) -> np.ndarray:
        """Radius of the Lissajous figure, sqrt(As^2 + Ac^2) (raw channels only)."""
        return np.hypot(self.As, self.Ac)

    @property
    def direction(self) -> float:
        return float(np.sign(self.table_rate)) or 1.0


# --- data ---------------------------------------------------------------------

def runs_from_recordings(recordings, use_channels=True):
    """Turn loaded recordings into RunData.

    The angle fitted is theta_obs = -K_nominal psi_meas (the instrument's (2.1)
    undone).  When the recording also holds the absolute wave angle - a ``theta``
    column, or the raw channels As, Ac - the angle is absolute (with raw channels
    the psi_meas-based angle is aligned to unwrap(atan2(As, Ac))/2 segment by
    segment, so the instrument's own tracker output is kept).  ``use_channels=False``
    ignores both, as if only dpsi/omega had been recorded.  A recording without K_nominal
    (and without a theta column) uses the divisor K_s found from the ripple frequency
    (``ripple.K_from_ripple``, the article's section-6 method).
    """
    runs = []
    divisor = None
    for rec in recordings:
        t = np.asarray(rec.t, dtype=float)
        segments = list(getattr(rec, "segments", None) or [slice(0, len(t))])
        As = getattr(rec, "As", None) if use_channels else None
        Ac = getattr(rec, "Ac", None) if use_channels else None
        theta_col = getattr(rec, "theta", None) if use_channels else None
        K_nom = rec.K_nominal
        if theta_col is not None:
            theta_obs, absolute = np.asarray(theta_col, dtype=float), True
            segments = [slice(0, len(t))]      # an absolute angle has no breaks
        else:
            if K_nom is None:
                if divisor is None:
                    try:
                        divisor = K_from_ripple(recordings).divisor
                    except ValueError as exc:
                        raise ValueError(f"{rec.path}: K_nominal is missing and the ripple does not "
                                         f"give it ({exc})") from None
                K_nom = divisor
            if isinstance(rec, Recording):          # psi_meas is a new array: scaled in place
                theta_obs = rec.psi_meas
                theta_obs *= -K_nom
            else:
                theta_obs = -K_nom * np.asarray(rec.psi_meas, dtype=float)
            absolute = As is not None and Ac is not None
            if absolute:
                theta_abs = np.unwrap(np.arctan2(As, Ac)) / 2
                theta_obs = theta_obs.copy()
                for seg in segments:   # the absolute angle mod pi, the readout's period
                    theta_obs[seg] += np.median(theta_abs[seg] - theta_obs[seg])
        extra = {}
        if As is not None and Ac is not None:
            # weight of the radius rows: the ratio of the two white-noise levels
            extra["radius_weight"] = (noise_sigma([theta_obs])
                                      / max(noise_sigma([np.hypot(As, Ac)]), 1e-300))
            extra["theta_sigma"] = noise_sigma([theta_obs])
        name = str(getattr(rec, "name", rec.path))
        for k, seg in enumerate(segments):
            # a dropped-sample gap that breaks psi_meas = sum(dpsi) starts a new
            # segment with its own unknown offset (same table rate, same clock)
            runs.append(RunData(
                name=name if len(segments) == 1 else f"{name}[segment {k + 1}]",
                t=t[seg], theta_obs=theta_obs[seg], table_rate=float(rec.table_rate),
                K_nominal=float(K_nom) if K_nom is not None else float("nan"),
                absolute=absolute,
                As=None if As is None else np.asarray(As)[seg],
                Ac=None if Ac is None else np.asarray(Ac)[seg], extra=dict(extra)))
    return runs
