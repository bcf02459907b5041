"""hrg-symbolic: exact readout error of rate-integrating hemispherical resonator gyros.

A small public API, one module per concept of the article (A. A. Zakharov,
"Expression of the methodical measurement error of a wave solid-state
gyroscope with differentiation"):

* ``readout``        - channels (4.1)-(4.2) with skew, normalised quantities (4.5)-(4.13),
  the channel phasor used by every fit, and the article's switching margin Π;
* ``tracker``        - the range-switching arctangent of section 3;
* ``exact_error``    - the all-order closed form and the brute-force mpmath error;
* ``series``         - exact harmonic tables to any order (and the inverse series);
* ``differentiation``- section 5: what the instrument's digital differentiation does;
* ``verification``   - the closed form and the tables against the brute-force tracker;
* ``recording``, ``simulator`` - recordings and the instrument simulator;
* ``effects`` - the physics the article leaves out, one plug-in module per effect;
* ``gyro_noise``, ``allan`` - gyro noise (IEEE 952): simulated, and estimated by Allan variance;
* ``whitening``, ``discover`` - the likelihood under that noise; terms outside the registry;
* ``fit``, ``diagnose`` - the article's model fitted to recordings, and the mismatch finder;
* ``stats`` - noise level, significance, information criteria, BLAS thread limit;
* ``derivations``, ``paper_check`` - the article's route done exactly, and the audit
  claim by claim (folders at the repository's top level, installed here);
* ``compensation``, ``harmonic_ripple`` - the numeric compensation, and the ripple in harmonics of θ.
* ``bench``, ``cli`` - packages: the blind benchmark of the finder (one module per
  concept, public names re-exported), and the command line ``hrg`` (one thin module per subcommand).

Heavy modules (sympy, scipy) load on first use, so ``import hrg_symbolic`` is cheap.
"""
import os as _os
from importlib import import_module

# The repository keeps derivations/ and paper_check/ as top-level folders; an install
# puts them here as hrg_symbolic.derivations and hrg_symbolic.paper_check
# (pyproject.toml, package-dir).  Run from a source checkout (PYTHONPATH=repo, or
# pytest from the repo root) this package dir has no such subpackages: then, and
# only then, the repository root is searched for them as well.
_ROOT = _os.path.dirname(_os.path.dirname(_os.path.abspath(__file__)))
if any(_os.path.isfile(_os.path.join(_ROOT, sub, "__init__.py"))
       and not _os.path.isdir(_os.path.join(__path__[0], sub))
       for sub in ("derivations", "paper_check")):
    __path__.append(_ROOT)

from .readout import (ReadoutParams, OutsideDomainError, channels, delta_theta,
                      theta_meas, theta_from_meas)

__version__ = "0.1.0"

_LAZY = {
    "switching_tracker": "tracker", "switching_tracker_scalar": "tracker",
    "max_safe_step": "tracker", "RangeLossError": "tracker",
    "HarmonicSeries": "exact_error", "closed_form_harmonics": "exact_error",
    "numeric_harmonics": "exact_error", "brute_force_delta_theta": "exact_error",
    "harmonic_table": "series", "inverse_table": "series", "HarmonicTable": "series",
    "simulate_constant_rate": "differentiation", "difference_response": "differentiation",
    "Recording": "recording", "RecordingError": "recording", "load_recording": "recording",
    "load_campaign": "recording", "write_recording": "recording",
    "InstrumentParams": "simulator", "RunSpec": "simulator", "simulate_run": "simulator",
    "simulate_campaign": "simulator",
    "NoiseModel": "gyro_noise", "parse_noise_spec": "gyro_noise",
    "estimate_noise_model": "allan", "plot_allan": "allan",
    "EFFECTS": "effects", "make_effect": ("effects", "make"),
    "FitResult": "fit", "fit_campaign": "fit", "fit_runs": "fit",
    # not "diagnose": that name is the submodule hrg_symbolic.diagnose
    "Diagnosis": "diagnose", "diagnose_recordings": ("diagnose", "diagnose"),
    "Compensation": "compensation", "load_compensation": "compensation",
    "measure_ripple": "harmonic_ripple",
}

__all__ = ["ReadoutParams", "OutsideDomainError", "channels", "delta_theta",
           "theta_meas", "theta_from_meas", *_LAZY]


def __getattr__(name):
    target = _LAZY.get(name)
    if target is None:
        raise AttributeError(f"module 'hrg_symbolic' has no attribute {name!r}")
    module, attr = target if isinstance(target, tuple) else (target, name)
    value = getattr(import_module(f".{module}", __name__), attr)
    globals()[name] = value
    return value
