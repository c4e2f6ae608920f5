"""Exceptions of the capture package (raised by the C++ extension capture._core)."""

from typing import List, NamedTuple


class Violation(NamedTuple):
    """One rule a scenario (or URDF) breaks: the field path ("robot.links[2].mass") and the rule."""

    field: str
    rule: str

    def __str__(self) -> str:
        return f"{self.field}: {self.rule}"


class ScenarioError(ValueError):
    """An invalid scenario, URDF or sweep.

    str(e) is what `capture-sim validate` prints on stderr, one "field: rule" line per violation (prefixed
    by the path when the scenario came from a file); e.violations lists them as Violation(field, rule).
    """

    def __init__(self, message: str, violations: List[Violation]):
        super().__init__(message)
        self.violations = list(violations)
