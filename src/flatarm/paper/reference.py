"""The paper's printed values and the grids of its studies, each with where it comes from.

Nothing else in flatarm types a number of the paper: the report's prose and
tables take these, or compute from the model.
"""

from __future__ import annotations

import numpy as np

#: The paper's values, by table.
PAPER = {
    # Table 2: the inertias I_i* (kg m^2) and the natural frequency of the passive joint at two stiffnesses
    "table2": {"stiffness": (1.5e-3, 5.0e-3), "I1": 9.8e-3, "I2": 5.3e-4, "I3": 3.5e-5, "fn3_hz": (1.1, 2.0)},
    # Tables 3 and 4: swept areas (m^2) of the equivalent 2-DOF and the 3-DOF arms, and the reduction (%)
    "table3": {"stiffness": (1.5e-3, 2.5e-3, 4.0e-3, 5.0e-3), "tf": 0.6, "area_2dof": 0.2065,
               "area_3dof": (0.1320, 0.1468, 0.1884, 0.1989), "reduction_pct": (36.08, 28.91, 8.77, 3.68)},
    "table4": {"tf": (0.45, 0.55, 0.7, 0.8), "stiffness": 2.6e-3, "area_2dof": 0.2065,
               "area_3dof": (0.1329, 0.1379, 0.1801, 0.1958), "reduction_pct": (35.64, 33.22, 12.78, 5.18)},
    # Tables 5 and 6: the single-motor prototype, numerical and experimental areas (m^2)
    "table5": {"tf": (0.55, 0.6, 0.7), "area_numerical": (0.0537, 0.0564, 0.0605),
               "area_experimental": (0.0544, 0.0558, 0.0611), "error_pct": (1.28, 1.07, 0.95)},
    "table6": {"tf": (0.55, 0.6, 0.7), "area_1dof": 0.0693, "area_2dof": (0.0544, 0.0558, 0.0611),
               "reduction_pct": (21.50, 19.48, 11.83)},
    # Table 1 as printed, per link: (m, m_c, I_G, a, a_G, a_c) in kg, kg, kg m^2, m, m, m
    "table1": ((2.55e-2, 0.0, 4.5e-5, 0.13, 7.1e-2, 0.0), (2.55e-2, 1.8e-1, 4.5e-5, 0.13, 7.1e-2, 1e-2),
               (8.7e-3, 8.7e-3, 3.5e-5, 0.08, 0.0, 0.08)),
}
#: Stiffness values of Figures 3-5 (N m/rad): the paper's range 1.5e-3 .. 5.0e-3.
FIGURE3_STIFFNESS = tuple(np.round(np.linspace(1.5e-3, 5.0e-3, 8), 7))
#: Motion times of Figures 8-10 (s): eight values from 0.45 to 0.8.
FIGURE8_TF = (0.45, 0.5, 0.55, 0.6, 0.65, 0.7, 0.75, 0.8)
#: Motion times of the four panels of Figure 11 (s).
FIGURE11_TF = (0.45, 0.55, 0.70, 0.80)
#: Samples the paper's algorithm is applied to when imitating the paper's sampling (the
#: paper's 2-DOF area is what about 20 uniform samples give).
PAPER_SAMPLES = 20
#: Uniform sample counts shown in the sampling-sensitivity table.
SAMPLING_COUNTS = (10, 20, 30, 50, 100, 200)
#: Default map of Figure 12: motion time and natural period ranges covering the paper's studies
#: (tf 0.45-0.8 s, T 0.51-0.93 s for stiffness 5.0e-3 .. 1.5e-3) with margin; (start, stop, num).
MAP_TF = (0.3, 1.0, 60)
MAP_PERIOD = (0.4, 1.2, 60)
#: Points per axis of the map with ``quick``.
QUICK_MAP = 8
