"""A standalone FMU: one that loads in a C host with no environment variable (Linux).

A pythonfmu FMU's binary calls the Python C API but does not link libpython.
:func:`make_standalone` (needs ``cc`` and ``patchelf``) patches the binary to need
libpython and a ten-line helper library whose constructor re-opens the already-loaded
libpython with ``RTLD_GLOBAL`` (a plain ``DT_NEEDED`` entry is not enough: extension
modules then fail with ``undefined symbol: PyFloat_Type``). The FMU is then tied to this
installation's libpython; it still runs in Python hosts.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import sysconfig
import tempfile
import zipfile
from pathlib import Path

from cosim.build.archive import read_archive, write_archive
from cosim.build.host_paths import model_identifier
from cosim.errors import CosimError

#: Name of the helper library that promotes libpython to the global scope.
PYGLOBAL_LIBRARY = "libftsc_pyglobal.so"

_PYGLOBAL_SOURCE = r"""
/* Added by cosim.build.standalone.make_standalone. The FMU binary needs libpython (DT_NEEDED),
 * but a library loaded as a dependency of a dlopen(RTLD_LOCAL)'ed FMU is not in the global
 * scope, and Python's extension modules (math, numpy) resolve PyFloat_Type & co. there.
 * Re-opening it with RTLD_NOLOAD | RTLD_GLOBAL promotes the copy already loaded. */
#include <dlfcn.h>
__attribute__((constructor)) static void ftsc_promote_libpython(void) {
    dlopen("@SONAME@", RTLD_NOW | RTLD_NOLOAD | RTLD_GLOBAL);
}
"""


def libpython_path() -> Path | None:
    """The shared libpython of the running interpreter, or None (a static build)."""
    if not sysconfig.get_config_var("Py_ENABLE_SHARED"):
        return None
    name = sysconfig.get_config_var("INSTSONAME") or sysconfig.get_config_var("LDLIBRARY")
    for folder in (sysconfig.get_config_var("LIBDIR"), Path(sys.base_prefix) / "lib"):
        if folder and (Path(folder) / name).exists():
            return Path(folder) / name
    return None


def is_standalone(fmu_path: str | Path) -> bool:
    with zipfile.ZipFile(fmu_path) as zf:
        return f"binaries/linux64/{PYGLOBAL_LIBRARY}" in zf.namelist()


def standalone_tools() -> str | None:
    """None if :func:`make_standalone` can run here, else what is missing."""
    missing = [tool for tool in ("cc", "patchelf") if shutil.which(tool) is None]
    if missing:
        return f"{' and '.join(missing)} not found (apt-get install {' '.join(missing)})"
    if libpython_path() is None:
        return "this Python has no shared libpython"
    return None


def make_standalone(fmu_path: str | Path) -> Path:
    """Make the FMU load in a C host with no environment variable (Linux, optional).

    Compiles :data:`PYGLOBAL_LIBRARY` into ``binaries/linux64/`` and patches the FMU's
    binary to need libpython and that helper, with an rpath of ``$ORIGIN`` and this
    Python's ``lib/`` folder. Ties the FMU to this installation's libpython.
    """
    fmu_path = Path(fmu_path)
    why = standalone_tools()
    if why:
        raise CosimError(f"Cannot make {fmu_path.name} standalone: {why}.")
    model = model_identifier(fmu_path)
    lib = libpython_path()
    entries = read_archive(fmu_path)
    binary = f"binaries/linux64/{model}.so"
    with tempfile.TemporaryDirectory(prefix="ftsc_standalone_") as tmp:
        tmp = Path(tmp)
        src = tmp / "pyglobal.c"
        src.write_text(_PYGLOBAL_SOURCE.replace("@SONAME@", lib.name))
        helper = tmp / PYGLOBAL_LIBRARY
        _run(["cc", "-shared", "-fPIC", "-O2", "-o", str(helper), str(src), "-ldl"])
        so = tmp / f"{model}.so"
        so.write_bytes(entries[binary])
        _run(["patchelf", "--add-needed", PYGLOBAL_LIBRARY, str(so)])
        _run(["patchelf", "--add-needed", lib.name, str(so)])
        _run(["patchelf", "--set-rpath", f"$ORIGIN:{lib.parent}", str(so)])
        entries[binary] = so.read_bytes()
        entries[f"binaries/linux64/{PYGLOBAL_LIBRARY}"] = helper.read_bytes()
    write_archive(fmu_path, entries)
    return fmu_path


def _run(cmd: list[str]) -> None:
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise CosimError(f"{' '.join(cmd)} failed ({proc.returncode}): {proc.stderr.strip()}")
