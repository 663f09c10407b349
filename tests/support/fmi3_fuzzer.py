"""A hypothesis state machine that drives the FMI 3.0 variants of the native FMUs through
random calls: the FMI 3.0 twin of :mod:`support.fmi_fuzzer`.

The rules are the FMI 2.0 machine's kinds of calls in their FMI 3.0 form: legal and illegal
orders, NaN, +-Inf and huge values, steps negative, zero or off the communication point,
unknown and wrongly typed value references, the independent variable ``time`` (value
reference 0) read and written, arrays (the controller's ``W_hat``, a Float64[64]) read and
written with the right or a wrong ``nValues``, FMU states taken, restored, serialized, cut
short or corrupted. After each call the status is checked against :func:`expected`, from
the FMI 3.0 co-simulation state machine without event mode (FMI 3.0.1, sections 2.3 and
4.2: Instantiated, Initialization Mode, Step Mode, Terminated).

Two readings of the standard the machine states:

* an ``fmi3Discard`` from ``fmi3DoStep`` leaves the FMU "in the same state as before the
  call" (section 4.2.1): still Step Mode, unlike FMI 2.0's stepFailed;
* after any ``fmi3Error`` the standard puts the instance in Terminated (section 2.3.1),
  where the importer may only get values, handle FMU states, reset or free it. The machine
  checks that those work; the native FMU changes nothing on a refusal, so a call the
  standard forbids after an Error is answered as in the state it was in (Reference-FMUs do
  the same), which the machine models. One consequence is counted, not failed: a get after a
  refused call in Instantiated is refused (:data:`GET_AFTER_ERROR`).

The Python flavour has no FMI 3.0 FMU. In its place the native FMI 2.0 FMU is driven beside
the FMI 3.0 one with the corresponding calls (``fmi3EnterInitializationMode`` =
``fmi2SetupExperiment`` + ``fmi2EnterInitializationMode``, an array = its scalars, the same
steps, states, damage) and must give the same status and, bitwise, the same values; calls
with no FMI 2.0 counterpart (time, a wrong ``nValues``) are not compared, and after a
discarded step the twin is retired (FMI 2.0's stepFailed refuses what FMI 3.0 allows).
"""

from __future__ import annotations

import collections
import math

import hypothesis.strategies as st
from hypothesis.stateful import RuleBasedStateMachine, initialize, invariant, precondition, rule

from support.first_step import first_step_refused
from support.fmi_flavours import DISCARD, ERROR, OK
from support.fmi_fuzzer import NAMES, OFFSETS, STEPS, VALUES
from support.native_fmi import NativeSlave, unzipped
from support.native_fmi3 import H, Model3, NativeSlave3

INSTANTIATED, INIT, STEP, TERMINATED, ERROR_STATE, FREED = (
    "Instantiated", "InitializationMode", "StepMode", "Terminated",
    "Terminated (refused parameters)", "freed")
_ALL = {INSTANTIATED, INIT, STEP, TERMINATED, ERROR_STATE}

#: Where each function may be called (FMI 3.0.1: 2.3 common states, 4.2 Step Mode; the FMU
#: state functions and reset in the super state FMUStateSetable, i.e. everywhere).
ALLOWED_IN = {
    "enterInitializationMode": {INSTANTIATED},
    "exitInitializationMode": {INIT},
    "doStep": {STEP},
    "terminate": {STEP},
    "reset": _ALL,
    "get": {INIT, STEP, TERMINATED, ERROR_STATE},
    "set": {INSTANTIATED, INIT, STEP},
    "state": _ALL,
}
GET_AFTER_ERROR = "get after a refused call in Instantiated: Error (the FMU stays there)"
TWIN_METHODS = {"Float64": "Real", "Int32": "Integer", "Boolean": "Boolean", "String": "String"}


def expected(function: str, state: str, ok_args: bool, discard: bool = False) -> set[int]:
    """``fmi3Error`` for a call the standard forbids now or arguments it must refuse;
    otherwise ``fmi3OK`` (or ``fmi3Discard`` from a doStep where ``discard``)."""
    if state not in ALLOWED_IN[function] or not ok_args:
        return {ERROR}
    return {OK, DISCARD} if discard else {OK}


class Fmi3Fuzzer(RuleBasedStateMachine):
    """Subclassed by :func:`make_machine3` with ``model``."""

    model: Model3
    found: collections.Counter = collections.Counter()

    def __init__(self):
        super().__init__()
        self.found[("sequence", "started")] += 1
        self.slave = self.twin = None
        self.states = []  # (handle, twin handle or None, model snapshot)
        self._instantiate()

    # -- the model of the instance ---------------------------------------------------------
    def _instantiate(self):
        self.slave = NativeSlave3(self.model.path, "fuzz3")
        if self.model.twin_path is not None:
            self.twin = NativeSlave(self.model.twin_path, "twin",
                                    unzipdir=unzipped(self.model.twin_path))
        self.state, self.errored = INSTANTIATED, False
        self._start_values()

    def _start_values(self):
        self.t, self.first_step, self.parameters_set = 0.0, 0.0, False
        self.reals, self.booleans = {}, {}  # vr -> value set

    def snapshot(self):
        return (self.state, self.errored, self.t, self.first_step, dict(self.reals),
                dict(self.booleans), self.parameters_set)

    def restore(self, snap):
        (self.state, self.errored, self.t, self.first_step, reals, booleans,
         self.parameters_set) = snap
        self.reals, self.booleans = dict(reals), dict(booleans)

    def _first_step_refused(self, h) -> bool:
        """The first doStep refused: the BaselineController's predictor (support/first_step)."""
        values = {**self.reals, **self.booleans}
        return not self.first_step and first_step_refused(
            self.model.names, {vr: values.get(vr, s) for vr, s in self.model.starts.items()}, h)

    def _parameter_refused(self) -> bool:
        """A parameter set to a non-finite value or outside its declared range."""
        return any(not (low <= self.reals.get(vr, low) <= high)
                   for vr, (low, high) in self.model.ranges.items())

    def call(self, function, allowed, method, *args, twin=None):
        """``method(*args)`` on the FMI 3.0 instance, checked against ``allowed``; with
        ``twin`` = (method, *args) or a status, the FMI 2.0 twin's status must be the same
        (its result is kept in ``twin_result``). Returns (status, result)."""
        if self.errored and function in ALLOWED_IN and function not in ("get", "reset", "state"):
            self.found[("after an Error", f"{function} answered as in {self.state}")] += 1
        status, result = self.slave.call(method, *args)
        self.found[(function, NAMES[status])] += 1
        assert status in allowed, (
            f"{method}{args!r} in {self.state}: {NAMES[status]}, the standard allows "
            f"{sorted(NAMES[s] for s in allowed)}; log: {self.slave.messages[-3:]}")
        self.twin_result = None
        if twin is not None and self.twin is not None:
            if isinstance(twin, int):
                status2 = twin
            else:
                status2, self.twin_result = self.twin.call(*twin)
            assert status2 == status, (
                f"{method}{args!r} in {self.state}: FMI 3.0 {NAMES[status]}, the FMI 2.0 twin "
                f"{NAMES[status2]}; log: {self.twin.messages[-3:]}")
            self.found[("compared with FMI 2.0", "same")] += 1
        if status == ERROR:
            self.errored = True
        return status, result

    def _retire_twin(self, why):
        self.found[("FMI 2.0 twin retired", why)] += 1
        self.twin.free()
        self.twin = None

    # -- lifecycle ---------------------------------------------------------------------------
    @precondition(lambda self: self.state != FREED)
    @rule(start=st.sampled_from([0.0, 0.0, 1.0, -2.5, math.nan, math.inf, -math.inf]))
    def enter_initialization_mode(self, start):
        allowed = expected("enterInitializationMode", self.state, math.isfinite(start))
        twin = None
        if self.twin is not None:  # fmi2SetupExperiment, then fmi2EnterInitializationMode
            twin = self.twin.status("setupExperiment", None, start)
            twin = twin if twin != OK else self.twin.status("enterInitializationMode")
        status, _ = self.call("enterInitializationMode", allowed, "enterInitializationMode",
                              None, start, twin=twin)
        if status == OK:
            self.state, self.t = INIT, start

    @precondition(lambda self: self.state != FREED)
    @rule()
    def exit_initialization_mode(self):
        allowed = expected("exitInitializationMode", self.state, True)
        if self.state == INIT:
            allowed = {ERROR} if self._parameter_refused() else {OK, ERROR}
            if not self.parameters_set:
                allowed = {OK}  # every parameter at its start value
        status, _ = self.call("exitInitializationMode", allowed, "exitInitializationMode",
                              twin=("exitInitializationMode",))
        if self.state == INIT:
            self.state = STEP if status == OK else ERROR_STATE

    @precondition(lambda self: self.state != FREED)
    @rule(offset=OFFSETS, h=STEPS)
    def do_step(self, offset, h):
        t = self.t + offset
        ok = (math.isfinite(h) and h > 0 and abs(t - self.t) <= 1e-6 * h
              and not (self.model.fixed_step and self.first_step
                       and abs(h - self.first_step) > 1e-9 * self.first_step))
        allowed = expected("doStep", self.state, ok, discard=True)
        if self.state == STEP and ok and any(not math.isfinite(self.reals.get(vr, 0.0))
                                             for vr in self.model.real_inputs):
            allowed = {DISCARD}
        elif self.state == STEP and ok and self._first_step_refused(h):
            allowed = {ERROR}
            self.found[("first doStep refused", "predicted")] += 1
        status, _ = self.call("doStep", allowed, "doStep", t, h, twin=("doStep", t, h))
        if status == OK:
            self.t, self.first_step = t + h, self.first_step or h
            last = self.slave.fmu.getFloat64([0])[0]
            assert last == self.t, f"time after the step is {last}, expected {self.t}"
        elif status == DISCARD and self.twin is not None:
            self._retire_twin("a discarded step (FMI 2.0: stepFailed; FMI 3.0: Step Mode)")

    @initialize(started=st.sampled_from([True, True, False]))
    def begin(self, started):
        if started:
            self.start()

    @precondition(lambda self: self.state == INSTANTIATED)
    @rule()
    def start(self):
        self.enter_initialization_mode(self.t)
        self.exit_initialization_mode()

    @precondition(lambda self: self.state == STEP)
    @rule(n=st.integers(1, 5))
    def steps(self, n):
        for _ in range(n):
            if self.state == STEP:
                self.do_step(0.0, self.first_step or H)

    @precondition(lambda self: self.state != FREED)
    @rule()
    def terminate(self):
        if self.call("terminate", expected("terminate", self.state, True), "terminate",
                     twin=("terminate",))[0] == OK:
            self.state = TERMINATED

    @precondition(lambda self: self.state != FREED)
    @rule()
    def reset(self):
        if self.call("reset", {OK}, "reset", twin=("reset",))[0] == OK:
            self.state, self.errored = INSTANTIATED, False
            self._start_values()

    @precondition(lambda self: self.state != FREED)
    @rule()
    def free(self):
        self._free_all()
        self.slave = self.twin = None
        self.state, self.states = FREED, []

    @precondition(lambda self: self.state == FREED)
    @rule()
    def instantiate(self):
        self._instantiate()

    # -- values ------------------------------------------------------------------------------
    def _vrs(self, kind, picks, wrong):
        """1..3 value references of ``kind`` (time among the Float64), or wrong ones."""
        vrs = []
        for data in picks:
            if wrong == "unknown" and not vrs:
                vrs.append(self.model.bad_vr + data)
            elif wrong == "type" and not vrs:
                others = [vr for t, v in self.model.by_type.items() if t != kind
                          for vr in v] or [self.model.bad_vr]
                vrs.append(others[data % len(others)])
            else:
                own = self.model.by_type.get(kind) or [self.model.bad_vr]
                vrs.append(own[data % len(own)])
        return vrs

    def _valid(self, kind, vrs):
        return all(vr in self.model.variables and self.model.variables[vr].type == kind
                   for vr in vrs)

    def _twin_vrs(self, vrs):
        """The FMI 2.0 value references of ``vrs``, or None (time: no counterpart)."""
        out = []
        for vr in vrs:
            if vr not in self.model.variables:
                out.append(self.model.twin_bad_vr)
            elif vr in self.model.twin_vr:
                out += self.model.twin_vr[vr]
            else:
                return None
        return out

    @precondition(lambda self: self.state != FREED)
    @rule(kind=st.sampled_from(["Float64", "Float64", "Int32", "Boolean", "String"]),
          picks=st.lists(st.integers(0, 200), min_size=1, max_size=3),
          wrong=st.sampled_from([None, None, None, "unknown", "type"]),
          delta=st.sampled_from([0, 0, 0, -1, 1]))
    def get(self, kind, picks, wrong, delta):
        self._get(kind, self._vrs(kind, picks, wrong), delta)

    @precondition(lambda self: self.state in ALLOWED_IN["get"])
    @rule(delta=st.sampled_from([0, 0, 0, -1, 1]))
    def read_outputs(self, delta):
        """time and every output (W_hat whole) in one call, nValues right or wrong."""
        self._get("Float64", [0, *self.model.outputs], delta)

    def _get(self, kind, vrs, delta):
        n = sum(self.model.count.get(vr, 1) for vr in vrs)
        n_values = max(0, n + delta)
        ok = self._valid(kind, vrs) and n_values == n
        allowed = expected("get", self.state, ok)
        if self.errored and self.state == INSTANTIATED and ok:
            self.found[(GET_AFTER_ERROR, "counted")] += 1
        twin_vrs = self._twin_vrs(vrs) if n_values == n else None
        twin = (f"get{TWIN_METHODS[kind]}", twin_vrs) if twin_vrs is not None else None
        status, values = self.call("get", allowed, f"get{kind}", vrs, n_values, twin=twin)
        self._count_shapes("get", vrs, n_values == n, status)
        if status == OK and kind == "Float64":
            if self.twin_result is not None:  # the same C core: bitwise the same values
                same = self.twin_result == values
                assert same or any(map(math.isnan, values)), (vrs, values, self.twin_result)
            k = 0
            for vr in vrs:  # time: the start time, then the end of the last step taken
                if vr == 0:
                    assert values[k] == self.t, (values[k], self.t, self.state)
                k += self.model.count[vr]

    @precondition(lambda self: self.state != FREED)
    @rule(kind=st.sampled_from(["Float64", "Float64", "Float64", "Int32", "Boolean", "String"]),
          picks=st.lists(st.integers(0, 200), min_size=1, max_size=2),
          wrong=st.sampled_from([None, None, None, "unknown", "type"]),
          delta=st.sampled_from([0, 0, 0, -1, 1]), real=VALUES, text=st.text(max_size=8))
    def set(self, kind, picks, wrong, delta, real, text):
        vrs = self._vrs(kind, picks, wrong)
        n = sum(self.model.count.get(vr, 1) for vr in vrs)
        value = {"Float64": real, "Int32": picks[0] - 100, "Boolean": bool(picks[0] % 2),
                 "String": text}[kind]
        values = [value] * max(0, n + delta)
        variables = [self.model.variables.get(vr) for vr in vrs]
        ok = (self._valid(kind, vrs) and delta == 0
              and all(v.causality in ("parameter", "input") for v in variables)
              and not any(v.causality == "parameter" and self.state == STEP
                          for v in variables))
        twin_vrs = self._twin_vrs(vrs) if delta == 0 else None
        twin = ((f"set{TWIN_METHODS[kind]}", twin_vrs, values) if twin_vrs is not None
                else None)
        status = self.call("set", expected("set", self.state, ok), f"set{kind}", vrs, values,
                           twin=twin)[0]
        self._count_shapes("set", vrs, delta == 0, status)
        if status == OK:
            self.parameters_set |= any(v.causality == "parameter" for v in variables)
            if kind in ("Float64", "Boolean"):
                (self.reals if kind == "Float64" else self.booleans).update(
                    {vr: value for vr in vrs})

    def _count_shapes(self, function, vrs, right_size, status):
        """Count the calls with an array or time, with the right nValues or a wrong one."""
        for what, present in (("an array", any(self.model.count.get(vr, 1) > 1 for vr in vrs)),
                              ("time", 0 in vrs)):
            if present:
                size = "" if right_size else ", wrong nValues"
                self.found[(f"{function} with {what}{size}", NAMES[status])] += 1

    @precondition(lambda self: self.state in (INIT, STEP) and self.model.real_inputs)
    @rule(data=st.integers(0, 200), real=VALUES)
    def set_input(self, data, real):
        vr = self.model.real_inputs[data % len(self.model.real_inputs)]
        twin = ("setReal", self.model.twin_vr.get(vr, [vr]), [real])
        if self.call("set", {OK}, "setFloat64", [vr], [real], twin=twin)[0] == OK:
            self.reals[vr] = real

    @precondition(lambda self: self.state == STEP and self.model.real_inputs)
    @rule(data=st.integers(0, 200), bad=st.sampled_from([math.nan, math.inf, -math.inf]))
    def poison_input(self, data, bad):
        """A non-finite input, then a step: fmi3Discard, still Step Mode."""
        self.set_input(data, bad)
        self.do_step(0.0, self.first_step or H)

    # -- FMU state ---------------------------------------------------------------------------
    @precondition(lambda self: self.state != FREED)
    @rule()
    def get_state(self):
        _, handle = self.call("getFMUState", {OK}, "getFMUState", twin=("getFMUstate",))
        self.states.append((handle, self.twin_result, self.snapshot()))

    @precondition(lambda self: self.state != FREED and self.states)
    @rule(i=st.integers(0, 7))
    def set_state(self, i):
        handle, twin_handle, snap = self.states[i % len(self.states)]
        twin = ("setFMUstate", twin_handle) if twin_handle is not None else None
        self.call("setFMUState", {OK}, "setFMUState", handle, twin=twin)
        self.restore(snap)

    @precondition(lambda self: self.state != FREED and self.states)
    @rule(i=st.integers(0, 7), damage=st.sampled_from(["none", "cut", "flip", "pad", "empty"]),
          where=st.integers(0, 10**6))
    def deserialize_state(self, i, damage, where):
        handle, twin_handle, snap = self.states[i % len(self.states)]
        data = self._damaged(self.slave.fmu.serializeFMUState(handle), damage, where)
        twin = None
        if twin_handle is not None and self.twin is not None:
            twin = ("deSerializeFMUstate",
                    self._damaged(self.twin.fmu.serializeFMUstate(twin_handle), damage, where))
        status, state = self.call(f"deserializeFMUState {damage}",
                                  {OK} if damage == "none" else {ERROR},
                                  "deserializeFMUState", data, twin=twin)
        if self.twin_result is not None:
            self.twin.status("freeFMUstate", self.twin_result)
        if status == OK:
            assert self.slave.status("setFMUState", state) == OK, self.slave.messages[-3:]
            self.slave.status("freeFMUState", state)
            if self.twin is not None:
                self._retire_twin("a deserialized state (the twin keeps its own)")
            self.restore(snap)

    @staticmethod
    def _damaged(data, damage, where):
        data = bytearray(data)
        if damage == "cut":
            data = data[: where % len(data)]
        elif damage == "flip":
            data[where % len(data)] ^= 1 << (where % 8)
        elif damage == "pad":
            data += b"\0"
        elif damage == "empty":
            data = bytearray()
        return bytes(data)

    # -- after every call ---------------------------------------------------------------------
    @invariant()
    def outputs_finite_when_stepping(self):
        """Checklist item 12: no non-finite output, scalars and arrays alike."""
        if self.state in (STEP, TERMINATED) and self.slave is not None:
            values = self.slave.fmu.getFloat64(self.model.outputs, self.model.n_outputs)
            assert all(map(math.isfinite, values)), values

    def teardown(self):
        """After any sequence, a reset gives a fresh instance's run (checklist item 8)."""
        try:
            if self.slave is not None:
                assert self.slave.status("reset") == OK, self.slave.messages[-3:]
                assert self.model.fresh_run(self.slave) == self.model.fresh_run()
        finally:
            self._free_all()

    def _free_all(self):
        for handle, twin_handle, _ in self.states:
            if self.slave is not None:
                self.slave.status("freeFMUState", handle)
            if self.twin is not None and twin_handle is not None:
                self.twin.status("freeFMUstate", twin_handle)
        for s in (self.slave, self.twin):
            if s is not None:
                s.free()


def make_machine3(path, twin_path=None) -> type[Fmi3Fuzzer]:
    """A machine class for one FMI 3.0 native FMU (and, with ``twin_path``, the same
    model's native FMI 2.0 FMU driven beside it)."""
    model = Model3(path, twin_path)
    return type(f"Fuzz3{model.path.stem}", (Fmi3Fuzzer,),
                {"model": model, "found": collections.Counter()})
