"""The engine of a run: the experiment, the co-simulation master and its stepping loop,
the FMU instances it drives through fmpy, the input-delay buffer, the recorder and the
result, the controllers by name, the plain-Python loop of the cores, and one run from
named settings (:mod:`cosim.engine.point`).

=================  ==================================================================
module             what it holds
=================  ==================================================================
``experiment``     :class:`Experiment`, :class:`ControllerFMU`, :class:`ForceCommand`
``master``         :func:`run`: one quarter-car co-simulation, its coupling scheme
``wiring``         the wiring table: what feeds which input (quarter car, full vehicle)
``wired_master``   :func:`run_wired`: the master for one plant and N controllers
``wired_layout``   its pieces: controller rows, the result's columns, the blocks ahead
``wired_python``   its stepping loop in Python, a block of points at a time
``wired_native``   the same loop in C (``native_loop``: the compiled ``block_loop.c``)
``connections``    the names the quarter car's master connects
``fmu_instance``   one FMU instance through fmpy, raw FMI calls for the loop
``delay``          the input-delay buffer between controller and plant
``recorder``       rows in memory or streamed to CSV; ``results``: the result object
``controllers``    the controllers by name (passive, ft, emod, ..., the baselines)
``lqr``            the baseline LQR gain, designed with python-control
``plain_loop``     the same loop on the cores, without FMI (the reference)
``point``          :class:`RunPoint`: one run from named settings
=================  ==================================================================
"""
