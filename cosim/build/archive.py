"""Reading and rewriting an FMU archive (a zip) in one piece, for the build steps."""

from __future__ import annotations

import zipfile
from pathlib import Path


def read_archive(fmu_path: str | Path) -> dict[str, bytes]:
    """Every entry of the archive, in archive order."""
    with zipfile.ZipFile(fmu_path) as zf:
        return {info.filename: zf.read(info.filename) for info in zf.infolist()}


def write_archive(fmu_path: str | Path, entries: dict[str, bytes]) -> None:
    """Replace the archive by ``entries`` (deflated; binaries executable), atomically."""
    fmu_path = Path(fmu_path)
    tmp = fmu_path.with_suffix(".tmp")
    with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as zf:
        for name, data in entries.items():
            info = zipfile.ZipInfo(name)
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = 0o755 << 16 if name.endswith((".so", ".dll")) else 0o644 << 16
            zf.writestr(info, data)
    tmp.replace(fmu_path)
