"""The article's claims, their checks and the audit report (``hrg audit``).

``paper_check.claims`` holds the registry (importing it is cheap); the checks live in
``section1`` … ``section6`` and ``conclusions`` and are loaded on first use;
``report`` formats the verdicts; ``figures`` draws the report's figures.

>>> from hrg_symbolic.paper_check import get
>>> get("sec6.ref_5_15").run().kind
'misprint'
"""
from .claims import Claim, Verdict, get, registry, run, verdict_of

__all__ = ["Claim", "Verdict", "get", "registry", "run", "verdict_of"]
