"""Checks of a loaded recording: time base, gaps, plausibility of the angle, rate and channels."""
from __future__ import annotations

import math

import numpy as np

from ..tracker import max_safe_step
from .record import (
    JITTER,
    K_MAX,
    MAX_RADIUS_RATIO,
    PERIOD_ERROR,
    PERIOD_WARN,
    ZERO_RATE_TOLERANCE,
    RecordingError,
)


def check_time(path, head, t, period, max_missing_fraction):
    """Validate time stamps; return (gap steps, index array of gaps, warnings)."""
    first = head.header_line + 1
    if len(t) < 2:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64), []
    dt = np.diff(t)
    lo, hi = float(dt.min()), float(dt.max())
    if 0 < lo and hi <= 1.2 * lo and max(abs(lo / period - 1), abs(hi / period - 1)) <= PERIOD_WARN:
        # Every step within 20 % of every other and of the metadata's period: whatever
        # the median, no step is irregular or a gap and the period is right (the checks
        # below would find nothing; three passes over the steps instead of a dozen)
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.intp), []
    nonpos = dt <= 0
    if nonpos.any():
        i = int(np.argmax(nonpos)) + 1
        if dt[i - 1] == 0:
            raise RecordingError(path, f"duplicated time stamp t = {t[i]:.9g} s (also on {head.row_word} "
                                       f"{first + i - 1})", first + i)
        raise RecordingError(path, f"time goes backwards: t = {t[i]:.9g} s after "
                                   f"{t[i - 1]:.9g} s (time stamps must increase)", first + i)
    warnings = []
    median = float(np.median(dt))
    rel = median / period - 1
    where = head.meta_lines.get("sample_period", head.meta_lines.get("sample_rate"))
    if abs(rel) > PERIOD_ERROR:
        raise RecordingError(path, f"sample period {period:.9g} s contradicts the time column "
                                   f"(median step {median:.9g} s, {1 / median:.6g} Hz)", where)
    if abs(rel) > PERIOD_WARN:
        warnings.append(f"the time column runs at {1 / median:.7g} Hz, the metadata say "
                        f"{1 / period:.7g} Hz ({100 * rel:+.2f} %); t is used as given")
    with np.errstate(over="ignore", invalid="ignore"):   # a step beyond 1e308 periods: off
        steps = dt / median
        k = np.rint(steps)
        np.subtract(steps, k, out=dt)      # dt is not needed below: its memory is reused
        off = np.abs(dt, out=dt) > JITTER
    off |= k < 1
    off |= ~np.isfinite(k)
    if off.any():
        i = int(np.argmax(off)) + 1
        raise RecordingError(path, f"irregular time step {t[i] - t[i - 1]:.9g} s = "
                                   f"{steps[i - 1]:.3f} sample periods (t = {t[i - 1]:.9g} s -> "
                                   f"{t[i]:.9g} s)", first + i)
    gap_idx = np.flatnonzero(k >= 2) + 1
    missing = k[gap_idx - 1] - 1           # float: a gap of 1e30 periods must not wrap in int64
    total = float(missing.sum())
    if total > max_missing_fraction * (len(t) + total):
        i = int(gap_idx[0])
        raise RecordingError(path, f"too many dropped samples: {total:.6g} missing in "
                                   f"{len(gap_idx)} gaps, more than "
                                   f"{100 * max_missing_fraction:g} % of the run (first gap "
                                   f"before t = {t[i]:.9g} s)", first + i)
    return missing.astype(np.int64), gap_idx, warnings


def classify_gap(dpsi, i, k):
    """Does dpsi[i] (after k - 1 dropped samples) span the gap or cover its own cycle?"""
    lo, hi = max(0, i - 20), min(len(dpsi), i + 21)
    around = np.concatenate((dpsi[lo:i], dpsi[i + 1:hi]))
    if len(around) < 4:
        return "unknown"
    one = float(np.median(around))
    spread = 1.4826 * float(np.median(np.abs(around - one)))
    sep = abs(one) * (k - 1)                       # distance between the two hypotheses
    if sep == 0 or spread > 0.1 * sep:
        return "unknown"
    x = float(dpsi[i])
    if abs(x - k * one) < 0.25 * sep:
        return "spanning"
    if abs(x - one) < 0.25 * sep:
        return "own_cycle"
    return "unknown"


GAP_TEXT = {
    "spanning": "the next dpsi spans the gap (psi_meas stays continuous)",
    "own_cycle": "the next dpsi covers its own cycle only: the dropped increments are lost "
                 "(psi_meas has a segment break)",
    "unknown": "the noise does not tell whether the next dpsi spans the gap (treated as a "
               "segment break)",
}


def meta_text(path, key, value):
    """A metadata value as the text after ``key:`` in a CSV file (numbers: SI, exact)."""
    if isinstance(value, np.ndarray) and value.size == 1:
        value = value.reshape(()).item()
    if isinstance(value, (bytes, np.bytes_)):
        try:
            value = bytes(value).decode("utf-8")
        except UnicodeDecodeError:
            raise RecordingError(path, f"metadata {key!r}: not UTF-8 text") from None
    if isinstance(value, (bool, np.bool_)):
        return str(bool(value))
    if isinstance(value, (int, float, np.integer, np.floating)):
        return repr(float(value))
    if not isinstance(value, str):
        raise RecordingError(path, f"metadata {key!r}: a number or text, got "
                                   f"{type(value).__name__}")
    if "\n" in value or "\r" in value:
        raise RecordingError(path, f"metadata {key!r}: must be one line")
    return value.strip()


def check_plausible(path, head, meta, period, dpsi, cols, gap_idx):
    """Refuse what the section-3 tracker cannot have output (module docstring)."""
    K = meta.get("K_nominal", K_MAX)
    K_text = f"K_nominal = {K:.6g}" if "K_nominal" in meta else "K <= 1 (no K_nominal)"
    bound = max_safe_step(0.0)          # pi/4, the widest bound of any Pi >= 0
    rate = meta["table_rate"]
    step = 2 * K * abs(rate) * period
    if step >= bound:
        raise RecordingError(path, f"table_rate {rate:.6g} rad/s: the Lissajous angle 2 theta "
                                   f"would turn 2 K |Omega_p| T_c = {step:.4g} rad per sample "
                                   f"({K_text}, T_c = {period:.6g} s), beyond the tracker bound "
                                   f"arctg(1/(1+Pi)) <= pi/4 = {bound:.4f} rad: no tracker can "
                                   "have recorded this run", head.meta_lines.get("table_rate"))
    first = head.header_line + 1
    if not len(gap_idx) and len(dpsi) and \
            2 * K * max(float(dpsi.max()), -float(dpsi.min())) < bound:
        steps = np.zeros(0)     # the largest step is within the bound: so is every one
    else:
        with np.errstate(over="ignore"):    # an overflow is inf: beyond the bound, refused
            steps = 2 * K * np.abs(dpsi)
    if len(gap_idx):
        steps = steps.copy()
        steps[gap_idx] = 0.0        # the increment after a gap may span several cycles
    if len(steps) and float(steps.max()) >= bound:
        row = int(np.argmax(steps))
        raise RecordingError(path, f"column dpsi: {dpsi[row]:.6g} rad in one cycle means a step "
                                   f"of 2 theta_meas of {steps[row]:.4g} rad ({K_text}), beyond "
                                   f"the tracker bound arctg(1/(1+Pi)) <= pi/4 = {bound:.4f} rad",
                             first + row)
    theta = cols.get("theta")
    if theta is not None and len(theta) > 1:
        d = 2 * np.abs(np.diff(theta))
        if len(gap_idx):
            d[gap_idx - 1] = 0.0
        if float(d.max()) >= bound:
            row = int(np.argmax(d)) + 1
            raise RecordingError(path, f"column theta: steps by {d[row - 1] / 2:.4g} rad in one "
                                       f"cycle, beyond the tracker bound (2 theta: "
                                       f"{bound:.4f} rad)", first + row)
    # at a non-zero table rate the wave angle turns: channels or theta that stand still
    # contradict the increments (and leave the Lissajous figure a point)
    moving = rate != 0 and len(dpsi) > 2
    if moving and "As" in cols and np.ptp(cols["As"]) == 0 and np.ptp(cols["Ac"]) == 0:
        raise RecordingError(path, f"columns As, Ac are constant ({float(cols['As'][0]):.6g}, "
                                   f"{float(cols['Ac'][0]):.6g}) at table_rate {rate:.6g} rad/s: "
                                   "the raw channels carry no wave angle", first)
    if moving and theta is not None and np.ptp(theta) == 0:
        raise RecordingError(path, f"column theta is constant ({float(theta[0]):.6g} rad) at "
                             f"table_rate {rate:.6g} rad/s: it carries no wave angle", first)
    if "As" in cols and len(cols["As"]) > 2:
        with np.errstate(over="ignore"):
            radius = np.hypot(cols["As"], cols["Ac"])
        typical = float(np.median(radius))
        worst = int(np.argmax(radius))
        if not radius[worst] <= MAX_RADIUS_RATIO * typical:
            raise RecordingError(path, f"columns As, Ac: a sample of radius {radius[worst]:.4g}, "
                                       f"more than {MAX_RADIUS_RATIO:g} times the median Lissajous "
                                       f"radius {typical:.4g} (a spike, or a unit mistake)",
                                 first + worst)
    if "As" in cols:
        zero = (cols["As"] == 0) & (cols["Ac"] == 0)
        if zero.any():
            raise RecordingError(path, "As = Ac = 0: no signal (the origin is on the Lissajous "
                                       "curve)", first + int(np.argmax(zero)))


def check_omega(omega, dpsi, period, warnings):
    scale = math.sqrt(float(dpsi @ dpsi) / len(dpsi)) or 1.0
    diff = 0.0
    for a in range(0, len(dpsi), 65536):      # pieces in cache, no run-sized temporary
        d = omega[a:a + 65536] * period
        d -= dpsi[a:a + 65536]
        diff = max(diff, float(d.max()), -float(d.min()))
    if diff > 1e-6 * scale:
        warnings.append(f"omega is not dpsi/T_c (max |omega T_c - dpsi| = {diff:.3g} rad, "
                        f"{diff / scale:.2g} of the rms increment); dpsi is used")


def check_mean_rate(table_rate, dpsi, t, period, gaps, warnings):
    span = float(t[-1] - t[0] + period)
    mean = float(np.sum(dpsi)) / span
    if gaps and any(g.kind != "spanning" for g in gaps):
        mean = float(np.mean(dpsi)) / period
    if table_rate == 0:
        if abs(mean) > ZERO_RATE_TOLERANCE:
            warnings.append(f"table_rate is 0 but the recorded mean rate is {mean:.6g} rad/s "
                            f"({math.degrees(mean):.4g} deg/s), more than a bias can be "
                            f"({ZERO_RATE_TOLERANCE:g} rad/s)")
        return
    ratio = mean / table_rate
    if ratio < 0:
        warnings.append(f"the recorded mean rate {mean:.6g} rad/s has the opposite sign of "
                        f"table_rate {table_rate:.6g} rad/s")
    elif abs(ratio - 1) > 0.1:
        warnings.append(f"the recorded mean rate {mean:.6g} rad/s differs from table_rate "
                        f"{table_rate:.6g} rad/s by {100 * (ratio - 1):+.1f} % (units?)")
