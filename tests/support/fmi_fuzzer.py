"""A hypothesis state machine that drives FMI 2.0 co-simulation FMUs through random calls.

Each rule is one FMI call (legal or not, with right or wrong value references, NaN, +-Inf
or huge values, steps negative, zero or off the communication point, FMU states taken,
restored, serialized, cut short or corrupted). The machine keeps a model of the standard's
state machine (FMI 2.0.5, section 4.2.4: instantiated, initializationMode, stepComplete,
stepFailed, terminated, error) and, after each call, checks the status against
:func:`expected`: a call the standard forbids in the current state must be refused with
``fmi2Error`` (never a silent OK, never Fatal), a legal call with bad arguments too, and a
legal call with good ones must succeed (``fmi2Discard`` only from a doStep). A refusal
leaves the instance where it was, which the following calls check.

:func:`make_machine` drives one native FMU; with ``python_path`` it drives the pythonfmu
FMU too, with the same calls, and compares the statuses
(:data:`support.fmi_flavours.PYTHON_DIFFERENCES`).
``benchmarks/fmi_fuzz.py`` runs the same machine many times.
"""

from __future__ import annotations

import collections
import math

import hypothesis.strategies as st
from fmpy import read_model_description
from hypothesis.stateful import (
    RuleBasedStateMachine,
    initialize,
    invariant,
    precondition,
    rule,
)

from support.first_step import first_step_refused, parameter_starts
from support.fmi_flavours import DISCARD, ERROR, FATAL, OK, WARNING, python_difference
from support.native_fmi import NativeSlave, unzipped

__all__ = ["DISCARD", "ERROR", "FATAL", "OK", "WARNING", "FmiFuzzer", "expected",
           "make_machine"]
NAMES = ("OK", "Warning", "Discard", "Error", "Fatal")

# The standard's states (and "freed": no instance).
INSTANTIATED, INIT, STEP, FAILED, TERMINATED, ERROR_STATE, FREED = (
    "instantiated", "initializationMode", "stepComplete", "stepFailed", "terminated",
    "error", "freed")
_ALL = {INSTANTIATED, INIT, STEP, FAILED, TERMINATED, ERROR_STATE}

#: Where each function may be called (FMI 2.0.5, table of section 4.2.4; reset and the FMU
#: state functions in every state of an instance, error included).
ALLOWED_IN = {
    "setupExperiment": {INSTANTIATED},
    "enterInitializationMode": {INSTANTIATED},
    "exitInitializationMode": {INIT},
    "doStep": {STEP},
    "terminate": {STEP, FAILED},
    "reset": _ALL,
    "get": {INIT, STEP, FAILED, TERMINATED, ERROR_STATE},
    "set": {INSTANTIATED, INIT, STEP},
    "state": _ALL,
}

H = 1e-3
FRESH_STEPS = 5
HUGE = 1e300
_SPECIAL = [math.nan, math.inf, -math.inf, HUGE, -HUGE, 0.0, -1.0, 1e-3, 0.5]
VALUES = st.one_of(st.sampled_from(_SPECIAL), st.floats(-10.0, 10.0))
STEPS = st.sampled_from([H, H, H, 2 * H, 0.0, -H, math.nan, math.inf, 1e-9])
OFFSETS = st.sampled_from([0.0, 0.0, 0.0, 0.5 * H, -H, 1.0, math.nan])


def bound(text, default: float) -> float:
    """A ``min`` or ``max`` of a model description (text, INF allowed), or ``default``."""
    return default if text is None else float(str(text).replace("INF", "inf"))


def expected(function: str, state: str, ok_args: bool, discard: bool = False) -> set[int]:
    """The statuses a native FMU may return: ``fmi2Error`` for a call the standard forbids
    now or arguments it must refuse; otherwise ``fmi2OK`` (or ``fmi2Discard`` from a doStep
    where ``discard``: a non-finite input, numerical trouble)."""
    if state not in ALLOWED_IN[function] or not ok_args:
        return {ERROR}
    return {OK, DISCARD} if discard else {OK}


class Model:
    """What the machine knows of one FMU: value references by type and causality."""

    def __init__(self, path):
        md = read_model_description(str(path))
        self.path = path
        self.variables = {v.valueReference: v for v in md.modelVariables}
        self.names = {vr: v.name for vr, v in self.variables.items()}
        self.starts = parameter_starts(md.modelVariables)
        self.by_type = collections.defaultdict(list)
        for v in md.modelVariables:
            self.by_type[v.type].append(v.valueReference)
        self.bad_vr = max(self.variables) + 1
        self.fixed_step = not md.coSimulation.canHandleVariableCommunicationStepSize
        self.real_inputs = [v.valueReference for v in md.modelVariables
                            if v.type == "Real" and v.causality == "input"]
        self.outputs = [v.valueReference for v in md.modelVariables
                        if v.type == "Real" and v.causality == "output"]
        self.ranges = {v.valueReference: (bound(v.min, -math.inf), bound(v.max, math.inf))
                       for v in md.modelVariables if v.causality == "parameter"
                       and v.type == "Real"}
        self._fresh = None

    def fresh_run(self, slave=None) -> list[list[float]]:
        """The outputs of FRESH_STEPS steps from the start values: of a new instance (the
        reference, computed once) or of ``slave`` (already reset)."""
        if slave is None:
            if self._fresh is None:
                slave = NativeSlave(self.path, "reference")
                try:
                    self._fresh = self.fresh_run(slave)
                finally:
                    slave.free()
            return self._fresh
        assert slave.start() == OK, slave.errors()
        rows = []
        for k in range(FRESH_STEPS):
            assert slave.status("doStep", k * H, H) == OK, slave.errors()
            rows.append(slave.fmu.getReal(self.outputs))
        return rows


class FmiFuzzer(RuleBasedStateMachine):
    """Subclassed by :func:`make_machine` with ``native`` (and ``python``) :class:`Model`."""

    native: Model
    python: Model | None = None
    found: collections.Counter = collections.Counter()  # (function, statuses) over all runs

    def __init__(self):
        super().__init__()
        self.found[("sequence", "started")] += 1
        self.slaves = {}
        self.compare = self.python is not None
        self.states = []  # (native state handle, python handle or None, model snapshot)
        self._instantiate()

    # -- the model of the instance ---------------------------------------------------
    def _instantiate(self):
        self.slaves = {"native": NativeSlave(self.native.path, "fuzz",
                                             unzipdir=unzipped(self.native.path))}
        if self.compare:
            self.slaves["python"] = NativeSlave(self.python.path, "fuzz",
                                                unzipdir=unzipped(self.python.path))
        self.state = INSTANTIATED
        self._reset_model()

    def _reset_model(self):
        self.t = 0.0
        self.first_step = 0.0
        self.reals = {}  # vr -> value set, to predict Discard and refusals
        self.booleans = {}  # vr -> value set (the BaselineController's predictor switch)

    def snapshot(self):
        return (self.state, self.t, self.first_step, dict(self.reals), dict(self.booleans))

    def restore(self, snap):
        self.state, self.t, self.first_step, reals, booleans = snap
        self.reals, self.booleans = dict(reals), dict(booleans)

    def _first_step_refused(self, h) -> bool:
        """The first doStep refused: the BaselineController's predictor (support/first_step)."""
        values = {**self.reals, **self.booleans}
        return not self.first_step and first_step_refused(
            self.native.names, {vr: values.get(vr, s) for vr, s in self.native.starts.items()}, h)

    def _nonfinite_input(self) -> bool:
        return any(not math.isfinite(self.reals.get(vr, 0.0)) for vr in self.native.real_inputs)

    def _parameter_refused(self) -> bool:
        """A Real parameter set to a non-finite value or outside its declared range."""
        return any(not (low <= self.reals.get(vr, low) <= high)
                   for vr, (low, high) in self.native.ranges.items())

    # -- calling both flavours and checking ----------------------------------------------
    def call(self, function, allowed, method, *args, tags=()):
        """``method(*args)`` on each live instance; the native status (checked)."""
        native = self.slaves["native"].status(method, *args)
        self.found[(function, NAMES[native])] += 1
        assert native in allowed, (
            f"{method}{args!r} in state {self.state}: {NAMES[native]}, the standard allows "
            f"{sorted(NAMES[s] for s in allowed)}; log: {self.slaves['native'].messages[-3:]}")
        if self.compare:
            py = self.slaves["python"].status(method, *args)
            self.found[("compared", "same" if py == native else "documented difference")] += 1
            if py != native:
                tags = {"any", *tags}
                tags |= {"phase"} if self.state not in ALLOWED_IN[function] else set()
                tags |= {"stepFailed"} if self.state == FAILED else set()
                why = python_difference(function, native, py, tags)
                assert why is not None, (
                    f"{method}{args!r} in state {self.state}: native {NAMES[native]}, Python "
                    f"{NAMES[py]}; no documented difference allows it")
                self._retire_python(why)
        return native

    def _retire_python(self, why):
        self.found[("python retired", why)] += 1
        self.slaves.pop("python").free()
        self.compare = False

    def alive(self):
        return self.state != FREED

    # -- lifecycle ----------------------------------------------------------------------
    @precondition(alive)
    @rule(start=st.sampled_from([0.0, 0.0, 1.0, -2.5, math.nan, math.inf]))
    def setup_experiment(self, start):
        ok = math.isfinite(start)
        if self.call("setupExperiment", expected("setupExperiment", self.state, ok),
                     "setupExperiment", None, start) == OK:
            self.t = start

    @precondition(alive)
    @rule()
    def enter_initialization_mode(self):
        if self.call("enterInitializationMode",
                     expected("enterInitializationMode", self.state, True),
                     "enterInitializationMode") == OK:
            self.state = INIT

    @precondition(alive)
    @rule()
    def exit_initialization_mode(self):
        allowed = expected("exitInitializationMode", self.state, True)
        if self.state == INIT:
            allowed = {ERROR} if self._parameter_refused() else {OK, ERROR}
        status = self.call("exitInitializationMode", allowed, "exitInitializationMode")
        if self.state == INIT:
            self.state = STEP if status == OK else ERROR_STATE

    @precondition(alive)
    @rule(offset=OFFSETS, h=STEPS)
    def do_step(self, offset, h):
        t = self.t + offset
        ok = (math.isfinite(h) and h > 0 and abs(t - self.t) <= 1e-6 * h
              and not (self.native.fixed_step and self.first_step
                       and abs(h - self.first_step) > 1e-9 * self.first_step))
        allowed = expected("doStep", self.state, ok, discard=True)
        if self.state == STEP and ok and self._nonfinite_input():
            allowed = {DISCARD}
        elif self.state == STEP and ok and self._first_step_refused(h):
            allowed = {ERROR}
            self.found[("first doStep refused", "predicted")] += 1
        status = self.call("doStep", allowed, "doStep", t, h)
        if status == OK:
            self.t, self.first_step = t + h, self.first_step or h
        elif status == DISCARD:
            self.state = FAILED

    # Legal moves, so that the random walk reaches stepping and stays there a while.
    @initialize(started=st.sampled_from([True, True, False]))
    def begin(self, started):
        if started:
            self.start()

    @precondition(lambda self: self.state == INSTANTIATED)
    @rule()
    def start(self):
        self.setup_experiment(self.t)
        self.enter_initialization_mode()
        self.exit_initialization_mode()

    @precondition(lambda self: self.state == STEP)
    @rule(n=st.integers(1, 5))
    def steps(self, n):
        for _ in range(n):
            if self.state == STEP:
                self.do_step(0.0, self.first_step or H)

    @precondition(alive)
    @rule()
    def terminate(self):
        if self.call("terminate", expected("terminate", self.state, True), "terminate") == OK:
            self.state = TERMINATED

    @precondition(alive)
    @rule()
    def reset(self):
        if self.call("reset", expected("reset", self.state, True), "reset") == OK:
            self.state = INSTANTIATED
            self._reset_model()

    @precondition(alive)
    @rule()
    def free(self):
        self._free_all()
        self.slaves, self.state, self.compare, self.states = {}, FREED, False, []

    @precondition(lambda self: self.state == FREED)
    @rule()
    def instantiate(self):
        self.compare = self.python is not None
        self._instantiate()

    # -- values ------------------------------------------------------------------------
    def _vr(self, data, kind, wrong):
        if wrong == "unknown":
            return self.native.bad_vr + data
        if wrong == "type":  # a reference of another type
            others = [vr for t, vrs in self.native.by_type.items() if t != kind for vr in vrs]
            return others[data % len(others)] if others else self.native.bad_vr + data
        vrs = self.native.by_type.get(kind) or [self.native.bad_vr]
        return vrs[data % len(vrs)]

    @precondition(alive)
    @rule(kind=st.sampled_from(["Real", "Real", "Integer", "Boolean", "String"]),
          data=st.integers(0, 200), wrong=st.sampled_from([None, None, "unknown", "type"]))
    def get(self, kind, data, wrong):
        vr = self._vr(data, kind, wrong)
        ok = vr in self.native.variables and self.native.variables[vr].type == kind
        self.call("get", expected("get", self.state, ok), f"get{kind}", [vr])

    @precondition(alive)
    @rule(kind=st.sampled_from(["Real", "Real", "Real", "Integer", "Boolean", "String"]),
          data=st.integers(0, 200), wrong=st.sampled_from([None, None, None, "unknown", "type"]),
          real=VALUES, text=st.text(max_size=8))
    def set(self, kind, data, wrong, real, text):
        vr = self._vr(data, kind, wrong)
        var = self.native.variables.get(vr)
        ok = (var is not None and var.type == kind and var.causality != "output"
              and not (var.causality == "parameter" and self.state == STEP))
        value = {"Real": real, "Integer": int(data) - 100, "Boolean": bool(data % 2),
                 "String": text}[kind]
        fixed = var is not None and var.causality == "parameter" and self.state == STEP
        if self.call("set", expected("set", self.state, ok), f"set{kind}", [vr], [value],
                     tags={"fixed parameter"} if fixed else ()) == OK:
            if kind in ("Real", "Boolean"):
                (self.reals if kind == "Real" else self.booleans)[vr] = value

    @precondition(lambda self: self.state in (INIT, STEP) and self.native.real_inputs)
    @rule(data=st.integers(0, 200), real=VALUES)
    def set_input(self, data, real):
        vr = self.native.real_inputs[data % len(self.native.real_inputs)]
        if self.call("set", {OK}, "setReal", [vr], [real]) == OK:
            self.reals[vr] = real

    @precondition(lambda self: self.state == STEP and self.native.real_inputs)
    @rule(data=st.integers(0, 200), bad=st.sampled_from([math.nan, math.inf, -math.inf]))
    def poison_input(self, data, bad):
        """A non-finite input, then a step: fmi2Discard, stepFailed."""
        self.set_input(data, bad)
        self.do_step(0.0, self.first_step or H)

    # -- FMU state ---------------------------------------------------------------------------
    @precondition(alive)
    @rule()
    def get_state(self):
        results = {k: s.call("getFMUstate") for k, s in self.slaves.items()}
        status = results["native"][0]
        self.found[("getFMUstate", NAMES[status])] += 1
        assert status == OK, self.slaves["native"].messages[-3:]
        if self.compare and results["python"][0] != OK:
            self._retire_python("getFMUstate")
        self.states.append(({k: h for k, (st_, h) in results.items() if k in self.slaves},
                            self.snapshot()))

    @precondition(lambda self: self.alive() and self.states)
    @rule(i=st.integers(0, 7))
    def set_state(self, i):
        handles, snap = self.states[i % len(self.states)]
        native = self.slaves["native"].status("setFMUstate", handles["native"])
        self.found[("setFMUstate", NAMES[native])] += 1
        assert native == OK, self.slaves["native"].messages[-3:]
        if self.compare:
            if self.slaves["python"].status("setFMUstate", handles["python"]) != OK:
                self._retire_python("setFMUstate")
        self.restore(snap)

    @precondition(lambda self: self.alive() and self.states)
    @rule(i=st.integers(0, 7), damage=st.sampled_from(["none", "cut", "flip", "pad", "empty"]),
          where=st.integers(0, 10**6))
    def deserialize_state(self, i, damage, where):
        handles, snap = self.states[i % len(self.states)]
        data = bytearray(self.slaves["native"].fmu.serializeFMUstate(handles["native"]))
        if damage == "cut":
            data = data[: where % len(data)]
        elif damage == "flip":
            data[where % len(data)] ^= 1 << (where % 8)
        elif damage == "pad":
            data += b"\0"
        elif damage == "empty":
            data = bytearray()
        slave = self.slaves["native"]
        status, state = slave.call("deSerializeFMUstate", bytes(data))
        self.found[(f"deSerializeFMUstate {damage}", NAMES[status])] += 1
        assert status == (OK if damage == "none" else ERROR), slave.messages[-3:]
        if status == OK:
            assert slave.status("setFMUstate", state) == OK, slave.messages[-3:]
            slave.status("freeFMUstate", state)
            if self.compare:  # the Python flavour has its own format: set its own state
                self._retire_python("a native serialized state")
            self.restore(snap)

    # -- after every call ---------------------------------------------------------------
    @invariant()
    def outputs_finite_when_stepping(self):
        """Checklist item 12: no non-finite output (a start of x1_0 = 1e300 gave one until
        the declared ranges were held at exitInitializationMode)."""
        if self.state in (STEP, TERMINATED) and "native" in self.slaves:
            values = self.slaves["native"].fmu.getReal(self.native.outputs)
            assert all(map(math.isfinite, values)), dict(zip(self.native.outputs, values))

    def teardown(self):
        """Checklist item 8 after any sequence: a reset gives a fresh instance's run."""
        try:
            if "native" in self.slaves:
                slave = self.slaves["native"]
                assert slave.status("reset") == OK, slave.messages[-3:]
                assert self.native.fresh_run(slave) == self.native.fresh_run()
        finally:
            self._free_all()

    def _free_all(self):
        for handles, _ in self.states:
            for k, h in handles.items():
                if k in self.slaves:
                    self.slaves[k].status("freeFMUstate", h)
        for slave in self.slaves.values():
            slave.free()


def make_machine(native_path, python_path=None) -> type[FmiFuzzer]:
    """A machine class for one native FMU (and, with ``python_path``, its Python flavour)."""
    attrs = {"native": Model(native_path), "found": collections.Counter()}
    if python_path is not None:
        attrs["python"] = Model(python_path)
    return type(f"Fuzz{attrs['native'].path.stem}", (FmiFuzzer,), attrs)
