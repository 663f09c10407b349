"""Building the project's FMUs from source (``cosim build``) and the steps that make each a
safe guest in other people's processes; see :mod:`cosim.build.fmus`.

=====================  ============================================================
module                 what it holds
=====================  ============================================================
``fmus``               :func:`build_fmu`, :func:`build_all`: the FMUs from source
``model_description``  units, ranges and output dependencies in the model description
``host_paths``         where the FMU finds numpy in a non-Python host
``exit_fix``           pythonfmu's native library without its exit bug
``isolation``          every build's Python code under names unique to its content
``standalone``         an FMU that needs no environment variable in a C host
``archive``            reading and rewriting an FMU archive in one piece
``native``             the native FMUs: the models in C99, the same model description
=====================  ============================================================
"""

from cosim.build.fmus import FMU_SOURCES, FmuSource, build_all, build_fmu, build_script, package_dir

__all__ = ["FMU_SOURCES", "FmuSource", "build_all", "build_fmu", "build_script", "package_dir"]
