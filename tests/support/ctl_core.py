"""The C controller core (fmu_controller/native) built from source and loaded with ctypes.

:func:`build_core` compiles every ``fmu_controller/native/*.c`` into a shared library;
:class:`CCore` is one instance of it, :class:`PyCore` the Python reference driven the same
way (the slave ``SuspensionController`` instantiated directly, without FMI), so that a test
feeds both the same parameters and measurements.

The ctypes mirror of ``CtlParams`` is read from ``controller.h`` itself (field types and
names in order), so the header is the one description of the struct.
"""

from __future__ import annotations

import ctypes
import os
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np

from fmu_controller.suspension_controller_slave import SuspensionController
from support.paths import REPO

NATIVE = REPO / "fmu_controller" / "native"
HEADER = NATIVE / "controller.h"
STRICT_FLAGS = ("-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-O2")
SANITIZE_FLAGS = ("-fsanitize=address,undefined", "-fno-omit-frame-pointer",
                  "-fno-sanitize-recover=undefined")
OK, DISCARD, ERROR = 0, 1, 2


def header_constant(name: str) -> int:
    """The value of ``#define name <int>`` (or an expression of earlier ones) in the header."""
    text = HEADER.read_text()
    defines = dict(re.findall(r"^#define (\w+) (.+?)(?:\s*/\*.*)?$", text, re.MULTILINE))
    expression = defines[name]
    for other, value in defines.items():
        expression = re.sub(rf"\b{other}\b", f"({value})", expression)
    expression = re.sub(r"(\d+)u\b", r"\1", expression)
    return int(eval(expression, {}))  # integers, + and parentheses only


def params_fields() -> list[tuple[str, str]]:
    """``(C type, name)`` of every CtlParams field, in the header's order."""
    body = re.search(r"typedef struct CtlParams \{(.*?)\} CtlParams;", HEADER.read_text(),
                     re.DOTALL).group(1)
    body = re.sub(r"/\*.*?\*/", "", body, flags=re.DOTALL)
    return re.findall(r"^\s*(double|int|char)\s+(\w+)(?:\[\w+\])?;", body, re.MULTILINE)


def _params_struct() -> type[ctypes.Structure]:
    text_size = header_constant("CTL_TEXT_SIZE")
    types = {"double": ctypes.c_double, "int": ctypes.c_int, "char": ctypes.c_char * text_size}
    return type("CtlParams", (ctypes.Structure,),
                {"_fields_": [(name, types[t]) for t, name in params_fields()]})


CtlParams = _params_struct()


class ParamField(ctypes.Structure):
    """``CtlParamField``: name, type (CTL_REAL, CTL_INTEGER, CTL_BOOLEAN, CTL_STRING = 0..3)
    and offset of one field of CtlParams."""

    _fields_ = [("name", ctypes.c_char_p), ("type", ctypes.c_int), ("offset", ctypes.c_size_t)]
REPORT = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_char_p)
N_OUTPUTS = header_constant("CTL_N_OUTPUTS")


def find_compiler() -> str | None:
    """The C compiler to use: ``$CC``, else ``cc``, ``gcc`` or ``clang`` on the PATH."""
    for candidate in (os.environ.get("CC"), "cc", "gcc", "clang"):
        if candidate and shutil.which(candidate):
            return shutil.which(candidate)
    return None


def build_core(out_dir: Path, extra_flags: tuple[str, ...] = (), compiler: str | None = None,
               name: str = "libctlcore.so") -> Path:
    """Compile the core into ``out_dir/name`` with the strict flags; returns its path."""
    compiler = compiler or find_compiler()
    if compiler is None:
        raise FileNotFoundError("No C compiler (cc, gcc, clang or $CC) is on the PATH.")
    sources = sorted(str(p) for p in NATIVE.glob("*.c"))
    out = Path(out_dir) / name
    command = [compiler, *STRICT_FLAGS, *extra_flags, "-fPIC", "-shared", *sources, "-o",
               str(out), "-lm"]
    subprocess.run(command, check=True, capture_output=True, text=True)
    return out


def library(tmp_path_factory) -> ctypes.CDLL:
    """The core for a test module's fixture: built into a temporary folder from source, or
    the library named by $CTL_CORE_LIB (the sanitizer run); skips without a compiler."""
    import pytest

    prebuilt = os.environ.get("CTL_CORE_LIB")
    if prebuilt:
        return load(Path(prebuilt))
    if find_compiler() is None:
        pytest.skip("no C compiler (cc, gcc, clang or $CC) to build the C controller core")
    return load(build_core(tmp_path_factory.mktemp("ctlcore")))


def load(path: Path) -> ctypes.CDLL:
    """Load the library and declare the signatures of controller.h."""
    lib = ctypes.CDLL(str(path))
    vp, d, sz, P = ctypes.c_void_p, ctypes.c_double, ctypes.c_size_t, ctypes.POINTER(CtlParams)
    dp = ctypes.POINTER(ctypes.c_double)
    for name, res, args in (
            ("ctl_params_default", None, [P]),
            ("ctl_param_field", ctypes.POINTER(ParamField), [sz]),
            ("ctl_params_set_text", ctypes.c_int, [P, ctypes.c_char_p, ctypes.c_char_p]),
            ("ctl_params_check", ctypes.c_int, [P, REPORT, vp]),
            ("ctl_params_n_rules", sz, [P]),
            ("ctl_create", vp, [P, vp, vp, REPORT, vp]),
            ("ctl_free", None, [vp]), ("ctl_reset", None, [vp]),
            ("ctl_n_rules", sz, [vp]), ("ctl_step_size", d, [vp]),
            ("ctl_step", ctypes.c_int, [vp, d, d, d, d]),
            ("ctl_message", ctypes.c_char_p, [vp]),
            ("ctl_outputs", None, [vp, dp]), ("ctl_weights", None, [vp, dp]),
            ("ctl_output_name", ctypes.c_char_p, [sz]),
            ("ctl_state_size", sz, [vp]),
            ("ctl_state_save", sz, [vp, ctypes.c_char_p, sz]),
            ("ctl_state_load", ctypes.c_int, [vp, ctypes.c_char_p, sz])):
        function = getattr(lib, name)
        function.restype, function.argtypes = res, args
    return lib


def c_params(lib: ctypes.CDLL, values: dict) -> CtlParams:
    """CtlParams from the start values with ``values`` (Variable-table names) applied."""
    p = CtlParams()
    lib.ctl_params_default(ctypes.byref(p))
    kinds = {name: t for t, name in params_fields()}
    for name, value in values.items():
        if kinds[name] == "char":
            lib.ctl_params_set_text(ctypes.byref(p), name.encode(), str(value).encode())
        elif kinds[name] == "int":
            setattr(p, name, int(value))
        else:
            setattr(p, name, float(value))
    return p


def c_problems(lib: ctypes.CDLL, values: dict) -> list[str]:
    """The sentences ctl_params_check reports for ``values``; checks the count it returns."""
    messages: list[str] = []
    report = REPORT(lambda ctx, message: messages.append(message.decode()))
    count = lib.ctl_params_check(ctypes.byref(c_params(lib, values)), report, None)
    assert count == len(messages)
    return messages


class CCore:
    """One C instance for the parameters ``values`` (names of the Variable table)."""

    def __init__(self, lib: ctypes.CDLL, values: dict):
        self.lib = lib
        self.problems: list[str] = []
        self._report = REPORT(lambda ctx, message: self.problems.append(message.decode()))
        self.handle = lib.ctl_create(ctypes.byref(c_params(lib, values)), None, None,
                                     self._report, None)
        if not self.handle:
            raise ValueError(" ".join(self.problems))
        self._out = (ctypes.c_double * N_OUTPUTS)()

    def close(self) -> None:
        if self.handle:
            self.lib.ctl_free(self.handle)
            self.handle = None

    def __del__(self):
        self.close()

    def step(self, x1: float, x2: float, x2dot: float, h: float) -> int:
        return self.lib.ctl_step(self.handle, x1, x2, x2dot, h)

    def outputs(self) -> np.ndarray:
        self.lib.ctl_outputs(self.handle, self._out)
        return np.array(self._out)

    def message(self) -> str:
        return self.lib.ctl_message(self.handle).decode()

    def save(self) -> bytes:
        size = self.lib.ctl_state_size(self.handle)
        buf = ctypes.create_string_buffer(size)
        assert self.lib.ctl_state_save(self.handle, buf, size) == size
        return buf.raw

    def load(self, state: bytes) -> int:
        return self.lib.ctl_state_load(self.handle, state, len(state))


class PyCore:
    """The Python slave, driven directly: parameters set, initialised, stepped."""

    def __init__(self, values: dict, start_time: float = 0.0):
        self.slave = SuspensionController(instance_name="reference")
        for name, value in values.items():
            setattr(self.slave, name, value)
        self.slave._start_time = start_time
        self.slave.initialize()
        self.time = start_time

    def step(self, x1: float, x2: float, x2dot: float, h: float) -> bool:
        self.slave.body_displacement, self.slave.body_velocity = x1, x2
        self.slave.body_acceleration = x2dot
        ok = self.slave.step(self.time, h)
        self.time += h
        return ok

    def outputs(self) -> np.ndarray:
        s = self.slave
        return np.array([s.actuator_force, s.actuator_force_rate, s.S, s.r, s.e_u,
                         s.regression_target, s.W_norm, s.O_norm, s.lambda_min_H,
                         *s._weights])
