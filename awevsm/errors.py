"""Errors raised for bad user input.

Non-convergence is never raised: it is reported in results (``converged``,
``residual``, ``iterations``) so that batched and differentiated code keeps running.
"""

from __future__ import annotations

__all__ = ["InputError"]


class InputError(ValueError):
    """Invalid user input. Names the field, the value given and what was expected.

    Attributes:
        field: dotted path of the offending input, e.g. ``surfaces[0].root_chord``.
        value: the value that was given.
        expected: a human-readable description of the valid range or choices.
    """

    def __init__(self, field: str, value, expected: str, source: str | None = None):
        self.field = field
        self.value = value
        self.expected = expected
        self.source = source
        where = f"{source}: " if source else ""
        super().__init__(f"{where}invalid {field} = {value!r}; expected {expected}")
