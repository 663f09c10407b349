r"""Build-time fix of pythonfmu 0.7.0's native library: no touch of freed memory at exit.

The bug
-------
Every pythonfmu FMU ships the same C++ library (``binaries/linux64/<id>.so``). It keeps
the embedded interpreter's owner in a namespace-scope ``std::shared_ptr<PyState>`` and
has an ``__attribute__((destructor))`` function, ``onLibraryUnload``, that assigns
``nullptr`` to it. The ELF runs that function from its *fini array*
(``[__do_global_dtors_aux, onLibraryUnload]``, run in reverse order). The
``shared_ptr``'s own static destructor, however, is registered with ``__cxa_atexit`` when
the library is loaded. At process exit glibc runs the ``atexit`` handlers first (the
static destructor frees the ``PyState`` control block) and the fini arrays afterwards,
so ``onLibraryUnload`` then writes through the destroyed ``shared_ptr``: valgrind's
"Invalid read of size 4 at finalizePythonInterpreter", a block freed by
``__run_exit_handlers``; with several FMUs in one process the freed block is released
twice and glibc sometimes aborts ("corrupted double-linked list"). The library is never
unloaded before exit (its ``PyState`` thread keeps it mapped), so every host hits it.

The fix
-------
``onLibraryUnload`` is redundant on Linux: whenever it could run, the static destructor
does the same job -- at exit from the ``atexit`` handlers, and at an unload (``dlclose``)
from ``__do_global_dtors_aux``, the fini array's first entry, which calls
``__cxa_finalize`` for the library. :func:`patch_exit_handler` therefore shortens the
fini array to that first entry by rewriting one number, ``DT_FINI_ARRAYSZ``, from 16 to 8
bytes in the library's dynamic section. Nothing else changes: the ``PyState`` is still
destroyed exactly once (a C host that started Python through the FMU still finalises
its interpreter, in the ``PyState`` thread, before it exits), and the code of the
library is untouched. Before writing, the patch checks that the library is the one it
was made for: a fini array of two entries, the first ``__do_global_dtors_aux``, the
second ``onLibraryUnload``; any other layout is refused with the reason, so a new
pythonfmu release cannot be patched blindly. A library already patched is left as it
is. The Windows DLL (``binaries/win64``) runs the same function from ``DllMain`` before
its static destructors and is not patched (and not tested here).
"""

from __future__ import annotations

import io
import struct

from elftools.elf.elffile import ELFFile

from cosim.errors import CosimError

#: What the fini array of pythonfmu 0.7.0's library holds, in order.
EXPECTED_FINI = ("__do_global_dtors_aux", "_ZN12_GLOBAL__N_115onLibraryUnloadEv")
#: Size of one fini-array entry (a 64-bit function pointer).
POINTER_SIZE = 8


class ExitFixError(CosimError):
    """The native library does not have the layout the exit fix was made for."""


def _symbol_names_by_address(elf: ELFFile) -> dict[int, list[str]]:
    symtab = elf.get_section_by_name(".symtab")
    if symtab is None:
        raise ExitFixError("the library has no symbol table, so its fini array cannot be "
                           "checked")
    names: dict[int, list[str]] = {}
    for sym in symtab.iter_symbols():
        if sym["st_info"]["type"] == "STT_FUNC":
            names.setdefault(sym["st_value"], []).append(sym.name)
    return names


def _relative_targets(elf: ELFFile) -> dict[int, int]:
    """``{address: target}`` of the R_X86_64_RELATIVE relocations (the fini array's)."""
    rela = elf.get_section_by_name(".rela.dyn")
    if rela is None:
        raise ExitFixError("the library has no .rela.dyn section")
    return {r["r_offset"]: r["r_addend"] for r in rela.iter_relocations()
            if r["r_info_type"] == 8}  # R_X86_64_RELATIVE


def fini_array(data: bytes) -> tuple[list[str], int]:
    """The functions of the library's fini array, in array order, and the file offset
    of the ``DT_FINI_ARRAYSZ`` value."""
    elf = ELFFile(io.BytesIO(data))
    if elf.header["e_machine"] != "EM_X86_64" or elf.elfclass != 64:
        raise ExitFixError(f"the library is not an x86-64 ELF ({elf.header['e_machine']})")
    dynamic = elf.get_section_by_name(".dynamic")
    if dynamic is None:
        raise ExitFixError("the library has no dynamic section")
    address = size = size_offset = None
    for index, tag in enumerate(dynamic.iter_tags()):
        if tag.entry.d_tag == "DT_FINI_ARRAY":
            address = tag.entry.d_val
        elif tag.entry.d_tag == "DT_FINI_ARRAYSZ":
            size = tag.entry.d_val
            # Elf64_Dyn is {d_tag, d_val}, 8 bytes each.
            size_offset = dynamic.header["sh_offset"] + index * dynamic.header["sh_entsize"] + 8
    if address is None or size is None:
        raise ExitFixError("the library has no fini array")
    names = _symbol_names_by_address(elf)
    targets = _relative_targets(elf)
    functions = []
    for slot in range(size // POINTER_SIZE):
        target = targets.get(address + slot * POINTER_SIZE)
        candidates = names.get(target, []) if target is not None else []
        functions.append(candidates[0] if candidates else f"<unknown {target!r}>")
    return functions, size_offset


def patch_exit_handler(data: bytes, name: str = "library") -> bytes:
    """``data`` (a pythonfmu 0.7.0 library) with ``onLibraryUnload`` dropped from its fini
    array (see the module docstring); a library already patched is returned unchanged."""
    try:
        functions, size_offset = fini_array(data)
    except ExitFixError as exc:
        raise ExitFixError(f"Cannot apply the exit fix to {name}: {exc}.") from None
    if tuple(functions) == EXPECTED_FINI[:1]:
        return data
    if tuple(functions) != EXPECTED_FINI:
        raise ExitFixError(
            f"Cannot apply the exit fix to {name}: its fini array holds {functions}, not "
            f"{list(EXPECTED_FINI)} as in pythonfmu 0.7.0's library; the fix was made for that "
            f"library only.")
    patched = bytearray(data)
    struct.pack_into("<Q", patched, size_offset, POINTER_SIZE)
    patched = bytes(patched)
    if tuple(fini_array(patched)[0]) != EXPECTED_FINI[:1]:  # pragma: no cover - a self-check
        raise ExitFixError(f"The exit fix did not take effect on {name}.")
    return patched
