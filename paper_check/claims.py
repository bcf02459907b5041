"""The registry of the article's claims and the verdicts their checks compute.

Every claim of the article (every numbered equation (1.1)-(5.14), the
unnumbered relations it relies on, the numbers of sections 3 and 6 and the
conclusions 7.1-7.7) is a ``Claim``: its id as printed ("4.20",
"sec3.cos2_bound", "7.4"), its statement in the article's own symbols, and a
check function.  The check is called with the article-side values of the claim
as keyword arguments (``Claim.article``: the coefficients and figures the
article prints), so a test can perturb them (0.25 -> 0.26) and see the verdict
change.  A check *computes* its ``Verdict`` from the package every time it runs;
nothing here stores an answer.

Verdicts:

* ``exact`` -- holds identically (or, for a printed number, to its printed digits);
* ``correct to order p`` -- agrees with the exact result through order p in the
  stated small parameter; ``first_neglected`` gives the first term it misses;
* ``wrong`` -- a ``counterexample`` and the ``correct_form``;
* ``misprint`` -- the printed form is wrong but an evident intended form holds
  (``correct_form``);
* ``not checkable`` -- a definition, assumption or measurement; ``evidence`` says why.

>>> from hrg_symbolic.paper_check.claims import Verdict
>>> v = Verdict.to_order(1, "gamma^2/2", "sympy series", parameter="gamma")
>>> v.label, v.order
('correct to order 1', 1)
>>> Verdict("maybe", "x")
Traceback (most recent call last):
    ...
ValueError: verdict kind: must be one of exact, correct to order, wrong, misprint, not checkable; got 'maybe'
"""
from __future__ import annotations

import dataclasses
import functools
import importlib
from dataclasses import dataclass, field
from typing import Callable, Mapping

__all__ = ["VERDICT_KINDS", "Verdict", "Claim", "claim", "registry", "get", "run", "verdict_of",
           "ARTICLE_EQUATIONS", "SECTION_ORDER"]

VERDICT_KINDS = ("exact", "correct to order", "wrong", "misprint", "not checkable")

#: The numbered equations of the article, as printed (section 4 ends at (4.22),
#: section 5 at (5.14); "(5.15)" is cited in section 6 but never printed).
ARTICLE_EQUATIONS = tuple(
    [f"1.{i}" for i in range(1, 4)] + [f"2.{i}" for i in range(1, 6)]
    + [f"3.{i}" for i in range(1, 6)] + [f"4.{i}" for i in range(1, 23)]
    + [f"5.{i}" for i in range(1, 15)])

#: Order of sections in the report.
SECTION_ORDER = ("abstract", "1", "2", "3", "4", "5", "6", "7")

_MODULES = ("section1", "section2", "section3", "section4", "validity", "section5", "section6",
            "evidence", "conclusions")


@dataclass(frozen=True)
class Verdict:
    """A computed verdict on one claim.

    ``evidence`` says how it was obtained (which computation, at what
    precision); ``brief`` is the one-line form for tables (default: the
    first sentence of ``evidence``); ``data`` carries the numbers behind it
    for reports and tests.  ``assumes``: the model choices the verdict depends
    on (a statement that holds under one model of the instrument and not under
    another), each said in words; the evidence says the same.
    """
    kind: str
    evidence: str
    order: int | None = None
    parameter: str | None = None
    first_neglected: str | None = None
    counterexample: str | None = None
    correct_form: str | None = None
    brief: str | None = None
    data: Mapping = field(default_factory=dict, compare=False)
    assumes: tuple = ()

    def __post_init__(self):
        if self.kind not in VERDICT_KINDS:
            raise ValueError(f"verdict kind: must be one of {', '.join(VERDICT_KINDS)}; "
                             f"got {self.kind!r}")
        if not self.evidence:
            raise ValueError("evidence: a verdict must say how it was obtained")
        if self.kind == "correct to order" and (self.order is None or not self.first_neglected):
            raise ValueError("correct to order: needs order and first_neglected")
        if self.kind == "wrong" and not (self.counterexample and self.correct_form):
            raise ValueError("wrong: needs a counterexample and the correct form")
        if self.kind == "misprint" and not self.correct_form:
            raise ValueError("misprint: needs the evident intended form")
        if isinstance(self.assumes, str) or not all(isinstance(a, str) and a for a in self.assumes):
            raise ValueError("assumes: a tuple of non-empty statements")
        object.__setattr__(self, "assumes", tuple(self.assumes))

    # -- constructors: one per verdict kind ---------------------------------
    @classmethod
    def exact(cls, evidence, brief=None, **data):
        return cls("exact", evidence, brief=brief, data=data)

    @classmethod
    def to_order(cls, order, first_neglected, evidence, parameter="γ, u1, u2",
                 brief=None, **data):
        return cls("correct to order", evidence, order=int(order), parameter=parameter,
                   first_neglected=first_neglected, brief=brief, data=data)

    @classmethod
    def wrong(cls, counterexample, correct_form, evidence, brief=None, **data):
        return cls("wrong", evidence, counterexample=counterexample,
                   correct_form=correct_form, brief=brief, data=data)

    @classmethod
    def misprint(cls, correct_form, evidence, brief=None, **data):
        return cls("misprint", evidence, correct_form=correct_form, brief=brief, data=data)

    @classmethod
    def not_checkable(cls, why, evidence=None, brief=None, **data):
        text = why if evidence is None else f"{why}. {evidence}"
        return cls("not checkable", text, brief=brief or why, data=data)

    # -- views --------------------------------------------------------------
    @property
    def label(self) -> str:
        """'correct to order 1' etc.; the other kinds as they are."""
        if self.kind == "correct to order":
            return f"correct to order {self.order}"
        return self.kind

    @property
    def display(self) -> str:
        """The label with the small parameter when it is not γ, u1, u2: 'correct to order 1 (T_c)'."""
        if self.kind != "correct to order" or not self.parameter:
            return self.label
        short = self.parameter.split(" (")[0]
        return self.label if short == "γ, u1, u2" else f"{self.label} ({short})"

    @property
    def one_line(self) -> str:
        """One line for tables: ``brief`` or the first sentence of the evidence."""
        if self.brief:
            return self.brief
        text = self.evidence.strip().replace("\n", " ")
        cut = text.find(". ")
        return text if cut < 0 else text[:cut]

    def as_dict(self) -> dict:
        out = {"verdict": self.label, "kind": self.kind, "evidence": self.evidence}
        for name in ("order", "parameter", "first_neglected", "counterexample", "correct_form"):
            value = getattr(self, name)
            if value is not None:
                out[name] = value
        if self.assumes:
            out["assumes"] = list(self.assumes)
        return out

    def assuming(self, *statements) -> "Verdict":
        """The same verdict, depending on the model choices ``statements`` (``assumes``)."""
        return dataclasses.replace(self, assumes=self.assumes + tuple(statements))


@dataclass(frozen=True)
class Claim:
    """One claim of the article.

    ``article`` holds the article-side values (printed coefficients, printed
    numbers); ``run(**override)`` calls ``check(**article, **override)``.
    ``kind`` is one of equation, relation, definition, assumption, number,
    conclusion, notation.
    """
    id: str
    section: str
    statement: str
    check: Callable[..., Verdict]
    article: Mapping = field(default_factory=dict)
    kind: str = "equation"
    title: str = ""

    def run(self, **override) -> Verdict:
        unknown = set(override) - set(self.article)
        if unknown:
            raise ValueError(f"claim {self.id}: unknown article values {sorted(unknown)}")
        verdict = self.check(**{**self.article, **override})
        if not isinstance(verdict, Verdict):
            raise TypeError(f"claim {self.id}: check returned {type(verdict).__name__}, not Verdict")
        return verdict


_REGISTRY: dict[str, Claim] = {}


def claim(id: str, section: str, statement: str, kind: str = "equation", title: str = "",
          **article):
    """Decorator registering ``check`` as the check of claim ``id``.

    Keyword arguments beyond the named ones are the claim's article-side
    values, passed to the check.
    """
    def register(check):
        if id in _REGISTRY and _REGISTRY[id].check.__qualname__ != check.__qualname__:
            raise ValueError(f"claim {id}: registered twice")
        _REGISTRY[id] = Claim(id=id, section=section, statement=statement, check=check,
                              article=dict(article), kind=kind, title=title)
        return check
    return register


def _load():
    for name in _MODULES:
        importlib.import_module(f".{name}", __package__)


def registry() -> list[Claim]:
    """All claims, in the article's order (section, then order of registration)."""
    _load()
    order = {s: i for i, s in enumerate(SECTION_ORDER)}
    items = list(_REGISTRY.values())
    return sorted(items, key=lambda c: (order.get(c.section, len(order)),))


def get(claim_id: str) -> Claim:
    """The claim with this id (ValueError naming close ids if there is none)."""
    _load()
    try:
        return _REGISTRY[claim_id]
    except KeyError:
        close = [c for c in _REGISTRY if c.startswith(claim_id.split(".")[0])][:8]
        raise ValueError(f"claim: no claim {claim_id!r}"
                         + (f" (ids starting alike: {', '.join(close)})" if close else "")) from None


@functools.lru_cache(maxsize=None)
def verdict_of(claim_id: str) -> Verdict:
    """The verdict of a claim with the article's own values (computed once per process;
    checks that build on other claims use it)."""
    return get(claim_id).run()


def run(ids=None) -> list[tuple[Claim, Verdict]]:
    """Run the checks of the claims ``ids`` (all when None) on the article's own values,
    in article order."""
    claims = registry() if ids is None else [get(i) for i in ids]
    return [(c, verdict_of(c.id)) for c in claims]
