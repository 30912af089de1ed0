"""The statics of joints that are not linear springs, solved independently of
:mod:`fsw_ident.model` (for recovery tests of the joint models' fit).

Each law is written here from its catalogue definition, not with the toolkit's functions:

* lost motion: ``dtheta = tau / k + (b / 2) tanh(tau / tau0)``;
* multilinear: the torque-torsion curve through ``(0, 0), (T1, T1/k1), (T2, T1/k1 + (T2-T1)/k2)``
  ... by linear interpolation, extended by the last slope, odd in the torque;
* hysteresis: Coulomb friction of at most ``tau_f`` beside the gearbox's spring, the levels of
  the schedule followed in time (and the moves between poses in small steps): the spring keeps
  its torque while the load's stays within ``tau_f`` of it, and is dragged along at ``tau_f``
  behind it otherwise (starting unstrained by friction at the first level);
* the compensator on joint 2: a spring between a point fixed on link 1 and one on link 2, in the
  plane normal to the joint's axis; its push along the line between them, and its torque as the
  cross product of the lever and that force (no closed form of ``dL/dtheta``).

The equilibrium ``theta - q = f(J(theta)^T W - g(theta) + tau_c(theta))`` uses Pinocchio's exact
gravity at the link-side angles, by fixed-point iteration to 1e-15 rad.
"""

from dataclasses import dataclass

import numpy as np

from fsw_ident.model.gravity import gravity_torque


def lost_motion(torque, k, width, torque_scale):
    return torque / k + 0.5 * width * np.tanh(torque / torque_scale)


def multilinear(torque, slopes, breakpoints):
    """The curve through the catalogue's corner points, odd, the last slope beyond."""
    corners = np.concatenate([[0.0], breakpoints])
    angles = np.concatenate([[0.0], np.cumsum(np.diff(corners) / np.asarray(slopes[:-1]))])
    magnitude = np.abs(torque)
    inside = np.interp(magnitude, corners, angles)
    beyond = np.maximum(magnitude - corners[-1], 0.0) / slopes[-1]
    return np.sign(torque) * (inside + beyond)


@dataclass(frozen=True)
class Spring:
    """A spring from ``a`` (m) on link 1 to ``r`` (m) on link 2, ``offset`` (rad) apart at
    theta = 0, pushing with ``preload`` (N) there, stiffer by ``rate`` (N/m) as it shortens."""

    a: float
    r: float
    offset: float
    preload: float
    rate: float

    def torque(self, theta):
        theta = np.asarray(theta, dtype=float)
        base = np.stack([np.full_like(theta, self.a), np.zeros_like(theta)], axis=-1)
        arm = self.r * np.stack([np.cos(self.offset + theta), np.sin(self.offset + theta)],
                                axis=-1)
        line = arm - base
        length = np.linalg.norm(line, axis=-1)
        rest = np.hypot(self.a - self.r * np.cos(self.offset), self.r * np.sin(self.offset))
        push = (self.preload + self.rate * (rest - length))[..., None] * line / length[..., None]
        return arm[..., 0] * push[..., 1] - arm[..., 1] * push[..., 0]


def equilibrium_with_laws(robot, q, wrench, wrench_frame, laws, spring=None, joint=1,
                          tolerance_rad=1e-15, iterations=200):
    """``(N, n)`` link minus motor angles: joint ``i``'s deflection is ``laws[i](torque)``;
    ``spring`` (a :class:`Spring`) acts on joint ``joint``'s link side."""
    deflection = np.zeros_like(q)
    for _ in range(iterations):
        theta = q + deflection
        torque = (np.einsum("nir,nr->ni", robot.wrench_torque_map(theta, wrench_frame), wrench)
                  - gravity_torque(robot, theta))
        if spring is not None:
            torque[:, joint] += spring.torque(theta[:, joint])
        updated = np.stack([law(torque[:, i]) for i, law in enumerate(laws)], axis=-1)
        if np.max(np.abs(updated - deflection)) <= tolerance_rad:
            return updated
        deflection = updated
    raise RuntimeError("the statics did not converge")


def history_with_friction(robot, q, wrench, wrench_frame, laws, friction, spring=None, joint=1,
                          move_steps=100, tolerance_rad=1e-15, iterations=200):
    """``(N, n)`` link minus motor angles at the schedule's levels ``q`` (N, n), ``wrench``
    (N, 6) taken in turn, each joint with a friction torque ``friction[i]`` (N*m) beside its
    spring ``laws[i]`` (a function of the spring's torque), and ``spring`` (a :class:`Spring`)
    on joint ``joint``'s link side. A load changes at one pose monotonically; a move between
    poses is walked in ``move_steps`` straight steps in joint space (the torques it passes
    through may turn)."""
    friction = np.asarray(friction, dtype=float)
    spring_torque = None
    out = np.zeros_like(q)
    deflection = np.zeros(q.shape[1])

    def settle(angles, load, held):
        nonlocal deflection
        for _ in range(iterations):
            theta = (angles + deflection)[None]
            torque = (robot.wrench_torque_map(theta, wrench_frame)[0] @ load
                      - gravity_torque(robot, theta)[0])
            if spring is not None:
                torque[joint] += spring.torque(theta[0, joint])
            start = torque if held is None else held
            carried = np.minimum(np.maximum(start, torque - friction), torque + friction)
            updated = np.array([law(carried[i]) for i, law in enumerate(laws)])
            change = np.max(np.abs(updated - deflection))
            deflection = updated
            if change <= tolerance_rad:
                return carried
        raise RuntimeError("the statics did not converge")

    for level in range(q.shape[0]):
        if level and np.any(q[level] != q[level - 1]):
            for step in np.arange(1, move_steps) / move_steps:
                angles = q[level - 1] + step * (q[level] - q[level - 1])
                load = wrench[level - 1] + step * (wrench[level] - wrench[level - 1])
                spring_torque = settle(angles, load, spring_torque)
        spring_torque = settle(q[level], wrench[level], spring_torque)
        out[level] = deflection
    return out
