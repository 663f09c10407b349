"""Exceptions of the controller core: the shared ones of :mod:`fmu_common.errors` under
the controller's names.

All of them derive from built-in exceptions, so a caller that does not know this
package can still catch ``ValueError`` or ``ArithmeticError``.
"""

from __future__ import annotations

from fmu_common.errors import DivergenceError, ParameterError, StepError

__all__ = [
    "ControllerConfigurationError",
    "ControllerStepError",
    "ControllerDivergenceError",
]


class ControllerConfigurationError(ParameterError):
    """One or more controller parameters are out of range; ``problems`` lists them all,
    each a full sentence naming the parameter, its value and the allowed range."""

    subject = "The controller configuration"


class ControllerStepError(StepError):
    """A step was requested with a wrong step size or non-finite measurements.

    The controller state is left untouched when this is raised.
    """


class ControllerDivergenceError(DivergenceError):
    """A step produced a non-finite internal value (the closed loop diverged).

    The controller state is no longer meaningful; restore a saved state or reset.
    """
