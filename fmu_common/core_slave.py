"""The step outline every project FMU shares: :class:`CoreSlave`.

A :class:`CoreSlave` is a :class:`fmu_common.slave.TableSlave` over one numerical core
(``self.core``). Its :meth:`CoreSlave.step` is the outline of a ``doStep``, written once:

1. the inputs named in ``STEP_INPUTS`` must be finite; otherwise the step is discarded
   (``fmi2Discard``) with the reason logged and the outputs held;
2. a core not built yet (``self.core is None``) is built for the first step's size
   (:meth:`CoreSlave.build_core`); a :class:`fmu_common.errors.ParameterError` there is
   a refusal (``fmi2Fatal``);
3. the core advances (:meth:`CoreSlave.advance_core`): a
   :class:`fmu_common.errors.StepError` (another step size than the fixed one) is a
   refusal (``fmi2Fatal``), a :class:`fmu_common.errors.DivergenceError` numerical
   trouble (``fmi2Discard``, the outputs held);
4. the outputs are copied out of the core (:meth:`CoreSlave.copy_outputs`).

:func:`force_limit` is the one reading of the ``U_max`` parameter of the controllers
(``0`` switches the limit off).
"""

from __future__ import annotations

import math
import operator
from typing import Any, ClassVar

from fmu_common.errors import DivergenceError, ParameterError, StepError
from fmu_common.slave import TableSlave

__all__ = ["CoreSlave", "force_limit"]

_isfinite = math.isfinite


def force_limit(value: Any) -> tuple[float, list[str]]:
    """The actuator force limit of the FMU parameter ``U_max = value`` and its problems:
    ``(inf, [])`` for 0 (the limit off), ``(value, [])`` for a number > 0, and a problem
    sentence for anything else."""
    if isinstance(value, float | int) and not isinstance(value, bool) and value >= 0:
        return (float(value) if value > 0 else math.inf), []
    problem = (f"Parameter U_max = {value!r} is out of range: the force limit must be >= 0 N "
               f"(0 switches it off).")
    return math.inf, [problem]


def _input_reader(names: tuple[str, ...]):
    """``reader(slave) -> tuple`` of the values of ``names`` (always a tuple)."""
    if len(names) > 1:
        return operator.attrgetter(*names)
    if names:
        name = names[0]
        return lambda slave: (getattr(slave, name),)
    return lambda slave: ()


class CoreSlave(TableSlave):
    """A :class:`TableSlave` whose ``doStep`` is the shared outline (module docstring).

    Subclasses set :attr:`STEP_INPUTS`, :attr:`HELD` and :attr:`FIXED_STEP`, build
    ``self.core`` in :meth:`initialize` or in :meth:`build_core`, and implement
    :meth:`advance_core` and :meth:`copy_outputs`.
    """

    #: The inputs that must be finite for a step, in the order :meth:`advance_core` gets them.
    STEP_INPUTS: ClassVar[tuple[str, ...]] = ()
    #: What a discarded step leaves, completing "the step is discarded and ...".
    HELD: ClassVar[str] = "the outputs are held"
    #: Why another step size is refused, appended to the message of a StepError.
    FIXED_STEP: ClassVar[str] = ""

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        cls._read_step_inputs = staticmethod(_input_reader(tuple(cls.STEP_INPUTS)))

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.core: Any = None

    def step(self, current_time: float, step_size: float) -> bool:
        inputs = self._read_step_inputs(self)
        # One sum for the usual case (NaN or inf in any input makes it non-finite); only then
        # each value, so that finite inputs whose sum overflows still pass.
        if not _isfinite(sum(inputs)) and not all(map(_isfinite, inputs)):
            self.log_error(f"{self.instance_name}: non-finite input {self._show(inputs)} at "
                           f"t = {current_time!r} s; the step is discarded and {self.HELD}.")
            return False
        if self.core is None:
            try:
                self.build_core(step_size)
            except ParameterError as exc:  # this step size cannot be honoured: fmi2Fatal
                self.refuse(str(exc))
        try:
            self.advance_core(inputs, step_size)
        except StepError as exc:  # another step size than the first: fmi2Fatal
            self.refuse(f"{exc} {self.FIXED_STEP}".rstrip())
        except DivergenceError as exc:  # numerical trouble: fmi2Discard
            self.log_error(f"{self.instance_name}: {exc} The step is discarded and "
                           f"{self.HELD}.")
            return False
        self.copy_outputs()
        return True

    def _show(self, inputs: tuple) -> str:
        names = self.STEP_INPUTS
        if len(names) == 1:
            return f"{names[0]} = {inputs[0]!r}"
        return f"({', '.join(names)}) = {inputs!r}"

    # -- to implement ------------------------------------------------------------------
    def build_core(self, step_size: float) -> None:
        """Build ``self.core`` for the step size of the first ``doStep`` (only for cores
        that need it; the others are built by :meth:`initialize`)."""
        raise NotImplementedError(f"{type(self).__name__} builds its core in initialize().")

    def advance_core(self, inputs: tuple, step_size: float) -> None:
        """Advance the core over one step with the values of :attr:`STEP_INPUTS`."""
        raise NotImplementedError

    def copy_outputs(self) -> None:
        """Copy the core's outputs into the output variables (after a successful step)."""
        raise NotImplementedError
