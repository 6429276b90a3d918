"""Proof obligations and certificates as values.

An :class:`Obligation` states one claim (about the paper's system, or one the paper missed), under which
assumptions and for which parameter range, and how it is decided. ``check()`` returns a :class:`Certificate`:
the verdict, the evidence, a witness when refuted, the tool versions and the time taken. Certificates are
JSON-serialisable (:meth:`Certificate.to_dict`) and carry the verdict that *should* hold (``expected``), so a
report or a CI job can tell a known refutation (literal eq. 6) from a regression.
"""

from __future__ import annotations

import enum
import platform
import time
from dataclasses import dataclass, field
from fractions import Fraction
from typing import Any, Callable, Mapping

__all__ = ["Verdict", "Certificate", "Obligation", "tool_versions", "jsonable", "lemma_obligation"]


class Verdict(str, enum.Enum):
    """Outcome of an obligation."""

    PROVED = "PROVED"  # decided exactly (rational arithmetic / exact polynomial identities)
    REFUTED = "REFUTED"  # an exact counterexample (or an exactly computed unstable eigenvalue) is given
    NUMERICALLY_SUPPORTED = "NUMERICALLY_SUPPORTED"  # floating-point evidence only: not a proof
    OPEN = "OPEN"  # not decided for these parameters (outside a certified range, or the tool failed)


def tool_versions(*, drake: bool = False) -> dict[str, str]:
    """Versions of the tools an obligation used (casadi, sympy, python; drake if ``drake``)."""
    out = {"python": platform.python_version()}
    try:
        import casadi

        out["casadi"] = casadi.__version__
    except ImportError:  # pragma: no cover - casadi is a hard dependency
        out["casadi"] = "absent"
    try:
        import sympy

        out["sympy"] = sympy.__version__
    except ImportError:  # pragma: no cover
        out["sympy"] = "absent"
    if drake:
        try:
            from importlib.metadata import version

            out["drake"] = version("drake")
        except Exception:  # noqa: BLE001 - metadata missing is not an error here
            out["drake"] = "absent"
    return out


def jsonable(obj: Any) -> Any:
    """Convert evidence (sympy objects, Fractions, numpy numbers, tuples) into plain JSON types."""
    if obj is None or isinstance(obj, (bool, int, float, str)):
        return obj
    if isinstance(obj, Fraction):
        return str(obj)
    if isinstance(obj, enum.Enum):
        return obj.value
    if isinstance(obj, Mapping):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple, set)):
        return [jsonable(v) for v in obj]
    try:
        import numpy as np

        if isinstance(obj, np.generic):
            return obj.item()
        if isinstance(obj, np.ndarray):
            return jsonable(obj.tolist())
    except ImportError:  # pragma: no cover
        pass
    return str(obj)  # sympy expressions and anything else: their exact printed form


@dataclass(frozen=True)
class Certificate:
    """The result of checking one :class:`Obligation`.

    Attributes
    ----------
    obligation_id : str
    verdict : Verdict
    method : str
        How it was decided (e.g. ``"exact: CasADi tape -> sympy, rational identity"``).
    evidence : str or dict
        What was computed: identities checked, bounds, Gram pivots, eigenvalues.
    witness : dict or None
        For ``REFUTED``: the point (exact where possible) at which the claim fails.
    assumptions : tuple of str
    tool_versions : dict
    wall_time_s : float
    expected : Verdict or None
        The verdict that should hold (``None``: no expectation, e.g. a user model's weight check).
    """

    obligation_id: str
    verdict: Verdict
    method: str
    evidence: Any
    witness: Any = None
    assumptions: tuple[str, ...] = ()
    tool_versions: dict = field(default_factory=dict)
    wall_time_s: float = 0.0
    expected: Verdict | None = None
    statement: str = ""

    @property
    def ok(self) -> bool:
        """True when there is no expectation or the verdict is the expected one."""
        return self.expected is None or self.verdict == self.expected

    def to_dict(self) -> dict:
        """The certificate as a JSON-ready dict (verdict as its value string)."""
        return {
            "obligation_id": self.obligation_id,
            "statement": self.statement,
            "verdict": self.verdict.value,
            "expected": None if self.expected is None else self.expected.value,
            "ok": self.ok,
            "method": self.method,
            "evidence": jsonable(self.evidence),
            "witness": jsonable(self.witness),
            "assumptions": list(self.assumptions),
            "tool_versions": dict(self.tool_versions),
            "wall_time_s": float(self.wall_time_s),
        }


@dataclass(frozen=True)
class Obligation:
    """One claim to decide.

    ``check()`` returns a :class:`Certificate`. Build obligations with :meth:`Obligation.make`, which wraps a
    *decider* (a callable returning ``(verdict, evidence, witness)``) with timing, versions and error handling:
    an exception inside the decider gives ``OPEN`` with the error as evidence (a tool failure is never a proof,
    nor a refutation).
    """

    id: str
    statement: str
    assumptions: tuple[str, ...]
    parameter_range: str
    method: str
    check: Callable[[], Certificate]
    expected: Verdict | None = Verdict.PROVED

    @classmethod
    def make(
        cls,
        *,
        id: str,
        statement: str,
        assumptions: tuple[str, ...] | list[str],
        parameter_range: str,
        method: str,
        decide: Callable[[], tuple],
        expected: Verdict | None = Verdict.PROVED,
        uses_drake: bool = False,
    ) -> "Obligation":
        """An obligation whose check runs ``decide`` and wraps its ``(verdict, evidence, witness)`` in a
        :class:`Certificate`; an exception in ``decide`` gives OPEN with the error, never PROVED.

        Parameters
        ----------
        id : str
            The obligation's identifier.
        statement : str
            The claim, in words.
        assumptions : sequence of str
            What the claim assumes.
        parameter_range : str
            The parameters it covers (copied into the evidence).
        method : str
            How it is decided.
        decide : callable
            ``() -> (Verdict, evidence dict, witness)``.
        expected : Verdict or None, optional
            The verdict the claim should get (REFUTED for a claim known to be false).
        uses_drake : bool, optional
            Whether deciding it needs Drake.

        Returns
        -------
        Obligation
        """
        assumptions = tuple(assumptions)

        def check() -> Certificate:
            t0 = time.perf_counter()
            try:
                verdict, evidence, witness = decide()
            except Exception as exc:  # noqa: BLE001 - reported as OPEN, with the reason
                verdict, evidence, witness = Verdict.OPEN, {"error": f"{type(exc).__name__}: {exc}"}, None
            if isinstance(evidence, dict):
                evidence = {"parameter_range": parameter_range, **evidence}
            return Certificate(
                obligation_id=id,
                verdict=Verdict(verdict),
                method=method,
                evidence=evidence,
                witness=witness,
                assumptions=assumptions,
                tool_versions=tool_versions(drake=uses_drake),
                wall_time_s=time.perf_counter() - t0,
                expected=expected,
                statement=statement,
            )

        return cls(
            id=id, statement=statement, assumptions=assumptions, parameter_range=parameter_range,
            method=method, check=check, expected=expected,
        )


def lemma_obligation(*, id: str, statement: str, assumptions, parameter_range: str, method: str,
                     holds: Callable[[], tuple]) -> Obligation:
    """An obligation decided by an exact check ``holds() -> (ok, evidence)``: PROVED when it holds, REFUTED with the
    evidence as witness when it does not (expected PROVED)."""
    def decide():
        ok, ev = holds()
        return (Verdict.PROVED if ok else Verdict.REFUTED), ev, (None if ok else ev)

    return Obligation.make(id=id, statement=statement, assumptions=assumptions, parameter_range=parameter_range,
                           method=method, decide=decide)
