"""The paper's quarter car (section IV, taken there from its reference [5]): the one home of
its constants.

The plant (:class:`fmu_plant.quarter_car.QuarterCarParameters`) takes its defaults from
here, and so do the nominal models of the controllers (the sprung mass of
:class:`fmu_controller.parameters.ControllerParameters`, the predictor's model and LQR
design of :class:`fmu_baseline.parameters.BaselineParameters`). Each FMU bundles
``fmu_common``, so each carries this module.
"""

from __future__ import annotations

__all__ = ["B_S", "B_T", "K_S", "K_SN", "K_T", "M_S", "M_U"]

M_S = 600.0
"""Sprung (body) mass m_s [kg]."""
M_U = 60.0
"""Unsprung (wheel) mass m_u [kg]."""
B_S = 2500.0
"""Suspension damping coefficient b_s [N.s/m]."""
K_S = 18000.0
"""Linear suspension spring stiffness k_s [N/m]."""
K_SN = 1000.0
"""Cubic suspension spring coefficient k_sn [N/m^3] (the paper prints N/m)."""
K_T = 200000.0
"""Tire stiffness k_t [N/m]."""
B_T = 1000.0
"""Tire damping coefficient b_t [N.s/m] (the paper prints N/m)."""
