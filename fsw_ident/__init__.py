"""fsw_ident: joint stiffness identification of serial industrial robots.

It owns the robot model (:mod:`fsw_ident.model.robot`, :mod:`fsw_ident.model.kinematics`) and the stiffness
file (:mod:`fsw_ident.model.stiffness_file`); :mod:`fsw_plan` imports them, never the other way round.
"""

__version__ = "0.1.0"
