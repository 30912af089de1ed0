"""The stiffness index: the Cartesian stiffness and compliance at the tool from the joint
stiffness, the stiffness ellipsoid and its section by the weld surface's tangent plane, the
paper's index V_f, and the tool's deflection under the process forces in seam axes.

Pure functions of numpy arrays; may import :mod:`fsw_plan.kinematics` and :mod:`fsw_ident`'s
public names.
"""

import lazy_loader

__getattr__, __dir__, __all__ = lazy_loader.attach(__name__, submod_attrs={
    "cartesian": ["KFD_READINGS", "cartesian_compliance", "cartesian_stiffness",
                  "complementary_stiffness", "force_displacement_stiffness"],
    "ellipsoid": ["TangentSection", "ellipsoid_axes", "tangent_section"],
    "stiffness_index": ["FORWARD_TO_NORMAL_RATIO", "VF_VARIANTS"],
    "deflection": ["AXES", "process_force", "seam_axes", "tool_deflection"],
    "joint_deflection": ["deflection_change", "joint_deflection", "loaded_compliance",
                         "taught_torque"],
    "evaluate": ["PoseStiffness", "pose_stiffness"],
})
