"""Direct FMI 3.0 calls into a native FMU through fmpy's ``FMU3Slave``, with every status
returned (not raised) and every log message kept: the FMI 3.0 twin of
:class:`support.native_fmi.NativeSlave`.

:class:`Model3` is what the FMI 3.0 fuzzer (:mod:`support.fmi3_fuzzer`) knows of an FMU.
The FMU is extracted once per path (:func:`support.native_fmi.unzipped`), so that a fuzzer
can make thousands of instances without unpacking the archive each time.
"""

from __future__ import annotations

import collections
import math

from fmpy.fmi1 import FMICallException
from fmpy.fmi3 import FMU3Slave

from support.first_step import parameter_starts
from support.fmi_fuzzer import bound
from support.native_fmi import model_description, pooled, release, unzipped

OK = 0
H = 1e-3
FRESH_STEPS = 5


class NativeSlave3:
    """One FMI 3.0 co-simulation instance of a native FMU; ``messages`` holds (status, text)
    of every log message it sent."""

    def __init__(self, fmu_path, name: str = "native3", logging_on: bool = True):
        md = model_description(fmu_path)
        self.md = md
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.messages: list[tuple[int, str]] = []
        self._pool = unzipped(fmu_path)
        self.fmu = pooled(self._pool, lambda: FMU3Slave(
            guid=md.guid, unzipDirectory=self._pool,
            modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name))
        self.fmu.instanceName = name

        def log(env, status, category, message):
            self.messages.append((status, message.decode("utf-8", "replace") if message else ""))

        self.fmu.instantiate(loggingOn=logging_on, logMessage=log)  # fmpy keeps the callback

    def call(self, method: str, *args):
        """``(status, result)`` of ``FMU3Slave.<method>(*args)``."""
        try:
            return 0, getattr(self.fmu, method)(*args)
        except FMICallException as exc:
            return exc.status, None

    def status(self, method: str, *args) -> int:
        return self.call(method, *args)[0]

    def errors(self) -> list[str]:
        return [text for status, text in self.messages if status >= 2]

    def free(self) -> None:
        if self.fmu is not None:
            self.fmu.fmi3FreeInstance(self.fmu.component)
            release(self._pool, self.fmu)  # the library stays loaded for the next instance
            self.fmu = None


class Model3:
    """What the machine knows of one FMI 3.0 FMU and its FMI 2.0 twin."""

    def __init__(self, path, twin_path=None):
        md = model_description(path)
        self.path, self.twin_path = path, twin_path
        self.variables = {v.valueReference: v for v in md.modelVariables}
        self.names = {vr: v.name for vr, v in self.variables.items()}
        self.starts = parameter_starts(md.modelVariables)
        self.count = {vr: int(v.dimensions[0].start) if v.dimensions else 1
                      for vr, v in self.variables.items()}
        self.by_type = collections.defaultdict(list)
        for v in md.modelVariables:
            self.by_type[v.type].append(v.valueReference)
        self.bad_vr = max(self.variables) + 1
        self.fixed_step = not md.coSimulation.canHandleVariableCommunicationStepSize
        self.real_inputs = [v.valueReference for v in md.modelVariables
                            if v.type == "Float64" and v.causality == "input"]
        self.outputs = [v.valueReference for v in md.modelVariables
                        if v.type == "Float64" and v.causality == "output"]
        self.n_outputs = sum(self.count[vr] for vr in self.outputs)
        self.ranges = {v.valueReference: (bound(v.min, -math.inf), bound(v.max, math.inf))
                       for v in md.modelVariables if v.causality == "parameter"
                       and v.type == "Float64"}
        self.twin_vr = {}  # FMI 3.0 value reference -> FMI 2.0 value references
        if twin_path is not None:
            md2 = model_description(twin_path)
            vr2 = {v.name: v.valueReference for v in md2.modelVariables}
            self.twin_bad_vr = max(vr2.values()) + 1
            for vr, v in self.variables.items():
                if v.name in vr2:
                    self.twin_vr[vr] = [vr2[v.name]]
                elif v.dimensions:
                    self.twin_vr[vr] = [vr2[f"{v.name}[{k}]"] for k in range(1, self.count[vr] + 1)]
        unzipped(path)
        self._fresh = None

    def fresh_run(self, slave=None) -> list[list[float]]:
        """The outputs of FRESH_STEPS steps from the start values: of a new instance (the
        reference, computed once) or of ``slave`` (already reset)."""
        if slave is None:
            if self._fresh is None:
                slave = NativeSlave3(self.path, "reference")
                try:
                    self._fresh = self.fresh_run(slave)
                finally:
                    slave.free()
            return self._fresh
        assert slave.status("enterInitializationMode", None, 0.0) == OK, slave.errors()
        assert slave.status("exitInitializationMode") == OK, slave.errors()
        rows = []
        for k in range(FRESH_STEPS):
            assert slave.status("doStep", k * H, H) == OK, slave.errors()
            rows.append(slave.fmu.getFloat64(self.outputs, self.n_outputs))
        return rows
