"""Robot models: a serial revolute arm loaded with Pinocchio from a URDF or a modified-DH table.

Both sources give the same :class:`RobotModel`: joint names, limits (rad), named frames and the
batched kinematics of :mod:`fsw_ident.model.kinematics`. The Pinocchio model is kept for callers
that need its algorithms (gravity torques, collision); the batched kinematics are extracted from it
once.

Modified-DH tables (Craig's convention) are TOML files::

    name = "my_robot"
    length_unit = "mm"          # or "m"
    angle_unit = "deg"          # or "rad"
    tcp_frame = "tcp"           # optional, default: a frame named "tcp", else the last frame

    [[joints]]                  # one per joint, base to tip
    name = "joint_1"
    alpha = 0.0                 # alpha_{i-1}: twist about x_{i-1}
    a = 0.0                     # a_{i-1}: distance along x_{i-1}
    d = 1045.0                  # d_i: offset along z_i
    theta_offset = 0.0          # theta_i = theta_offset + sign * q_i
    sign = -1                   # optional, default 1
    lower = -185.0
    upper = 185.0

    [[frames]]                  # optional tool frames
    name = "flange"
    parent = "joint_6"          # a joint or an earlier frame
    xyz = [0.0, 0.0, 0.0]       # in length_unit
    rpy = [0.0, 0.0, 0.0]       # roll, pitch, yaw as in URDF, in angle_unit

so that ``T_i = Rx(alpha) Tx(a) Rz(theta_i) Tz(d)``.
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from fsw_ident.errors import InputError
from fsw_ident.files.readable import check_readable
from fsw_ident.model import kinematics

#: Pinocchio's revolute joint models, the only joints of the toolkit's chains.
_REVOLUTE = {"JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned"}


@dataclass(frozen=True)
class Frame:
    """A named frame rigidly attached to joint ``parent`` (0-based, -1 for the robot base)."""

    name: str
    parent: int
    rotation: np.ndarray
    translation: np.ndarray


@dataclass(frozen=True, eq=False)
class RobotModel:
    """A serial arm of revolute joints. Angles in rad, lengths in m, world = robot base frame."""

    name: str
    source: Path
    pin_model: pin.Model
    joint_names: tuple[str, ...]
    lower_limits: np.ndarray
    upper_limits: np.ndarray
    chain: kinematics.Chain
    frames: dict[str, Frame]
    tcp_frame: str

    @property
    def n_joints(self) -> int:
        return len(self.joint_names)

    def frame(self, name: str | None = None) -> Frame:
        """The frame called ``name`` (default: the TCP frame)."""
        name = self.tcp_frame if name is None else name
        try:
            return self.frames[name]
        except KeyError:
            raise InputError(f"robot {self.name}: no frame named '{name}' "
                             f"(frames: {', '.join(self.frames)})") from None

    def frame_pose(self, q, frame: str | None = None):
        """World rotation ``(..., 3, 3)`` and position ``(..., 3)`` (m) of a frame."""
        f = self.frame(frame)
        return kinematics.frame_pose(self.chain, q, f.parent, f.rotation, f.translation)

    def jacobian(self, q, frame: str | None = None) -> np.ndarray:
        """``(..., 6, n)`` Jacobian of a frame's origin, world-aligned, linear part first."""
        f = self.frame(frame)
        return kinematics.jacobian(self.chain, q, f.parent, f.translation)

    def wrench_torque_map(self, q, frame: str | None = None) -> np.ndarray:
        """``(..., n, 6)`` joint torques per unit wrench in the frame's axes at its origin."""
        f = self.frame(frame)
        return kinematics.wrench_torque_map(self.chain, q, f.parent, f.rotation, f.translation)

    def kinematic_hessian(self, q, frame: str | None = None) -> np.ndarray:
        """``(..., n, 6, n)`` derivatives of :meth:`jacobian` with respect to each joint angle."""
        f = self.frame(frame)
        return kinematics.kinematic_hessian(self.chain, q, f.parent, f.translation)

    def limit_violations(self, q) -> list[tuple[int, float]]:
        """``(joint index, angle)`` of every angle of one pose ``q`` outside the joint limits."""
        q = np.asarray(q, dtype=float)
        outside = (q < self.lower_limits) | (q > self.upper_limits)
        return [(int(i), float(q[i])) for i in np.flatnonzero(outside)]

    def joint_order(self, names, where: str) -> np.ndarray:
        """Index into ``names`` for each of the robot's joints, in the robot's order.

        ``where`` (a file or topic) starts the error message when the names do not match.
        """
        names = list(names)
        unknown = [name for name in names if name not in self.joint_names]
        if unknown:
            raise InputError(f"{where}: joint(s) {', '.join(unknown)} are not joints of robot "
                             f"{self.name} (its joints: {', '.join(self.joint_names)})")
        missing = [name for name in self.joint_names if name not in names]
        if missing:
            raise InputError(f"{where}: no value for joint(s) {', '.join(missing)} "
                             f"of robot {self.name}")
        return np.array([names.index(name) for name in self.joint_names])


def load_robot(path: str | Path) -> RobotModel:
    """Load a robot from a ``.urdf`` file or a modified-DH ``.toml`` table."""
    path = Path(path)
    check_readable([path], "robot file")
    if path.suffix.lower() == ".urdf":
        return load_urdf(path)
    if path.suffix.lower() == ".toml":
        return load_mdh_table(path)
    raise InputError(f"robot file {path}: expected a .urdf or a modified-DH .toml file")


def load_urdf(path: str | Path) -> RobotModel:
    """Load a serial revolute arm from a URDF file with Pinocchio."""
    path = Path(path)
    try:
        model = pin.buildModelFromUrdf(str(path))
    except (ValueError, RuntimeError) as error:
        reason = " ".join(str(error).split()) or type(error).__name__
        raise InputError(f"robot URDF {path} does not load: {reason}") from None
    return robot_from_pinocchio(model, path, tcp_frame=None)


def robot_from_pinocchio(model: pin.Model, source: Path, tcp_frame: str | None) -> RobotModel:
    """Wrap a Pinocchio model of a serial revolute arm, checking that it is one."""
    names = tuple(model.names[1:])
    if not names:
        raise InputError(f"robot {source}: has no moving joints")
    rotations, translations, axes = [], [], []
    for index in range(1, model.njoints):
        joint, name = model.joints[index], model.names[index]
        axis = revolute_axis(joint)
        if axis is None:
            raise InputError(f"robot {source}: joint '{name}' is "
                             f"{joint.shortname().removeprefix('JointModel')}; "
                             "only limited revolute joints are supported")
        if model.parents[index] != index - 1:
            raise InputError(f"robot {source}: joint '{name}' branches off the chain; "
                             "only serial arms are supported")
        placement = model.jointPlacements[index]
        rotations.append(placement.rotation.copy())
        translations.append(placement.translation.copy())
        axes.append(axis)
    lower = np.array(model.lowerPositionLimit, dtype=float)
    upper = np.array(model.upperPositionLimit, dtype=float)
    for name, low, high in zip(names, lower, upper):
        if not (np.isfinite(low) and np.isfinite(high) and low < high):
            raise InputError(f"robot {source}: joint '{name}' has no valid limits "
                             f"({low:g} .. {high:g} rad)")
    frames = {}
    for frame in model.frames:
        if frame.name == "universe":
            continue
        frames[frame.name] = Frame(frame.name, int(frame.parentJoint) - 1,
                                   frame.placement.rotation.copy(),
                                   frame.placement.translation.copy())
    if tcp_frame is None:
        tcp_frame = "tcp" if "tcp" in frames else _last_body_frame(model)
    elif tcp_frame not in frames:
        raise InputError(f"robot {source}: tcp_frame '{tcp_frame}' is not one of its frames")
    chain = kinematics.Chain(np.array(rotations), np.array(translations), np.array(axes))
    return RobotModel(model.name or source.stem, source, model, names, lower, upper, chain,
                      frames, tcp_frame)


def revolute_axis(joint: pin.JointModel) -> np.ndarray | None:
    """Unit axis ``(3,)`` of a Pinocchio revolute joint in its own frame; None for a joint of
    another kind."""
    kind = joint.shortname()
    if kind not in _REVOLUTE:
        return None
    if kind == "JointModelRevoluteUnaligned":
        axis = np.array(joint.extract().axis, dtype=float)
    else:
        axis = np.eye(3)["XYZ".index(kind[-1])]
    return axis / np.linalg.norm(axis)


def _last_body_frame(model: pin.Model) -> str:
    bodies = [f for f in model.frames if f.type == pin.FrameType.BODY]
    deepest = max(bodies, key=lambda f: (f.parentJoint, list(model.frames).index(f)))
    return deepest.name


def load_mdh_table(path: str | Path) -> RobotModel:
    """Build a robot from a modified-DH TOML table (format in the module docstring)."""
    path = Path(path)
    try:
        table = tomllib.loads(path.read_text(encoding="utf-8"))
    except (ValueError, UnicodeDecodeError) as error:      # TOMLDecodeError is a ValueError
        raise InputError(f"robot table {path}: not valid TOML ({error})") from None
    except RecursionError:
        raise InputError(f"robot table {path}: nested too deeply to be a robot table") from None
    length = _unit(table, "length_unit", {"m": 1.0, "mm": 1e-3}, path)
    angle = _unit(table, "angle_unit", {"rad": 1.0, "deg": np.pi / 180.0}, path)
    joints = table.get("joints")
    if not isinstance(joints, list) or not joints:
        raise InputError(f"robot table {path}: needs a [[joints]] list")
    model = pin.Model()
    model.name = str(table.get("name", path.stem))
    parent = 0
    for number, row in enumerate(joints, start=1):
        where = f"robot table {path}: joint {number}"
        name = _field(row, "name", str, where)
        alpha, a, d, offset = (_field(row, key, float, where)
                               for key in ("alpha", "a", "d", "theta_offset"))
        sign = _field(row, "sign", float, where, default=1.0)
        if sign not in (1.0, -1.0):
            raise InputError(f"{where}: sign must be 1 or -1")
        alpha, offset, a, d = alpha * angle, offset * angle, a * length, d * length
        rotation = _rot_x(alpha) @ _rot_z(offset)
        translation = np.array([a, 0.0, 0.0]) + _rot_x(alpha) @ np.array([0.0, 0.0, d])
        lower, upper = (_field(row, key, float, where) * angle for key in ("lower", "upper"))
        if not lower < upper:
            raise InputError(f"{where}: 'lower' must be below 'upper'")
        parent = model.addJoint(parent, pin.JointModelRevoluteUnaligned(np.array([0, 0, sign])),
                                pin.SE3(rotation, translation), name,
                                np.array([1e9]), np.array([1e3]),
                                np.array([lower]), np.array([upper]))
        model.appendBodyToJoint(parent, pin.Inertia.Zero(), pin.SE3.Identity())
        model.addJointFrame(parent)
        model.addBodyFrame(f"link_{number}", parent, pin.SE3.Identity(), -1)
    for row in table.get("frames", []):
        where = f"robot table {path}: frame {row.get('name', '?')}"
        name = _field(row, "name", str, where)
        parent_name = _field(row, "parent", str, where)
        if not model.existFrame(parent_name):
            raise InputError(f"{where}: parent '{parent_name}' is not a joint or earlier frame")
        parent_id = model.getFrameId(parent_name)
        parent_frame = model.frames[parent_id]
        xyz = np.array(_vector(row, "xyz", where)) * length
        rpy = np.array(_vector(row, "rpy", where)) * angle
        local = pin.SE3(pin.rpy.rpyToMatrix(rpy), xyz)
        model.addFrame(pin.Frame(name, parent_frame.parentJoint, parent_id,
                                 parent_frame.placement * local, pin.FrameType.OP_FRAME))
    return robot_from_pinocchio(model, path, tcp_frame=table.get("tcp_frame"))


def _unit(table, key, choices, path):
    unit = table.get(key)
    if unit not in choices:
        raise InputError(f"robot table {path}: {key} must be one of {', '.join(choices)}")
    return choices[unit]


def _field(row, key, kind, where, default=None):
    if key not in row:
        if default is not None:
            return default
        raise InputError(f"{where}: missing '{key}'")
    value = row[key]
    if kind is float and isinstance(value, (int, float)) and not isinstance(value, bool):
        return _table_number(value, key, where)
    if kind is str and isinstance(value, str):
        return value
    raise InputError(f"{where}: '{key}' must be a {'number' if kind is float else 'string'}")


def _vector(row, key, where):
    value = row.get(key, [0.0, 0.0, 0.0])
    if (not isinstance(value, list) or len(value) != 3
            or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)):
        raise InputError(f"{where}: '{key}' must be a list of 3 numbers")
    return [_table_number(v, key, where) for v in value]


#: The largest magnitude of a number in a modified-DH table (a length in mm or an angle in deg
#: is far below it).
LARGEST_TABLE_NUMBER = 1e6


def _table_number(value, key, where) -> float:
    """A finite number of plausible magnitude from the table, else one line naming the key."""
    try:
        number = float(value)
    except OverflowError:
        number = float("inf")
    if not np.isfinite(number):
        raise InputError(f"{where}: '{key}' must be a finite number, got {value}")
    if abs(number) > LARGEST_TABLE_NUMBER:
        raise InputError(f"{where}: '{key}' = {value:g} is beyond {LARGEST_TABLE_NUMBER:g} in "
                         "magnitude; check the units")
    return number


def _rot_x(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _rot_z(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
