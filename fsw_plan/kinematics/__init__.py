"""The robot's kinematics as the planner needs them: the closed form of ortho-parallel arms with
a spherical wrist (OPW), the batched inverse kinematics of a robot model's tool frame, and a
closed-form branch's wrist twin (its Jacobian and gravity torques from the branch's frames).

May import :mod:`fsw_ident`'s public names only; the lowest layer of :mod:`fsw_plan`.
"""

import lazy_loader

__getattr__, __dir__, __all__ = lazy_loader.attach(__name__, submod_attrs={
    "opw": ["OpwParameters", "opw_forward", "opw_inverse"],
    "robot_ik": ["RobotIk", "build_ik"],
    "wrist_twin": ["half_turn", "twin_bodies", "twins_statics"],
})
