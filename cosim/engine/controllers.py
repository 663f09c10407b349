"""The controllers available by name: passive, the paper's controller FMU under each law,
and the baselines of the ``BaselineController`` FMU.

=============  ================================================================
name           controller
=============  ================================================================
passive        no actuator force (U = 0)
ft             the paper's controller: finite-time adaptive law (31)-(32)
emod           the same controller with e-modification, Gamma (Phi r - nu |r| W_hat)
sigma          sigma-modification, Gamma (Phi r - sigma_m W_hat)
gradient       plain gradient law, Gamma Phi r
frozen         no adaptation, W_hat = W_hat(0)
nocomp         the ft controller without delay compensation (e_u = 0 in (15))
skyhook        U = -c_sky x2
groundhook     U = c_ground x4
hybrid         U = -alpha c_sky x2 + (1 - alpha) c_ground x4
lqr            full-state LQR, U = -K xi, acting on the state predicted over the delay
lqr-nopredict  the same LQR acting on the measured state
=============  ================================================================

Every FMU controller takes its FMU's defaults (the paper's section IV values; for the
baselines the gains of ``fmu_baseline/README.md``); its nominal delay ``tau_nominal``
follows the experiment's input delay unless given. The LQR gain is designed with
``control.lqr`` (:mod:`cosim.engine.lqr`) for the controller's nominal model and the
weights, which the settings ``lqr_q_acceleration``, ``lqr_q_stroke``, ``lqr_q_tire`` and
``lqr_r_force`` change; giving the gain itself (``k_stroke`` ...) instead uses it as it is.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

from cosim.engine.experiment import ControllerFMU, ForceCommand
from cosim.engine.lqr import LQR_SETTINGS, LqrWeights, design_lqr
from cosim.errors import ConfigurationError
from fmu_baseline.parameters import GAIN_NAMES, BaselineParameters

#: The FMU parameters of each controller (None: passive, no FMU).
CONTROLLER_PRESETS: dict[str, dict | None] = {
    "passive": None,
    "ft": {"law": "ft"},
    "emod": {"law": "emod"},
    "sigma": {"law": "sigma"},
    "gradient": {"law": "gradient"},
    "frozen": {"law": "frozen"},
    "nocomp": {"law": "ft", "delay_compensation": False},
    "skyhook": {"law": "skyhook", "predictor": False},
    "groundhook": {"law": "groundhook", "predictor": False},
    "hybrid": {"law": "hybrid", "predictor": False},
    "lqr": {"law": "lqr", "predictor": True},
    "lqr-nopredict": {"law": "lqr", "predictor": False},
}

#: The controllers of the BaselineController FMU; the others (but passive) are the paper's.
BASELINES = ("skyhook", "groundhook", "hybrid", "lqr", "lqr-nopredict")

#: Controller outputs recorded by default: every diagnostic except the individual weights
#: (the paper's controller), or every diagnostic (the baselines).
SCALAR_DIAGNOSTICS = ["actuator_force_rate", "S", "r", "e_u", "regression_target", "W_norm",
                      "O_norm", "lambda_min_H"]
BASELINE_DIAGNOSTICS = ["force_unlimited", "tire_deflection", "predicted_suspension_stroke",
                        "predicted_body_velocity", "predicted_tire_deflection",
                        "predicted_wheel_velocity"]


def fmu_of(name: str) -> str | None:
    """The model identifier of the FMU that realises the controller ``name`` (None for
    passive)."""
    check_name(name)
    if CONTROLLER_PRESETS[name] is None:
        return None
    return "BaselineController" if name in BASELINES else "SuspensionController"


def preset_conflicts(name: str, parameters: dict) -> list[str]:
    """Settings that contradict what the controller ``name`` is (``--controller emod
    --set law=ft``): each a full sentence."""
    preset = CONTROLLER_PRESETS.get(name) or {}
    return [f"The controller {name} sets {key} = {preset[key]!r}; the setting {key} = "
            f"{value!r} contradicts it (choose the controller instead)."
            for key, value in parameters.items() if key in preset and value != preset[key]]


def scalar_diagnostics(name: str) -> list[str]:
    """The diagnostics :data:`SCALAR_DIAGNOSTICS` means for the controller ``name``: the
    paper's controller's, or the baselines' (none for passive)."""
    fmu = fmu_of(name)
    return [] if fmu is None else (BASELINE_DIAGNOSTICS if fmu == "BaselineController"
                                   else list(SCALAR_DIAGNOSTICS))


def check_name(name: str) -> None:
    """Raise :class:`ConfigurationError` unless ``name`` is a controller."""
    if name not in CONTROLLER_PRESETS:
        raise ConfigurationError(f"Unknown controller {name!r}; use one of "
                                 f"{', '.join(CONTROLLER_PRESETS)}.")


def design_settings(name: str) -> tuple[str, ...]:
    """The settings of ``name`` that are not FMU parameters (the LQR weights)."""
    check_name(name)
    preset = CONTROLLER_PRESETS[name]
    return tuple(LQR_SETTINGS) if preset and preset.get("law") == "lqr" else ()


def make_controller(name: str, controller_fmu: str | Path | Mapping | None, delay: float,
                    parameters: dict | None = None) -> ControllerFMU | ForceCommand:
    """The controller ``name`` with the experiment's delay as nominal delay.

    ``controller_fmu`` is the path of the controller's FMU (:func:`fmu_of` names it), or
    ``{model identifier: path}`` of the FMUs to take it from. ``parameters`` override FMU
    parameters (``{"Gamma": 80.0, "tau_nominal": 0.03}``) or, for the LQR, set the
    weights of its design (``{"lqr_q_stroke": 100.0}``).
    """
    check_name(name)
    if CONTROLLER_PRESETS[name] is None:
        if parameters:
            raise ConfigurationError(f"The passive controller takes no parameters, got "
                                     f"{sorted(parameters)}.")
        return ForceCommand.passive()
    model = fmu_of(name)
    path = controller_fmu.get(model) if isinstance(controller_fmu, Mapping) else controller_fmu
    if path is None:
        raise ConfigurationError(f"The {name} controller needs the {model} FMU.")
    controller = ControllerFMU(Path(path), controller_parameters(name, delay, parameters))
    controller.name = name
    return controller


def controller_parameters(name: str, delay: float, parameters: dict | None = None) -> dict:
    """The FMU parameters of the controller ``name`` (not passive): its preset, the nominal
    delay ``delay`` unless ``parameters`` set it, ``parameters``, and for the LQR the gain
    designed for the weights and nominal model they give (:func:`with_lqr_gain`)."""
    check_name(name)
    preset = CONTROLLER_PRESETS[name]
    if preset is None:
        raise ConfigurationError("The passive controller has no FMU parameters.")
    conflicts = preset_conflicts(name, parameters or {})
    if conflicts:
        raise ConfigurationError(" ".join(conflicts))
    values = {"tau_nominal": delay, **preset, **(parameters or {})}
    return with_lqr_gain(values) if design_settings(name) else values


def with_lqr_gain(values: dict) -> dict:
    """``values`` (BaselineController parameters and LQR weights) with the weights replaced
    by the gain ``control.lqr`` designs for them and the nominal model of ``values``; a
    gain given in ``values`` is kept as it is (then no weight may be given)."""
    values = dict(values)
    weights = {LQR_SETTINGS[k]: float(values.pop(k)) for k in list(values) if k in LQR_SETTINGS}
    given = [k for k in GAIN_NAMES if k in values]
    if given:
        if weights:
            raise ConfigurationError(
                f"Give either the LQR gain ({', '.join(given)}) or the weights of its design "
                f"({', '.join('lqr_' + k for k in weights)}), not both.")
        return values
    model = {k: float(values[k]) for k in ("m_s_nominal", "m_u_nominal", "b_s_nominal",
                                            "k_s_nominal", "k_t_nominal", "b_t_nominal")
             if k in values}
    try:
        nominal = BaselineParameters(**model).check()
        gain = design_lqr(nominal, LqrWeights(**weights))
    except (ValueError, TypeError) as exc:  # a bad model or weight, no stabilising solution
        raise ConfigurationError(f"The LQR design failed: {exc}") from exc
    values.update(zip(GAIN_NAMES, gain))
    return values
