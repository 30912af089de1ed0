"""Each joint's law, the robot's set of them, and the stiffness file's ``joint_models`` section.

A joint's gearbox law gives its deflection (rad, link minus motor side) from the torque its
gearbox carries (N*m): ``linear`` (``tau / k``), ``lost-motion`` (:mod:`.lost_motion`) or
``multilinear`` (:mod:`.multilinear`). Any of them may have hysteresis (:mod:`.hysteresis`): a
friction torque ``tau_f`` in parallel, ``dtheta = f(tau - s tau_f)`` on the branch ``s``
(``+1`` loading, ``-1`` unloading, ``0`` the mean curve ``f``). A joint may also carry a gravity
compensator (:mod:`.compensator`), a link-side torque of the joint's angle in parallel with the
gearbox. In every law ``k_theta`` stays the small-deflection, high-load slope (N*m/rad), so a
reader that knows only ``k_theta`` reads a linear approximation of the same robot.

The section (version :data:`SCHEMA_VERSION`; joints not listed are ``linear``)::

    "joint_models": {
      "version": 1,
      "joints": {
        "joint_5": {"law": "lost-motion", "width_rad": 1e-4, "torque_scale_nm": 50.0},
        "joint_4": {"law": "multilinear", "stiffness_nm_per_rad": [2e6, 7.4e6],
                    "breakpoints_nm": [300.0]},
        "joint_6": {"law": "linear", "friction_torque_nm": 15.0},
        "joint_2": {"law": "linear",
                    "compensator": {"form": "spring", "base_distance_m": 0.3,
                                    "arm_distance_m": 0.6, "angle_offset_rad": 1.2,
                                    "preload_n": 40000.0, "rate_n_per_m": 2e5}}
      }
    }

A multilinear law's last slope is the joint's ``k_theta``. ``friction_torque_nm`` (N*m, > 0,
optional with any law) is its hysteresis; a reader that does not know the key reads the mean
curve, a fair approximation, so the version stays 1. A compensator is ``"form": "spring"`` (the
keys above) or ``"form": "harmonic"`` with ``u_cos_nm``, ``u_sin_nm`` and
``reference_angle_rad``, the angle at which the joint's ``k_theta`` is its whole stiffness. A
fitted joint may add ``"std"`` and ``"interval95"``, each mapping a parameter's key to its
standard deviation or its ``[low, high]`` (statistical, 95 %).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from fsw_ident.errors import InputError
from fsw_ident.files.readable import is_number
from fsw_ident.model import lost_motion, multilinear
from fsw_ident.model.compensator import HarmonicCompensator, SpringCompensator

SCHEMA_VERSION = 1
LAWS = ("linear", "lost-motion", "multilinear")
#: The keys of each compensator form, in the order of the class's fields.
COMPENSATOR_KEYS = {
    "spring": ("base_distance_m", "arm_distance_m", "angle_offset_rad", "preload_n",
               "rate_n_per_m"),
    "harmonic": ("u_cos_nm", "u_sin_nm", "reference_angle_rad"),
}
_COMPENSATOR_CLASSES = {"spring": SpringCompensator, "harmonic": HarmonicCompensator}


@dataclass(frozen=True)
class JointLaw:
    """One joint's gearbox law: ``kind`` (one of :data:`LAWS`), ``stiffness`` the high-load
    slope k (N*m/rad); lost motion's ``width`` b (rad) and ``torque_scale`` tau0 (N*m); a
    multilinear law's lower slopes ``slopes`` (N*m/rad, before ``stiffness``) and its
    ``breakpoints`` (N*m); ``friction_torque`` tau_f (N*m), its hysteresis (0: none)."""

    kind: str
    stiffness: float
    width: float = 0.0
    torque_scale: float = 0.0
    slopes: tuple[float, ...] = ()
    breakpoints: tuple[float, ...] = ()
    friction_torque: float = 0.0

    def deflection(self, torque: np.ndarray, branch: np.ndarray | None = None) -> np.ndarray:
        """Deflection (rad) at the gearbox torque ``torque`` (N*m, any shape) on the hysteresis
        branch ``branch`` (+1 loading, -1 unloading, between inside the loop; None: the mean
        curve)."""
        return self._gearbox_deflection(self._elastic(torque, branch))

    def compliance(self, torque: np.ndarray, branch: np.ndarray | None = None) -> np.ndarray:
        """``d dtheta / d tau`` (rad/(N*m)) at ``torque`` (N*m) along the branch ``branch``."""
        return self._gearbox_compliance(self._elastic(torque, branch))

    def _elastic(self, torque, branch):
        """The gearbox spring's torque (N*m): ``torque`` less the friction's share."""
        torque = np.asarray(torque, dtype=float)
        if branch is None or self.friction_torque == 0.0:
            return torque
        return torque - np.asarray(branch, dtype=float) * self.friction_torque

    def _gearbox_deflection(self, torque: np.ndarray) -> np.ndarray:
        if self.kind == "lost-motion":
            return lost_motion.deflection(torque, self.stiffness, self.width, self.torque_scale)
        if self.kind == "multilinear":
            return multilinear.deflection(torque, self.slopes + (self.stiffness,),
                                          self.breakpoints)
        return np.asarray(torque, dtype=float) / self.stiffness

    def _gearbox_compliance(self, torque: np.ndarray) -> np.ndarray:
        if self.kind == "lost-motion":
            return lost_motion.compliance(torque, self.stiffness, self.width, self.torque_scale)
        if self.kind == "multilinear":
            return multilinear.compliance(torque, self.slopes + (self.stiffness,),
                                          self.breakpoints)
        return np.full(np.shape(torque), 1.0 / self.stiffness)

    def parameters(self) -> dict[str, object]:
        """The file's keys of the law (``stiffness`` aside: it is ``k_theta``)."""
        friction = {"friction_torque_nm": self.friction_torque} if self.friction_torque else {}
        if self.kind == "lost-motion":
            return {"width_rad": self.width, "torque_scale_nm": self.torque_scale, **friction}
        if self.kind == "multilinear":
            return {"stiffness_nm_per_rad": [*self.slopes, self.stiffness],
                    "breakpoints_nm": list(self.breakpoints), **friction}
        return friction


@dataclass(frozen=True)
class JointModels:
    """A robot's joint laws, in its joint order, and the compensators by joint index."""

    laws: tuple[JointLaw, ...]
    compensators: dict[int, object] = field(default_factory=dict)

    @classmethod
    def linear(cls, k_theta: np.ndarray) -> "JointModels":
        """Linear springs of stiffness ``k_theta`` (n,) N*m/rad, no compensator."""
        return cls(tuple(JointLaw("linear", float(k)) for k in k_theta))

    @property
    def is_linear(self) -> bool:
        return not self.compensators and all(law.kind == "linear" and not law.friction_torque
                                             for law in self.laws)

    @property
    def friction_torque(self) -> np.ndarray:
        """``(n,)`` each joint's hysteresis friction torque, N*m (0: none)."""
        return np.array([law.friction_torque for law in self.laws])

    @property
    def k_theta(self) -> np.ndarray:
        """``(n,)`` each joint's high-load slope, N*m/rad."""
        return np.array([law.stiffness for law in self.laws])

    def deflection(self, torque: np.ndarray, branch: np.ndarray | None = None) -> np.ndarray:
        """``(..., n)`` deflections (rad) at the gearbox torques ``(..., n)`` (N*m), on each
        joint's hysteresis branch ``branch`` (``(..., n)``, +1 loading, -1 unloading; None: the
        mean curves)."""
        return self._per_joint("deflection", torque, branch)

    def compliance(self, torque: np.ndarray, branch: np.ndarray | None = None) -> np.ndarray:
        """``(..., n)`` each joint's ``d dtheta / d tau`` (rad/(N*m)) at ``torque`` along the
        branch ``branch`` (as :meth:`deflection`)."""
        return self._per_joint("compliance", torque, branch)

    def _per_joint(self, method: str, torque, branch) -> np.ndarray:
        torque = np.asarray(torque, dtype=float)
        if branch is not None:
            branch = np.broadcast_to(np.asarray(branch, dtype=float), torque.shape)
        return np.stack([getattr(law, method)(torque[..., i],
                                              None if branch is None else branch[..., i])
                         for i, law in enumerate(self.laws)], axis=-1)

    def deflection_change(self, torque_from: np.ndarray, torque_to: np.ndarray) -> np.ndarray:
        """``(..., n)`` the deflections' change (rad) when the gearbox torques go from
        ``torque_from`` to ``torque_to`` (N*m, ``(..., n)`` each): the state a deflection is
        counted from (a taught pose under the arm's weight) and the loaded one, both known where
        the law is evaluated. A joint with hysteresis starts on its mean curve and its friction
        holds it until the torque has changed by ``tau_f`` (the play operator's one step,
        :mod:`.hysteresis`): a change below that does not turn it, a larger one puts it on the
        branch of its direction."""
        return self.deflection(self.elastic_torque(torque_from, torque_to)) - self.deflection(
            torque_from)

    def elastic_torque(self, torque_from: np.ndarray, torque_to: np.ndarray) -> np.ndarray:
        """``(..., n)`` the gearbox springs' torques (N*m) after the torques went from
        ``torque_from`` (on the mean curves) to ``torque_to`` (N*m, ``(..., n)`` each): the play
        operator's one step, ``torque_to`` itself without friction. The deflection there is the
        law's on the branch of the change, ``f(tau - s tau_f) = f(e)``."""
        torque_from = np.asarray(torque_from, dtype=float)
        torque_to = np.asarray(torque_to, dtype=float)
        friction = self.friction_torque
        return np.clip(torque_from, torque_to - friction, torque_to + friction)

    def tangent_stiffness(self, torque: np.ndarray, theta: np.ndarray) -> np.ndarray:
        """``(..., n)`` each joint's stiffness ``d tau / d dtheta`` (N*m/rad) at the gearbox
        torques ``torque`` (N*m) and link-side angles ``theta`` (rad): the law's tangent slope
        and its compensator's ``-d tau_c / d theta`` in parallel."""
        stiffness = 1.0 / self.compliance(torque)
        for joint, compensator in self.compensators.items():
            stiffness[..., joint] += compensator.stiffness(np.asarray(theta)[..., joint])
        return stiffness

    def link_torque(self, theta: np.ndarray) -> np.ndarray:
        """``(..., n)`` the compensators' torques (N*m) at the link-side angles ``theta``."""
        theta = np.asarray(theta, dtype=float)
        torque = np.zeros_like(theta)
        for joint, compensator in self.compensators.items():
            torque[..., joint] = compensator.torque(theta[..., joint])
        return torque


def joint_models_document(models: JointModels, names, uncertainty: dict | None = None) -> dict:
    """The ``joint_models`` section of ``models`` for joints ``names``; ``uncertainty`` maps a
    joint's name to its ``{"std": {...}, "interval95": {...}}``."""
    joints = {}
    for i, (name, law) in enumerate(zip(names, models.laws)):
        compensator = models.compensators.get(i)
        if law.kind == "linear" and not law.friction_torque and compensator is None:
            continue
        entry = {"law": law.kind, **law.parameters()}
        if compensator is not None:
            form = "spring" if isinstance(compensator, SpringCompensator) else "harmonic"
            values = [float(v) for v in vars(compensator).values()]
            entry["compensator"] = {"form": form, **dict(zip(COMPENSATOR_KEYS[form], values))}
        entry.update((uncertainty or {}).get(name, {}))
        joints[name] = entry
    return {"version": SCHEMA_VERSION, "joints": joints}


def parse_joint_models(section: object, names, k_theta: np.ndarray, where: str) -> JointModels:
    """The joint models of a stiffness file's ``joint_models`` section (None: all linear), for
    joints ``names`` of high-load slopes ``k_theta`` (n,); InputError naming the joint and key
    of what is wrong."""
    if section is None:
        return JointModels.linear(k_theta)
    where = f"{where}: 'joint_models'"
    if not isinstance(section, dict) or not isinstance(section.get("joints", {}), dict):
        raise InputError(f"{where} must be an object with 'version' and 'joints'")
    version = section.get("version")
    if version != SCHEMA_VERSION:
        raise InputError(f"{where}: version {version!r} is not one this reader knows "
                         f"({SCHEMA_VERSION})")
    laws = [JointLaw("linear", float(k)) for k in k_theta]
    compensators = {}
    for name, entry in section.get("joints", {}).items():
        if name not in names:
            raise InputError(f"{where}: '{name}' is not one of the joints "
                             f"({', '.join(names)})")
        i = list(names).index(name)
        at = f"{where}: {name}"
        if not isinstance(entry, dict):
            raise InputError(f"{at} must be an object with 'law'")
        laws[i] = _parse_law(entry, float(k_theta[i]), at)
        if entry.get("compensator") is not None:
            compensators[i] = _parse_compensator(entry["compensator"], f"{at}: compensator")
    return JointModels(tuple(laws), compensators)


def _number(entry: dict, key: str, where: str, positive: bool = True) -> float:
    value = entry.get(key)
    if not is_number(value, 1e15) or (positive and value <= 0):
        wanted = "a number > 0" if positive else "a finite number"
        raise InputError(f"{where}: '{key}' must be {wanted}, got {value!r}")
    return float(value)


def _parse_law(entry: dict, stiffness: float, where: str) -> JointLaw:
    kind = entry.get("law", "linear")
    if kind not in LAWS:
        raise InputError(f"{where}: law {kind!r} is not one of {', '.join(LAWS)}")
    law = _parse_gearbox(entry, kind, stiffness, where)
    if "friction_torque_nm" in entry:
        return replace(law, friction_torque=_number(entry, "friction_torque_nm", where))
    return law


def _parse_gearbox(entry: dict, kind: str, stiffness: float, where: str) -> JointLaw:
    if kind == "lost-motion":
        return JointLaw(kind, stiffness, _number(entry, "width_rad", where),
                        _number(entry, "torque_scale_nm", where))
    if kind == "multilinear":
        slopes, breakpoints = entry.get("stiffness_nm_per_rad"), entry.get("breakpoints_nm")
        if (not isinstance(slopes, list) or not isinstance(breakpoints, list)
                or len(slopes) < 2 or len(breakpoints) != len(slopes) - 1
                or not all(is_number(v, 1e15) and v > 0 for v in slopes + breakpoints)):
            raise InputError(f"{where}: a multilinear law needs 'stiffness_nm_per_rad' (two or "
                             "more numbers > 0) and 'breakpoints_nm' (one fewer, > 0)")
        if any(b <= a for a, b in zip(breakpoints, breakpoints[1:])):
            raise InputError(f"{where}: 'breakpoints_nm' must increase")
        if abs(slopes[-1] - stiffness) > 1e-6 * stiffness:
            raise InputError(f"{where}: the last of 'stiffness_nm_per_rad' ({slopes[-1]:g}) must "
                             f"be the joint's k_theta ({stiffness:g}), the high-load slope")
        return JointLaw(kind, stiffness, slopes=tuple(float(v) for v in slopes[:-1]),
                        breakpoints=tuple(float(v) for v in breakpoints))
    return JointLaw(kind, stiffness)


def _parse_compensator(entry: object, where: str):
    form = entry.get("form") if isinstance(entry, dict) else None
    if form not in COMPENSATOR_KEYS:
        raise InputError(f"{where}: 'form' must be one of {', '.join(COMPENSATOR_KEYS)}")
    positive = {"base_distance_m", "arm_distance_m"}
    values = [_number(entry, key, where, positive=key in positive)
              for key in COMPENSATOR_KEYS[form]]
    return _COMPENSATOR_CLASSES[form](*values)
