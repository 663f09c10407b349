"""Small readers of the three binary formats the native FMUs ship in, enough to say what a
binary is and what it exports, with no tool of the target platform (pyelftools has no
Mach-O or PE reader; nothing here runs a macOS binary).

* :func:`kind`: the format and machine of a binary from its header;
* :func:`macho_exports` / :func:`macho_dylibs`: the external defined symbols (LC_SYMTAB) and
  the libraries (LC_LOAD_DYLIB) of a 64-bit little-endian Mach-O file;
* :func:`header_functions`: the function names an FMI header declares.
"""

from __future__ import annotations

import re
import struct
from pathlib import Path

MH_MAGIC_64 = 0xFEEDFACF
MH_DYLIB = 6
LC_SYMTAB = 0x2
LC_LOAD_DYLIB = 0xC
N_EXT, N_TYPE, N_SECT = 0x01, 0x0E, 0x0E
MACHO_CPU = {0x01000007: "x86_64", 0x0100000C: "arm64"}
ELF_MACHINE = {62: "x86_64", 183: "aarch64"}
PE_MACHINE = {0x8664: "x86_64", 0xAA64: "arm64"}


def kind(data: bytes) -> tuple[str, str]:
    """``(format, machine)`` of a binary: ``("ELF", "x86_64")``, ``("PE32+ DLL", ...)``,
    ``("Mach-O dylib", ...)``; ValueError for anything else."""
    if data[:4] == b"\x7fELF":
        if data[4] != 2 or data[5] != 1 or struct.unpack_from("<H", data, 16)[0] != 3:
            raise ValueError("an ELF file, but not a 64-bit little-endian shared object")
        return "ELF", ELF_MACHINE.get(struct.unpack_from("<H", data, 18)[0], "?")
    if data[:2] == b"MZ":
        pe = struct.unpack_from("<I", data, 0x3C)[0]
        if data[pe:pe + 4] != b"PE\0\0":
            raise ValueError("an MZ file without a PE header")
        machine, _, _, _, _, opt_size, flags = struct.unpack_from("<HHIIIHH", data, pe + 4)
        magic = struct.unpack_from("<H", data, pe + 24)[0]
        if magic != 0x20B or not flags & 0x2000 or opt_size == 0:
            raise ValueError("a PE file, but not a PE32+ DLL")
        return "PE32+ DLL", PE_MACHINE.get(machine, "?")
    magic, cpu, _, filetype = struct.unpack_from("<IiiI", data, 0)
    if magic == MH_MAGIC_64:
        if filetype != MH_DYLIB:
            raise ValueError(f"a Mach-O file of type {filetype}, not a dylib")
        return "Mach-O dylib", MACHO_CPU.get(cpu & 0xFFFFFFFF, "?")
    raise ValueError(f"not ELF, PE or Mach-O (starts {data[:8].hex()})")


def _load_commands(data: bytes):
    magic, _, _, _, ncmds, _, _, _ = struct.unpack_from("<IiiIIIII", data, 0)
    if magic != MH_MAGIC_64:
        raise ValueError("not a 64-bit little-endian Mach-O file")
    offset = 32
    for _ in range(ncmds):
        cmd, size = struct.unpack_from("<II", data, offset)
        yield cmd, offset
        offset += size


def macho_exports(data: bytes) -> set[str]:
    """Names of the external symbols defined in a section (the exported ones), without
    the leading underscore of C names."""
    names = set()
    for cmd, offset in _load_commands(data):
        if cmd != LC_SYMTAB:
            continue
        symoff, nsyms, stroff, _ = struct.unpack_from("<IIII", data, offset + 8)
        for i in range(nsyms):
            strx, n_type, _, _, _ = struct.unpack_from("<IBBHQ", data, symoff + 16 * i)
            if n_type & N_EXT and n_type & N_TYPE == N_SECT:
                end = data.index(b"\0", stroff + strx)
                name = data[stroff + strx:end].decode()
                names.add(name[1:] if name.startswith("_") else name)
    return names


def macho_dylibs(data: bytes) -> list[str]:
    """The install names of the libraries a Mach-O file loads."""
    libs = []
    for cmd, offset in _load_commands(data):
        if cmd == LC_LOAD_DYLIB:
            name_offset = struct.unpack_from("<I", data, offset + 8)[0]
            end = data.index(b"\0", offset + name_offset)
            libs.append(data[offset + name_offset:end].decode())
    return libs


def header_functions(header: Path, prefix: str) -> list[str]:
    """The functions an FMI header declares (its ``#define fmiXName fmiXFullName(...)``
    lines), e.g. ``prefix="fmi2"``."""
    pattern = rf"#define\s+({prefix}\w+)\s+{prefix}FullName\("
    return re.findall(pattern, header.read_text())
