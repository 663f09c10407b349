"""Pure-numpy core of the baseline controllers an active suspension is compared with:
skyhook, groundhook, their hybrid, and LQR with or without a state predictor over the
input delay. See ``fmu_baseline/README.md`` for the equations and the chosen gains.
"""

from .core import BaselineCore, BaselineDivergenceError, BaselineStepError
from .laws import groundhook, hybrid, law_of, lqr, skyhook
from .model import discretise, expm, linear_model
from .parameters import (
                         GAIN_NAMES,
                         LAWS,
                         STATE_NAMES,
                         BaselineConfigurationError,
                         BaselineParameters,
)
from .predictor import StatePredictor
from .tire import TireDeflection

__all__ = ["BaselineConfigurationError", "BaselineCore", "BaselineDivergenceError",
           "BaselineParameters", "BaselineStepError", "GAIN_NAMES", "LAWS", "STATE_NAMES",
           "StatePredictor", "TireDeflection", "discretise", "expm", "groundhook", "hybrid",
           "law_of", "linear_model", "lqr", "skyhook"]
