"""The master's loop in C, for FMUs that are not pythonfmu FMUs: the compiled
``native/block_loop.c`` (FMI 2.0 or FMI 3.0 FMUs, each called through its own version's
functions), and the C views of a port and a delay line it takes.

With native FMUs, a Python loop spends most of a step on its own lines and on ctypes'
conversions around the FMI calls, not in the FMUs. ``cosim_step_wired``
(:mod:`cosim.engine.wired_native`) runs those steps in C instead, on the same block array
and with the same arithmetic (the delay line's sums and products in C99 without
contraction), so the rows are the Python loop's bit for bit
(``tests/native/test_wired_native.py``).

The C is compiled once per version of its source, with the compiler of the native FMUs
(:func:`cosim.compiler.find_compiler`), into a folder of the temporary directory that only
this user may write, and loaded with ctypes. Where there is no compiler, the build fails,
or ``COSIM_NATIVE_LOOP=0`` is set, :func:`library` returns None and the Python loop runs,
as for pythonfmu FMUs.
"""

from __future__ import annotations

import ctypes
import functools
import hashlib
import logging
import os
import subprocess
import tempfile
from pathlib import Path

from cosim.compiler import find_compiler

logger = logging.getLogger(__name__)

SOURCE = Path(__file__).with_name("native") / "block_loop.c"
#: Flags of the build: C99 without contracting a*b + c into a fused multiply-add, so the
#: delay line rounds as Python does.
CFLAGS = ("-std=c99", "-O2", "-ffp-contract=off", "-fPIC", "-shared", "-Wall", "-Wextra",
          "-Werror")
#: Set to "0" to run the Python loop with every FMU.
SWITCH = "COSIM_NATIVE_LOOP"
#: Rows between two looks at the interrupt flag (Ctrl-C is seen within this many steps).
INTERRUPT_ROWS = 256


class _Port(ctypes.Structure):
    _fields_ = [("component", ctypes.c_void_p), ("set_real", ctypes.c_void_p),
                ("get_real", ctypes.c_void_p), ("do_step", ctypes.c_void_p),
                ("set_float64", ctypes.c_void_p), ("get_float64", ctypes.c_void_p),
                ("do_step3", ctypes.c_void_p),
                ("vr_in", ctypes.c_void_p), ("vr_out", ctypes.c_void_p),
                ("n_in", ctypes.c_size_t), ("n_out", ctypes.c_size_t),
                ("nv_in", ctypes.c_size_t), ("nv_out", ctypes.c_size_t)]


class _Line(ctypes.Structure):
    """A delay line in C (``Line`` of block_loop.c)."""

    _fields_ = [("samples", ctypes.POINTER(ctypes.c_double)),
                ("size", ctypes.c_long), ("head", ctypes.c_long), ("whole_steps", ctypes.c_long),
                ("fraction", ctypes.c_double), ("delay_h", ctypes.c_double),
                ("ramps", ctypes.c_int)]


def line_of(buffer) -> tuple[_Line, ctypes.Array]:
    """The C view of a :class:`~cosim.engine.delay.DelayBuffer`, its samples copied (the
    array returned with it must outlive the line)."""
    samples = (ctypes.c_double * buffer.size)(*buffer.snapshot()["samples"])
    return _Line(samples=samples, size=buffer.size, head=0, whole_steps=buffer.whole_steps,
                 fraction=buffer.fraction, delay_h=buffer.h,
                 ramps=int(buffer.force_ramps)), samples


def library() -> ctypes.CDLL | None:
    """The compiled ``block_loop.c``, or None (see the module docstring)."""
    if os.environ.get(SWITCH, "1") == "0":
        return None
    return _compiled()


@functools.lru_cache(maxsize=1)
def _compiled() -> ctypes.CDLL | None:
    source = SOURCE.read_bytes()
    digest = hashlib.sha256(source + " ".join(CFLAGS).encode()).hexdigest()[:16]
    folder = Path(tempfile.gettempdir()) / f"cosim-native-loop-{os.getuid()}"
    target = folder / f"block_loop-{digest}.so"
    folder.mkdir(mode=0o700, exist_ok=True)
    info = folder.stat()
    if info.st_uid != os.getuid() or info.st_mode & 0o022:  # a library others could replace
        logger.warning("%s is not this user's own folder: the loop runs in Python", folder)
        return None
    if not target.is_file():
        compiler = find_compiler()
        if compiler is None:
            logger.info("no C compiler: the loop runs in Python")
            return None
        partial = folder / f".{target.name}.{os.getpid()}"
        built = subprocess.run([*compiler, *CFLAGS, str(SOURCE), "-lm", "-o", str(partial)],
                               capture_output=True, text=True, check=False)
        if built.returncode != 0:
            logger.warning("compiling %s failed, the loop runs in Python: %s", SOURCE.name,
                           built.stderr.strip())
            partial.unlink(missing_ok=True)
            return None
        os.replace(partial, target)  # atomic: another process may build it at once
    return ctypes.CDLL(str(target))


def _port(port) -> _Port:
    """The C loop's view of a :class:`~cosim.engine.fmu_instance.RealPort`: its FMI 2.0
    or its FMI 3.0 functions (the others NULL)."""
    functions = [ctypes.cast(f, ctypes.c_void_p).value for f in port.c_functions]
    fmi2, fmi3 = (functions, [None] * 3) if port.fmi_version == 2 else ([None] * 3, functions)
    return _Port(port.component.value, *fmi2, *fmi3, port.vr_in.value, port.vr_out.value,
                 port.n_in.value, port.n_out.value, port.n_values_in.value,
                 port.n_values_out.value)
