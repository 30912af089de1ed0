"""What the robot is: the serial arm loaded from a URDF or a modified-DH table (Pinocchio), its
batched kinematics and gravity torques, the stiffness file, each joint's law (linear, lost
motion, multilinear, hysteresis, a gravity compensator), and the exact statics of compliant
joints that the virtual rig and the planner's weld simulation share.

May import :mod:`fsw_ident.errors` and :mod:`fsw_ident.files`; every layer above imports it.
"""

import lazy_loader

__getattr__, __dir__, __all__ = lazy_loader.attach(__name__, submod_attrs={
    "robot": ["Frame", "RobotModel", "load_robot", "revolute_axis", "robot_from_pinocchio"],
    "kinematics": ["Chain", "jacobian", "jacobian_of_frames", "joint_frames", "rows_times",
                   "world_axes"],
    "gravity": ["body_centres", "gravity_and_slope", "gravity_of_bodies", "gravity_torque"],
    "joint_laws": ["JointLaw", "JointModels", "joint_models_document", "parse_joint_models"],
    "compensator": ["HarmonicCompensator", "SpringCompensator"],
    "hysteresis": ["branch", "elastic_torque"],
    "statics": ["equilibrium_deflection", "link_deflection", "load_torque"],
    "stiffness_file": ["JointStiffness", "nominal_stiffness_path", "parse_stiffness",
                       "read_stiffness", "stiffness_document", "write_stiffness"],
})
