"""The controllers available by name: passive, and the controller FMU under each law.

=========  ==============================================================
name       controller
=========  ==============================================================
passive    no actuator force (U = 0)
ft         the paper's controller: finite-time adaptive law (31)-(32)
emod       the same controller with e-modification, Gamma (Phi r - nu |r| W_hat)
sigma      sigma-modification, Gamma (Phi r - sigma_m W_hat)
gradient   plain gradient law, Gamma Phi r
frozen     no adaptation, W_hat = W_hat(0)
nocomp     the ft controller without delay compensation (e_u = 0 in (15))
=========  ==============================================================

Every FMU controller takes the paper's section IV defaults; its nominal delay
``tau_nominal`` follows the experiment's input delay unless given.
"""

from __future__ import annotations

from pathlib import Path

from cosim.engine.experiment import ControllerFMU, ForceCommand
from cosim.errors import ConfigurationError

CONTROLLER_PRESETS: dict[str, dict | None] = {
    "passive": None,
    "ft": {"law": "ft"},
    "emod": {"law": "emod"},
    "sigma": {"law": "sigma"},
    "gradient": {"law": "gradient"},
    "frozen": {"law": "frozen"},
    "nocomp": {"law": "ft", "delay_compensation": False},
}


#: Controller outputs recorded by default: every diagnostic except the individual weights.
SCALAR_DIAGNOSTICS = ["actuator_force_rate", "S", "r", "e_u", "regression_target", "W_norm",
                      "O_norm", "lambda_min_H"]


#: The FMU a controller of the presets runs in.
CONTROLLER_FMU = "SuspensionController"


def controller_fmu_name(name: str) -> str | None:
    """The model identifier of the FMU the controller ``name`` runs in (None: passive)."""
    return None if CONTROLLER_PRESETS.get(name) is None else CONTROLLER_FMU


def preset_conflicts(name: str, parameters: dict) -> list[str]:
    """Settings that contradict what the controller ``name`` is (``--controller emod
    --set law=ft``): each a full sentence."""
    preset = CONTROLLER_PRESETS.get(name) or {}
    return [f"The controller {name} sets {key} = {preset[key]!r}; the setting {key} = "
            f"{value!r} contradicts it (choose the controller instead)."
            for key, value in parameters.items() if key in preset and value != preset[key]]


def make_controller(name: str, controller_fmu: str | Path | None, delay: float,
                    parameters: dict | None = None) -> ControllerFMU | ForceCommand:
    """The controller ``name`` with the experiment's delay as nominal delay.

    ``parameters`` override FMU parameters (``{"Gamma": 80.0, "tau_nominal": 0.03}``).
    """
    if name not in CONTROLLER_PRESETS:
        raise ConfigurationError(f"Unknown controller {name!r}; use one of "
                                 f"{', '.join(CONTROLLER_PRESETS)}.")
    preset = CONTROLLER_PRESETS[name]
    if preset is None:
        if parameters:
            raise ConfigurationError(f"The passive controller takes no parameters, got "
                                     f"{sorted(parameters)}.")
        return ForceCommand.passive()
    if controller_fmu is None:
        raise ConfigurationError(f"The {name} controller needs the {CONTROLLER_FMU} FMU.")
    conflicts = preset_conflicts(name, parameters or {})
    if conflicts:
        raise ConfigurationError(" ".join(conflicts))
    values = {"tau_nominal": delay, **preset, **(parameters or {})}
    controller = ControllerFMU(Path(controller_fmu), values)
    controller.name = name
    return controller
