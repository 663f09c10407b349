"""Packing an SSP archive: what :func:`cosim.interop.ssp.export_ssp` (the quarter car's
loop) and :func:`cosim.interop.vehicle_ssp.export_vehicle_ssp` (the full vehicle's) share.

The archive (a zip) holds ``SystemStructure.ssd`` and every staged FMU under
``resources/`` by its file name; it is written to ``NAME.ssp.part`` and renamed, so that a
failed export leaves no half-written ``.ssp``.
"""

from __future__ import annotations

import zipfile
from collections.abc import Callable
from pathlib import Path

from fmpy import read_model_description

from cosim.errors import ConfigurationError

__all__ = ["pack_ssp", "ssp_path"]


def ssp_path(path: str | Path) -> Path:
    """``path`` as a :class:`~pathlib.Path`, refused unless its name ends in ``.ssp``."""
    path = Path(path)
    if path.suffix != ".ssp":
        raise ConfigurationError(f"The SSP file name must end in .ssp, got {str(path)!r}.")
    return path


def pack_ssp(path: Path, staged: dict[str, Path],
             ssd_of: Callable[[dict, dict[str, str]], bytes]) -> Path:
    """Write the archive ``path`` of the FMUs ``staged`` (by component) and return it; the
    SSD is ``ssd_of(model_descriptions, sources)``, both by component (``sources``: each
    FMU's path in the archive, ``resources/<file name>``)."""
    mds = {comp: read_model_description(str(p)) for comp, p in staged.items()}
    sources = {comp: f"resources/{p.name}" for comp, p in staged.items()}
    ssd = ssd_of(mds, sources)
    path.parent.mkdir(parents=True, exist_ok=True)
    part = path.with_suffix(".ssp.part")
    with zipfile.ZipFile(part, "w", zipfile.ZIP_DEFLATED) as zf:
        zf.writestr("SystemStructure.ssd", ssd)
        for comp, p in staged.items():
            zf.write(p, sources[comp])
    part.replace(path)
    return path
