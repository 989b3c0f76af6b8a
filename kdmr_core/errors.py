"""Domain errors of the numerical core.

Every error a user can cause derives from :class:`KdmrError`; the ones caused by a bad
parameter are :class:`ParameterError`, which names the offending field and the rule it broke
so that the REST layer can answer 422 with a message a person can act on.
"""

from __future__ import annotations


class KdmrError(Exception):
    """Base class of every error raised on purpose by ``kdmr_core``."""


class ParameterError(KdmrError, ValueError):
    """A parameter broke a rule.

    Attributes:
        field: dotted path of the parameter, e.g. ``"pitch.Q"`` or ``"plant.m_c_kg"``.
        rule: the rule it broke, in words, e.g. ``"must be symmetric positive semidefinite"``.
    """

    #: Machine-readable kind, as the REST answer's ``detail[*].type``.
    kind = "parameter_error"

    def __init__(self, field: str, rule: str) -> None:
        self.field = field
        self.rule = rule
        super().__init__(f"{field}: {rule}")

    def __reduce__(self) -> tuple[type[ParameterError], tuple[str, str]]:
        # rebuilt from field and rule when it crosses back from a worker process (the
        # default would call __init__ with the message alone)
        return type(self), (self.field, self.rule)


class NumericalError(ParameterError):
    """Valid parameters whose combination the numerics cannot handle accurately.

    E.g. weights so far apart that the Riccati solver returns no stabilizing solution, or a
    response that overflows. Named like a :class:`ParameterError` (the fields to change), so
    a user gets a reason, never a crash or a NaN.
    """

    kind = "numerical_error"
