"""The exceptions of the FMU packages' numerical cores, once for all of them.

Three kinds, each derived from a built-in exception so that a caller that does not know
these packages can still catch ``ValueError`` or ``ArithmeticError``:

* :class:`ParameterError` -- parameters out of range, refused before anything runs; its
  ``problems`` lists every problem found, each a full sentence;
* :class:`StepError` -- a step the core cannot take as asked (another step size than the
  fixed one, non-finite measurements); the core's state is left untouched;
* :class:`DivergenceError` -- a non-finite value arose inside a step (the closed loop
  diverged).

:meth:`fmu_common.slave.TableSlave.step` maps them onto FMI statuses: a
:class:`ParameterError` or :class:`StepError` is ``fmi2Fatal`` (a refusal), a
:class:`DivergenceError` is ``fmi2Discard`` with the outputs held (numerical trouble).

Each package derives its own names from these (``ControllerConfigurationError``,
``BaselineStepError``, ``PlantConfigurationError`` ...), which only name the subject of
the message; the behaviour is the one here.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import ClassVar

__all__ = ["DivergenceError", "ParameterError", "StepError"]


class ParameterError(ValueError):
    """One or more parameters are out of range; ``problems`` lists them all.

    Parameters
    ----------
    problems : str or iterable of str
        Every problem found, each a full sentence naming the parameter, its value and the
        allowed range (one string is one problem).

    The message is the problems joined by spaces, after the header "``subject`` has N
    problem(s):" when the class sets :attr:`subject`.
    """

    #: What the parameters configure ("The controller configuration"); None: no header.
    subject: ClassVar[str | None] = None

    def __init__(self, problems: str | Iterable[str]):
        self.problems = [problems] if isinstance(problems, str) else [str(p) for p in problems]
        if not self.problems:
            raise ValueError(f"{type(self).__name__} needs at least one problem.")
        parts = list(self.problems)
        if self.subject is not None:
            count = len(parts)
            parts.insert(0, f"{self.subject} has {count} problem{'s' if count != 1 else ''}:")
        super().__init__(" ".join(parts))


class StepError(ValueError):
    """A step was requested that the core cannot take (another step size than its fixed
    one, non-finite measurements); the core's state is left untouched."""


class DivergenceError(ArithmeticError):
    """A step produced a non-finite value (the closed loop diverged)."""
