"""Building the full-vehicle ride plant FMU (``VehicleRidePlant``, :mod:`fmu_vehicle`), in
either flavour.

It is built by :func:`build_vehicle_fmu` alone, not by :func:`cosim.build.build_all` or
:func:`cosim.build.native.build_native_all`: the master, the sweep, the SSP export and the
cross-checks take every entry of :data:`cosim.build.FMU_SOURCES` and
:data:`cosim.build.native.NATIVE_MODELS` as part of the quarter-car loop, which the vehicle
is not (yet). The Python FMU is finished like the others
(:func:`cosim.build.build_script`); the native one is built by
:func:`cosim.build.native.build_native_fmu` from ``fmu_vehicle/native`` and the shared
layer, with the model description of the same Variable table.
"""

from __future__ import annotations

import importlib
from pathlib import Path

from cosim.build.fmus import _source, build_script
from cosim.build.native import NativeModel, build_native_fmu
from cosim.build.native_fmi3 import build_native3_fmu
from cosim.errors import ConfigurationError

__all__ = ["VEHICLE_NATIVE", "VEHICLE_SOURCES", "build_vehicle_fmu"]

#: The vehicle's FMUs; like the quarter-car plant it sub-steps to any communication step.
VEHICLE_SOURCES = {
    "VehicleRidePlant": _source("VehicleRidePlant", "fmu_vehicle.vehicle_ride_plant_slave",
                                "fmu_vehicle", variable_step=True),
}

#: The native flavour: the equations in ``fmu_vehicle/native/vehicle_ride.c``, the glue to
#: the shared FMI 2.0 layer in ``vehicle_ride_plant_fmu.c``.
VEHICLE_NATIVE = NativeModel("VehicleRidePlant", ("fmu_vehicle/native",),
                             VEHICLE_SOURCES["VehicleRidePlant"])

#: The flavours :func:`build_vehicle_fmu` builds, and the default folder of each.
FLAVOURS = {"python": "build/fmus", "native": "build/fmus/native"}


def build_vehicle_fmu(out_dir: str | Path | None = None, flavour: str = "python",
                      extra_flags: tuple[str, ...] = (), fmi: int = 2) -> Path:
    """Build ``VehicleRidePlant.fmu`` of ``flavour`` (``"python"``: pythonfmu, or
    ``"native"``: C99) into ``out_dir`` (default ``build/fmus``, or ``build/fmus/native``)
    from the installed sources; return its path.

    ``extra_flags`` are added to the C compiler's (a sanitizer build); native only.
    ``fmi`` 3 builds the native FMI 3.0 variant (default folder ``build/fmus/native-fmi3``),
    from the same C core through the FMI 3.0 wrapper, as for the quarter car's FMUs.
    """
    if flavour not in FLAVOURS:
        raise ConfigurationError(f"flavour = {flavour!r}: the vehicle FMU is built as one of "
                                 f"{', '.join(FLAVOURS)}.")
    if fmi not in (2, 3) or (fmi == 3 and flavour != "native"):
        raise ConfigurationError(f"fmi = {fmi!r}: the vehicle FMU is FMI 2 in both flavours "
                                 f"or FMI 3 in the native one (flavour = {flavour!r}).")
    if fmi == 3:
        return build_native3_fmu(VEHICLE_NATIVE, out_dir or "build/fmus/native-fmi3",
                                 extra_flags=extra_flags)
    out_dir = FLAVOURS[flavour] if out_dir is None else out_dir
    if flavour == "native":
        return build_native_fmu(VEHICLE_NATIVE, out_dir, extra_flags=extra_flags)
    if extra_flags:
        raise ConfigurationError(f"extra_flags = {extra_flags!r} are compiler flags; the "
                                 f"Python flavour is not compiled.")
    source = VEHICLE_SOURCES["VehicleRidePlant"]
    module = importlib.import_module(source.module)
    return build_script(Path(module.__file__).resolve(), module.VehicleRidePlant, source,
                        out_dir)
