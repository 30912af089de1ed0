"""fsw_plan: Cartesian stiffness, the stiffness-ellipsoid index V_f and robot-positioner planning.

Reads robots and stiffness files through :mod:`fsw_ident`; the math modules are pure functions of
numpy arrays, vectorised over a leading batch axis.
"""
