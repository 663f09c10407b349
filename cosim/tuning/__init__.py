"""``cosim tune``: gains of a controller for stated objectives, under constraints.

* :mod:`cosim.tuning.space` -- what is searched (one table of gains per controller, with
  the ranges and why) and the objectives;
* :mod:`cosim.tuning.evaluate` -- the scenario, the runs of one setting (three delays) and
  its objectives and constraints;
* :mod:`cosim.tuning.search` -- Optuna's NSGA-II with constraints, batches on the sweep's
  Dask engine (:class:`cosim.sweep.cluster.DaskRunner`), deterministic for a seed;
* :mod:`cosim.tuning.outputs`, :mod:`cosim.tuning.plot`, :mod:`cosim.tuning.report` --
  trials.csv, pareto.csv, the Pareto points as SSP parameter sets, tune.json, pareto.png
  and report.md.

``docs/tuning.md`` is the guide.
"""
