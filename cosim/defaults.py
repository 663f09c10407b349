"""The one home of the run defaults: ``cosim run``, ``sweep``, ``reproduce`` and
``export-ssp`` (and the library functions behind them) take their defaults from here.

The FMUs carry their own parameter defaults (the paper's section IV values, in their
variable tables); the values here are the experiment around them.
"""

from __future__ import annotations

#: Road of a run when none is named.
ROAD = "bump"
#: Controller of a run when none is named (the paper's finite-time law).
CONTROLLER = "ft"
#: Actuator input delay tau [s] (the paper's section IV).
DELAY = 0.04
#: Vehicle speed [m/s]: 45 km/h, as in the bump test of Sun, Gao & Kaynak (2013), for every
#: road given in distance.
SPEED = 12.5
#: Stop time of a run [s].
STOP_TIME = 5.0
#: Start time of a run [s].
START_TIME = 0.0
#: Communication step h [s].
STEP = 0.001
#: Seed of the random roads: None is each road's documented seed.
SEED = None
#: Maximum allowed suspension stroke z_max [m] of PR3 (the paper's section IV).
Z_MAX = 0.15
#: |body displacement| or |suspension stroke| beyond which a run counts as diverged [m].
DIVERGENCE_LIMIT = 1.0

#: The run settings every many-run tool names, with their defaults (sweep keys, RunPoint).
RUN_DEFAULTS: dict[str, object] = {
    "road": ROAD,
    "controller": CONTROLLER,
    "delay": DELAY,
    "speed": SPEED,
    "seed": SEED,
    "stop_time": STOP_TIME,
    "step": STEP,
}
