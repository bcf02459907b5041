"""Parameter layout of a campaign fit: which column of the vector is which parameter of which run."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

BASE_READOUT = ("gamma", "u1", "u2")


# --- extra design columns -------------------------------------------------------

@dataclass(frozen=True)
class Design:
    """Extra linear terms of the angle, fitted jointly with the model.

    ``names``: one parameter name per column (shared by all runs); ``blocks``:
    per run an (n_j, len(names)) array of the columns, evaluated once (a data-
    driven term of ``discover`` is linear in its coefficients, so the angle
    gets ``blocks[j] @ c``).  Columns that are zero in a run leave that run alone.
    """
    names: tuple
    blocks: tuple
    start: tuple | None = None    # initial coefficients (e.g. their GLS estimate), else 0

    def __post_init__(self):
        for b in self.blocks:
            if np.ndim(b) != 2 or np.shape(b)[1] != len(self.names):
                raise ValueError("Design: each block needs one column per name")


# --- parameter layout -----------------------------------------------------------

@dataclass
class Layout:
    effects: tuple
    runs: list
    shared: list = field(default_factory=list)
    readout: list = field(default_factory=list)
    noise: object = None          # whitening.AngleNoise, or None for white angle noise
    design: Design | None = None  # extra linear columns of the angle (``Design``)

    def __post_init__(self):
        self.filters = [None] * len(self.runs)
        if self.noise is not None:
            for j, run in enumerate(self.runs):
                T = run.sample_period if run.n > 1 else 1.0
                self.filters[j] = self.noise.filter(T, float(run.t[-1] - run.t[0]) + T)
        self.readout = list(BASE_READOUT)
        self.motion, self.tracker = [], []
        for eff in self.effects:
            self.readout += [p for p in eff.readout if p not in self.readout]
            self.motion += list(eff.motion)
            self.tracker += list(eff.tracker)
        # with raw channels in every run, the Lissajous radius is fitted too (amplitude A_ch)
        self.radius = all(r.As is not None and r.Ac is not None for r in self.runs)
        self.shared = self.readout + self.motion + self.tracker + (["A_ch"] if self.radius else [])
        self.design_names = list(self.design.names) if self.design is not None else []
        self.shared += self.design_names
        self.per_run = []
        for run in self.runs:
            names = ["theta0", "rate"] + ([] if run.absolute else ["offset"])
            self.per_run.append(names)
        self.offsets = []
        pos = len(self.shared)
        for names in self.per_run:
            self.offsets.append(pos)
            pos += len(names)
        self.size = pos

    def names(self):
        out = list(self.shared)
        for j, names in enumerate(self.per_run):
            out += [f"{n}[{j}]" for n in names]
        return out

    def run_indices(self, j):
        return list(range(len(self.shared))) + list(
            range(self.offsets[j], self.offsets[j] + len(self.per_run[j])))


def decimated(layout, step):
    """The layout's runs (and design) on every ``step``-th sample (contiguous copies:
    a pass over strided views is ~2x slower)."""
    runs = [r.every(step) for r in layout.runs]
    design = layout.design
    if design is not None:
        design = Design(design.names, tuple(None if b is None else np.ascontiguousarray(b[::step])
                                            for b in design.blocks), design.start)
    return Layout(effects=layout.effects, runs=runs, noise=layout.noise, design=design)


def thinned(layout, max_points):
    """The layout's runs on at most about ``max_points`` samples each, white, without
    the raw channels (contiguous copies: a pass over strided views is ~2x slower)."""
    runs = [run.every(max(1, run.n // max_points), channels=False) for run in layout.runs]
    return Layout(effects=layout.effects, runs=runs)
