"""Speed of one closed-loop run (finite-time law, 64 rules, tau = 40 ms, 1 ms step).

Prints, all measured in this process (best of 7 unless said otherwise; the machine is
shared and noisy, the best run is the one least disturbed):

* wall time per simulated second of the full co-simulation (master + both FMUs), of the
  same cores in a plain Python loop without FMI (``cosim.engine.plain_loop``), and their ratio;
* a breakdown per step, each part measured on its own: the controller core and the plant
  core (alone, on the inputs of a real run), the six FMI calls of a step (the loop's call
  sequence on the two FMUs without the master, minus the cores), and the master's
  bookkeeping (the co-simulation minus that call sequence); plus the floor of those calls,
  the same six calls on a do-nothing pythonfmu FMU with the controller's interface;
* cost per step of the controller core as the FLS grows (3 inputs x 3, 4, 5, 7 centres);
* wall time against simulated time (2 s and 10 s; 10 s and 100 s with --long), to show
  it is linear.

Run: ``python benchmarks/cosim_speed.py [--long]``. Targets (2-core machine): the
co-simulation at least 25x faster than real time and at most 1.5x the FMI-free loop.
"""

from __future__ import annotations

import argparse
import ctypes
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from cosim.build.fmus import FmuSource, build_fmu, build_script
from cosim.engine.controllers import SCALAR_DIAGNOSTICS, make_controller
from cosim.engine.experiment import Experiment
from cosim.engine.fmu_instance import FMUInstance
from cosim.engine.master import SENSOR_CONNECTIONS, run
from cosim.engine.plain_loop import run_plain
from cosim.roads import make_road
from fmu_controller.core import AdaptiveSuspensionController
from fmu_controller.parameters import ControllerParameters
from fmu_plant.quarter_car import QuarterCar

GAINS = {"Gamma": 80.0, "L": 0.06}
SENSORS = [dst.split(".", 1)[1] for _, dst in SENSOR_CONNECTIONS]
PLANT_INPUTS = ["road_height", "road_velocity", "actuator_force"]


REPEAT = 7


def best_of(fn, repeat=REPEAT):
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def build_null_fmu(out_dir) -> Path:
    import null_slave  # noqa: PLC0415 - the script next to this one

    source = FmuSource(model_identifier="NullSlave", module="null_slave",
                       packages=("fmu_common",))
    return build_script(Path(null_slave.__file__).resolve(), null_slave.NullSlave, source,
                        out_dir, embed_paths=False)


def call_sequence(plant_fmu, ctrl_fmu, road, n, h=1e-3):
    """The master's six FMI calls per step on the two FMUs, on the road of the run, with the
    plant's outputs fed to the controller and its command to the plant at once (no delay
    line, no recording, no checks): what the FMUs cost without the master."""
    z = road.height(np.arange(n + 1) * h)
    v = (np.diff(z) / h).tolist()
    z = z.tolist()
    plant = FMUInstance(plant_fmu, "plant")
    ctrl = FMUInstance(ctrl_fmu, "controller")
    try:
        plant.initialize(0.0, n * h, {}, inputs={"road_height": z[0], "road_velocity": v[0]})
        ctrl.initialize(0.0, n * h, {"tau_nominal": 0.04, **GAINS})
        outputs = SENSORS + [v for v in plant.names_with("output") if v not in SENSORS]
        p = plant.real_port(PLANT_INPUTS, outputs, h)
        c = ctrl.real_port(SENSORS, ["actuator_force", *SCALAR_DIAGNOSTICS], h)
        buf = (ctypes.c_double * 32)()  # [road_h, road_v, force] [plant out] [controller out]
        a = ctypes.addressof(buf)
        inputs, y, u = ctypes.c_void_p(a), ctypes.c_void_p(a + 3 * 8), ctypes.c_void_p(a + 16 * 8)
        t_arg = ctypes.c_double()
        p.get_raw(p.component, p.vr_out, p.n_out, y)
        t0 = time.perf_counter()
        for k in range(n):
            t_arg.value = k * h
            buf[0], buf[1] = z[k], v[k]
            p.set_raw(p.component, p.vr_in, p.n_in, inputs)
            c.set_raw(c.component, c.vr_in, c.n_in, y)
            p.step_raw(p.component, t_arg, p.step_size, p.true)
            c.step_raw(c.component, t_arg, c.step_size, c.true)
            c.get_raw(c.component, c.vr_out, c.n_out, u)
            buf[2] = buf[16]
            p.get_raw(p.component, p.vr_out, p.n_out, y)
        return time.perf_counter() - t0
    finally:
        ctrl.free()
        plant.free()


def null_calls(null_fmu, n, h=1e-3):
    """Two setReal of 3, two doStep, one getReal of 9 and one of 8 on a do-nothing FMU."""
    inst = FMUInstance(null_fmu, "null")
    try:
        inst.initialize(0.0, 2 * n * h, {})
        p = inst.real_port(["u0", "u1", "u2"], [f"y{i}" for i in range(8)], h)
        c = inst.real_port(["u0", "u1", "u2"], [f"y{i}" for i in range(9)], h)
        buf = (ctypes.c_double * 32)()
        a = ctypes.c_void_p(ctypes.addressof(buf))
        t_arg, t_next = ctypes.c_double(), ctypes.c_double()
        t0 = time.perf_counter()
        for k in range(n):
            t_arg.value, t_next.value = 2 * k * h, (2 * k + 1) * h
            p.set_raw(p.component, p.vr_in, p.n_in, a)
            c.set_raw(c.component, c.vr_in, c.n_in, a)
            p.step_raw(p.component, t_arg, p.step_size, p.true)
            c.step_raw(c.component, t_next, c.step_size, c.true)
            c.get_raw(c.component, c.vr_out, c.n_out, a)
            p.get_raw(p.component, p.vr_out, p.n_out, a)
        return time.perf_counter() - t0
    finally:
        inst.free()


def timed_slave_steps(run_once, slaves):
    """Run ``run_once`` with the ``step`` method of each slave class (``{label: (script,
    class)}``, the FMUs' own modules in this interpreter: the build names a script
    ``ftsc_<digest>_<script>``, and a run has loaded them already) timed; seconds per label."""
    spent, originals = {}, {}
    for label, (script, name) in slaves.items():
        loaded = [m for n, m in sys.modules.items()
                  if n.startswith("ftsc_") and n.endswith("_" + script)]
        if len(loaded) != 1:
            raise RuntimeError(f"Expected one loaded build of {script}, found {len(loaded)}.")
        cls = getattr(loaded[0], name)
        originals[label] = (cls, cls.step)

        def timed(self, *args, _step=cls.step, _label=label):
            t0 = time.perf_counter()
            try:
                return _step(self, *args)
            finally:
                spent[_label] = spent.get(_label, 0.0) + time.perf_counter() - t0

        cls.step = timed
    try:
        t0 = time.perf_counter()
        run_once()
        total = time.perf_counter() - t0
    finally:
        for cls, step in originals.values():
            cls.step = step
    return total, spent


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--long", action="store_true", help="also time a 100 s run")
    parser.add_argument("--seconds", type=float, default=10.0, help="simulated seconds")
    args = parser.parse_args(argv)
    T = args.seconds
    out = tempfile.mkdtemp(prefix="bench_fmus_")
    plant_fmu = build_fmu("QuarterCarPlant", out)
    ctrl_fmu = build_fmu("SuspensionController", out)
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    null_fmu = build_null_fmu(out)
    road = make_road("rough-lane", duration=max(T, 100.0))
    exp = Experiment(road=road, stop_time=T)
    controller = make_controller("ft", ctrl_fmu, 0.04, GAINS)
    params = ControllerParameters(**GAINS)
    n = round(T / exp.step)

    def cosim_run():
        return run(plant_fmu, exp, controller=controller, keep_in_memory=False,
                   controller_outputs=SCALAR_DIAGNOSTICS)

    assert cosim_run().success
    # Alternating, so that a disturbed stretch of time hits both about equally.
    cosim = plain = float("inf")
    for _ in range(REPEAT):
        cosim = min(cosim, best_of(cosim_run, 1))
        plain = min(plain, best_of(lambda: run_plain(exp, params), 1))
    print(f"simulated {T:g} s at h = 1 ms ({n} steps), best of {REPEAT}, "
          f"Python {sys.version.split()[0]}")
    print(f"  co-simulation (2 FMUs):     {cosim / T * 1e3:6.1f} ms per simulated s "
          f"= {T / cosim:5.1f}x real time, {cosim / n * 1e6:5.1f} us/step  (target >= 25x)")
    print(f"  plain Python loop (no FMI): {plain / T * 1e3:6.1f} ms per simulated s "
          f"= {T / plain:5.1f}x real time, {plain / n * 1e6:5.1f} us/step")
    print(f"  ratio co-simulation / plain loop: {cosim / plain:.2f} (target <= 1.5)")

    # The cores alone, on the inputs of a real run.
    ref = run_plain(exp, params)
    x1, x2, a = ref["body_displacement"], ref["body_velocity"], ref["body_acceleration"]
    ctrl = AdaptiveSuspensionController(params, step_size=1e-3)

    def controller_core():
        ctrl.reset()
        step = ctrl.step
        for k in range(n):
            step(x1[k], x2[k], a[k], 1e-3)

    car = QuarterCar()

    def plant_core():
        car.reset()
        for _ in range(n):
            car.force, car.force_rate = 100.0, 1000.0
            car.advance(1e-3)
            car.output_values()

    us = 1e6 / n
    t_ctrl = best_of(controller_core) * us
    t_plant = best_of(plant_core) * us
    # These two time their loops themselves (not the loading of the FMUs).
    t_calls = min(call_sequence(plant_fmu, ctrl_fmu, road, n) for _ in range(REPEAT)) * us
    t_null = min(null_calls(null_fmu, n) for _ in range(REPEAT)) * us
    t_total = cosim * us
    t_plain = plain * us
    print("  breakdown per step (us):")
    print(f"    controller core               {t_ctrl:6.1f}")
    print(f"    plant core                    {t_plant:6.1f}")
    print(f"    FMI calls (6 per step)        {t_calls - t_ctrl - t_plant:6.1f}  "
          f"(the loop's call sequence {t_calls:.1f} minus the cores)")
    print(f"      of which the floor          {t_null:6.1f}  "
          f"(the same calls on a do-nothing pythonfmu FMU)")
    print(f"    master bookkeeping            {t_total - t_calls:6.1f}  "
          f"(co-simulation minus the call sequence)")
    print(f"    total                         {t_total:6.1f}")
    print(f"    plain loop bookkeeping        {t_plain - t_ctrl - t_plant:6.1f}  "
          f"(plain loop minus the cores)")
    overhead = t_total - t_plain
    print(f"  the co-simulation costs {overhead:.1f} us/step more than the plain loop; a ratio "
          f"<= 1.5 needs cores of at least {2 * overhead - (t_plain - t_ctrl - t_plant):.1f} "
          f"us/step at this overhead")

    # The same run with the slaves' step methods timed inside the FMUs (pythonfmu runs them
    # in this interpreter): what the cores cost in the loop, where they share the caches
    # with everything else, against alone.
    best = None
    for _ in range(3):
        total, spent = timed_slave_steps(cosim_run, {
            "controller": ("suspension_controller_slave", "SuspensionController"),
            "plant": ("quarter_car_plant_slave", "QuarterCarPlant")})
        if best is None or total < best[0]:
            best = (total, spent)
    total, spent = best[0] * us, {k: v * us for k, v in best[1].items()}
    print("  inside one run (slave steps timed in the FMUs, best of 3), us/step:")
    print(f"    controller slave step         {spent['controller']:6.1f}  (core alone "
          f"{t_ctrl:.1f})")
    print(f"    plant slave step              {spent['plant']:6.1f}  (core alone {t_plant:.1f})")
    print(f"    FMI calls and master          {total - sum(spent.values()):6.1f}")
    print(f"    total (timers included)       {total:6.1f}")

    # The fixed cost of a run (unpack, load, instantiate and initialise both FMUs), and
    # the loop's cost per step without it.
    def short():
        return run(plant_fmu, Experiment(road=road, stop_time=0.002), controller=controller,
                   keep_in_memory=False, controller_outputs=SCALAR_DIAGNOSTICS)

    fixed = best_of(short)
    print(f"  fixed cost of a run (load and initialise the FMUs): {fixed * 1e3:.1f} ms; the "
          f"loop alone {(cosim - fixed) / n * 1e6:.1f} us/step = {T / (cosim - fixed):.1f}x "
          f"real time")

    print("  controller core per step against the FLS size:")
    for m in (3, 4, 5, 7):
        centres = tuple(np.linspace(-4, 4, m))
        p = params.replace(fls_centres=(centres,) * 3, tau_nominal=0.041)
        c = AdaptiveSuspensionController(p, step_size=1e-3)

        def loop(c=c):
            c.reset()
            for k in range(2000):
                c.step(x1[k], x2[k], a[k], 1e-3)

        print(f"    {m} centres, {m ** 3:3d} rules: {best_of(loop) / 2000 * 1e6:6.1f} us/step")

    print("  wall time against simulated time (co-simulation, one run each):")
    for seconds in ((10.0, 100.0) if args.long else (2.0, 10.0)):
        e = Experiment(road=road, stop_time=seconds)
        w = best_of(lambda e=e: run(plant_fmu, e, controller=controller, keep_in_memory=False,
                                controller_outputs=SCALAR_DIAGNOSTICS), repeat=1)
        print(f"    {seconds:6.1f} s simulated: {w:7.2f} s wall, {w / seconds * 1e3:6.1f} ms per s")


if __name__ == "__main__":
    main()
