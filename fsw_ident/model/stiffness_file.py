"""The stiffness file (contract in ARCHITECTURE.md): JSON with ``joint_names`` and ``k_theta``.

``k_theta`` is in N*m/rad: a list of n values for a diagonal model, an n x n list of lists for a
full (symmetric positive-definite) one. Any other key is kept as metadata; a ``joint_models``
section (each joint's law beyond the linear spring, :mod:`fsw_ident.model.joint_laws`) is
checked when read. Readers accept any file
with the two required keys; writers go through
:func:`fsw_ident.files.atomic_write.write_text_atomic`.
"""

from __future__ import annotations

import json
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from fsw_ident.errors import InputError
from fsw_ident.files.atomic_write import write_text_atomic
from fsw_ident.files.json_text import json_text
from fsw_ident.files.provenance import file_sha256
from fsw_ident.files.readable import check_text_format, is_number
from fsw_ident.model.joint_laws import JointModels, parse_joint_models

if TYPE_CHECKING:                # an annotation only: reading a stiffness file needs no pandas
    import pandas as pd

#: Relative asymmetry tolerated in a full K_theta, against its largest entry.
SYMMETRY_TOLERANCE = 1e-9
#: The range of a joint stiffness (N*m/rad, a diagonal value or a full matrix's largest entry):
#: far beyond any arm at both ends, yet narrow enough that compliances, products and sums stay
#: finite and meaningful.
STIFFNESS_RANGE = (1e-6, 1e15)
#: Smallest ratio of a full K_theta's smallest to largest eigenvalue (below: singular).
SMALLEST_EIGENVALUE_RATIO = 1e-12
#: The most joints a stiffness file may list (an arm has a handful; a file with more is refused
#: at once).
MAX_JOINTS = 64


#: Metadata with one entry per joint, in the order of ``joint_names``, and what each entry is:
#: a standard deviation (a number >= 0 or null; of a full model a row of them), an interval (a
#: pair of numbers or null, or null) or a flag (true or false). Only lists of length n are
#: reordered with the joints.
PER_JOINT_KINDS = {"k_theta_std": "std", "k_theta_std_type_b": "std",
                   "k_theta_std_combined": "std", "relative_std": "std",
                   "interval95": "interval", "interval95_statistical": "interval",
                   "identified": "flag", "from_prior": "flag"}
PER_JOINT_KEYS = tuple(PER_JOINT_KINDS)


@dataclass(frozen=True, eq=False)
class JointStiffness:
    """Joint stiffness of an arm: ``k_theta`` (n,) diagonal or (n, n) full, N*m/rad."""

    joint_names: tuple[str, ...]
    k_theta: np.ndarray
    metadata: dict = field(default_factory=dict)

    @property
    def is_diagonal(self) -> bool:
        return self.k_theta.ndim == 1

    def matrix(self) -> np.ndarray:
        """K_theta as an (n, n) matrix, N*m/rad."""
        return np.diag(self.k_theta) if self.is_diagonal else self.k_theta.copy()

    def compliance(self) -> np.ndarray:
        """C = K_theta^-1 as an (n, n) matrix, rad/(N*m)."""
        if self.is_diagonal:
            return np.diag(1.0 / self.k_theta)
        return np.linalg.inv(self.k_theta)

    def joint_models(self, where: str = "stiffness file") -> JointModels:
        """Each joint's law (the ``joint_models`` section; linear springs of ``k_theta`` where
        the file has none). A full ``k_theta`` has no per-joint laws: it is refused."""
        section = self.metadata.get("joint_models")
        if not self.is_diagonal:
            raise InputError(f"{where}: a full k_theta has no per-joint laws")
        return parse_joint_models(section, self.joint_names, self.k_theta, where)

    def nonlinear_joint_models(self, where: str = "stiffness file") -> JointModels | None:
        """The file's joint laws when it has any beyond the linear spring (a ``joint_models``
        section not all linear), else None: the robot is ``k_theta``'s linear springs."""
        if not self.is_diagonal or self.metadata.get("joint_models") is None:
            return None
        models = self.joint_models(where)
        return None if models.is_linear else models

    @property
    def robot_name(self) -> str | None:
        """The robot the file says it is for (``robot`` as a name or as ``{"name": ...}``)."""
        robot = self.metadata.get("robot")
        if isinstance(robot, dict):
            robot = robot.get("name")
        return robot if isinstance(robot, str) else None

    def robot_mismatch(self, robot) -> str | None:
        """What says that this stiffness is for another robot than ``robot`` (a
        :class:`fsw_ident.model.robot.RobotModel`): the robot name the file records, or the
        SHA-256 of the robot file it was identified with, where the file records one and that
        file is of the kind of ``robot``'s (a URDF against a URDF: the same robot's DH table and
        URDF differ in their bytes); None when nothing does. Joints are checked by
        :meth:`for_robot`."""
        if self.robot_name is not None and self.robot_name != robot.name:
            return f"is for robot {self.robot_name}, not {robot.name}"
        recorded = self.metadata.get("robot")
        recorded = recorded if isinstance(recorded, dict) else {}
        sha256, file = recorded.get("sha256"), recorded.get("file")
        # one robot may be described twice (a URDF, a DH table): files of one kind compared
        same_kind = (not isinstance(file, str)
                     or Path(file).suffixes[-1:] == Path(robot.source).suffixes[-1:])
        if isinstance(sha256, str) and same_kind and sha256 != file_sha256(robot.source):
            return (f"was identified with another description of robot {robot.name} (a robot "
                    f"file of SHA-256 {sha256[:12]}..., not {Path(robot.source).name}'s)")
        return None

    def forced_robot_warnings(self, robot, where: str) -> list[str]:
        """The warning an output records when this stiffness (``where``: the file) is used for
        ``robot`` although it is for another (``--force-robot``), or none when it is for this
        one."""
        mismatch = self.robot_mismatch(robot)
        return [] if mismatch is None else [f"{where} {mismatch}: used anyway (--force-robot)"]

    def for_robot(self, robot, where: str, force_robot: bool = False) -> "JointStiffness":
        """This stiffness in the joint order of ``robot`` (a
        :class:`fsw_ident.model.robot.RobotModel`); InputError, starting with ``where``, when the
        file names other joints, or another robot (:meth:`robot_mismatch`) unless
        ``force_robot`` (the caller then records the mismatch in its outputs)."""
        mismatch = self.robot_mismatch(robot)
        if mismatch is not None and not force_robot:
            raise InputError(f"{where}: {mismatch}; give a stiffness file of this robot "
                             "(--force-robot uses it anyway)")
        return self.reordered(robot.joint_order(self.joint_names, where))

    def reordered(self, order: np.ndarray) -> "JointStiffness":
        """The same stiffness with joints taken in ``order`` (indices into ``joint_names``); the
        per-joint metadata (:data:`PER_JOINT_KEYS`) is reordered with it."""
        order = np.asarray(order)
        names = tuple(self.joint_names[i] for i in order)
        k = self.k_theta[order] if self.is_diagonal else self.k_theta[np.ix_(order, order)]
        metadata = dict(self.metadata)
        n = len(self.joint_names)
        def per_joint(values):
            return ([values[i] for i in order] if isinstance(values, list) and len(values) == n
                    else values)

        for key in PER_JOINT_KEYS:
            if key in metadata:
                metadata[key] = per_joint(metadata[key])
        if isinstance(metadata.get("type_b"), dict):          # each term's per-joint std
            metadata["type_b"] = {
                name: ({**term, "k_theta_std": per_joint(term.get("k_theta_std"))}
                       if isinstance(term, dict) else term)
                for name, term in metadata["type_b"].items()}
        return JointStiffness(names, k, metadata)

    def to_json(self) -> str:
        """The stiffness file's text: :func:`stiffness_document` as indented JSON."""
        return json_text(stiffness_document(self), indent=2) + "\n"

    def to_frame(self) -> pd.DataFrame:
        """One row per joint, indexed by joint name: ``k_theta`` (N*m/rad; of a full model its
        diagonal) and the per-joint metadata the file has (:data:`PER_JOINT_KEYS`; a 95 %
        interval as ``interval95_low`` and ``interval95_high``)."""
        import pandas as pd
        n = len(self.joint_names)
        columns = {"k_theta": np.diag(self.matrix())}
        for key in PER_JOINT_KEYS:
            values = self.metadata.get(key)
            if not isinstance(values, list) or len(values) != n:
                continue
            if key.startswith("interval95"):
                columns[f"{key}_low"] = [np.nan if v is None else v[0] for v in values]
                columns[f"{key}_high"] = [np.nan if v is None else v[1] for v in values]
            elif all(not isinstance(v, list) for v in values):
                columns[key] = [np.nan if v is None else v for v in values]
        return pd.DataFrame(columns, index=pd.Index(self.joint_names, name="joint"))


def parse_stiffness(document: object, where: str) -> JointStiffness:
    """Check a decoded stiffness document; ``where`` names it in error messages."""
    if not isinstance(document, dict):
        raise InputError(f"{where}: expected a JSON object with 'joint_names' and 'k_theta'")
    for key in ("joint_names", "k_theta"):
        if key not in document:
            raise InputError(f"{where}: missing key '{key}'")
    names = document["joint_names"]
    if not isinstance(names, list) or not names:
        raise InputError(f"{where}: 'joint_names' must be a list of joint names")
    if len(names) > MAX_JOINTS:
        raise InputError(f"{where}: lists {len(names)} joints, more than the {MAX_JOINTS} a "
                         "stiffness file may have")
    if not all(isinstance(name, str) and name for name in names):
        raise InputError(f"{where}: 'joint_names' must be a list of joint names")
    duplicated = sorted(name for name, count in Counter(names).items() if count > 1)
    if duplicated:
        raise InputError(f"{where}: joint(s) {', '.join(duplicated)} listed twice")
    n = len(names)
    k = _stiffness_values(document["k_theta"], n, where)
    low, high = STIFFNESS_RANGE
    if k.ndim == 1:
        bad = [f"{names[i]} ({k[i]:g})" for i in np.flatnonzero(k <= 0)]
        if bad:
            raise InputError(f"{where}: stiffness must be positive: {', '.join(bad)}")
        bad = [f"{names[i]} ({k[i]:g})" for i in np.flatnonzero((k < low) | (k > high))]
        if bad:
            raise InputError(f"{where}: stiffness outside {low:g} .. {high:g} N*m/rad: "
                             f"{', '.join(bad)}")
    else:
        largest = np.abs(k).max()
        if largest > high:
            raise InputError(f"{where}: full 'k_theta' has an entry of {largest:g}, beyond "
                             f"{high:g} N*m/rad")
        if np.abs(k - k.T).max() > SYMMETRY_TOLERANCE * largest:
            raise InputError(f"{where}: full 'k_theta' is not symmetric")
        k = 0.5 * (k + k.T)
        eigenvalues = np.linalg.eigvalsh(k)
        if eigenvalues[0] <= 0:
            raise InputError(f"{where}: full 'k_theta' is not positive definite")
        if eigenvalues[0] < max(low, SMALLEST_EIGENVALUE_RATIO * eigenvalues[-1]):
            raise InputError(f"{where}: full 'k_theta' is nearly singular (eigenvalues "
                             f"{eigenvalues[0]:.3g} .. {eigenvalues[-1]:.3g} N*m/rad)")
    metadata = {key: value for key, value in document.items()
                if key not in ("joint_names", "k_theta")}
    _check_per_joint(metadata, n, where)
    if metadata.get("joint_models") is not None:
        if k.ndim != 1:
            raise InputError(f"{where}: 'joint_models' needs a diagonal 'k_theta'")
        parse_joint_models(metadata["joint_models"], names, k, where)
    return JointStiffness(tuple(names), k, metadata)


def _check_per_joint(metadata: dict, n: int, where: str) -> None:
    """InputError naming the key unless each per-joint entry the file has (:data:`PER_JOINT_KEYS`)
    is n values of its kind: a file whose std is a number or two values for six joints would
    otherwise be compared joint by joint with the wrong numbers."""
    def std(value) -> bool:
        return value is None or (is_number(value) and value >= 0)

    def valid(value, kind) -> bool:
        if kind == "flag":
            return isinstance(value, bool)
        if kind == "interval":
            return value is None or (isinstance(value, list) and len(value) == 2
                                     and all(v is None or is_number(v) for v in value))
        return std(value) or (isinstance(value, list) and len(value) == n
                              and all(map(std, value)))

    for key, kind in PER_JOINT_KINDS.items():
        values = metadata.get(key)
        if values is None:
            continue
        if not (isinstance(values, list) and len(values) == n
                and all(valid(value, kind) for value in values)):
            wanted = {"std": "numbers >= 0 (or null)", "interval": "[low, high] pairs",
                      "flag": "true or false values"}[kind]
            raise InputError(f"{where}: '{key}' must be {n} {wanted}, one per joint")



def _stiffness_values(value: object, n: int, where: str) -> np.ndarray:
    """``k_theta`` as n numbers or an n x n list of lists of numbers (JSON ``true`` is not a
    number, nor is an integer beyond the float range), as a finite float array."""
    wanted = f"'k_theta' must be {n} numbers or a {n}x{n} matrix for {n} joints"

    def is_number(x) -> bool:
        return isinstance(x, (int, float)) and not isinstance(x, bool)

    if not isinstance(value, list):
        raise InputError(f"{where}: {wanted}")
    if all(is_number(x) for x in value):
        if len(value) != n:
            raise InputError(f"{where}: {wanted}, got {len(value)} numbers")
    elif all(isinstance(row, list) and all(is_number(x) for x in row) for row in value):
        if len(value) != n or any(len(row) != n for row in value):
            raise InputError(f"{where}: {wanted}, got {len(value)} rows of "
                             f"{', '.join(sorted({str(len(row)) for row in value}))}")
    else:
        raise InputError(f"{where}: {wanted} (every value a number)")
    try:
        k = np.array(value, dtype=float)
    except OverflowError:
        raise InputError(f"{where}: 'k_theta' has an integer beyond the range of numbers") from None
    if not np.all(np.isfinite(k)):
        raise InputError(f"{where}: 'k_theta' has values that are not finite")
    return k


def read_stiffness(path: str | Path) -> JointStiffness:
    """Read and check a stiffness file."""
    path = Path(path)
    try:
        data = path.read_bytes()
        check_text_format(data, f"stiffness file {path}", "a stiffness file (JSON)")
        text = data.decode("utf-8")
    except FileNotFoundError:
        raise InputError(f"stiffness file {path}: no such file") from None
    except (OSError, UnicodeDecodeError) as error:
        raise InputError(f"stiffness file {path}: cannot be read ({error})") from None
    try:
        document = json.loads(text)
    except json.JSONDecodeError as error:
        raise InputError(f"stiffness file {path}: not valid JSON (line {error.lineno}: "
                         f"{error.msg})") from None
    except RecursionError:
        raise InputError(f"stiffness file {path}: nested too deeply to be a stiffness "
                         "file") from None
    except ValueError as error:            # e.g. an integer of more digits than Python reads
        raise InputError(f"stiffness file {path}: not usable JSON ({error})") from None
    return parse_stiffness(document, f"stiffness file {path}")


def stiffness_document(stiffness: JointStiffness) -> dict:
    """The JSON-ready document of a stiffness: required keys first, then the metadata."""
    return {"joint_names": list(stiffness.joint_names),
            "k_theta": stiffness.k_theta.tolist(), **stiffness.metadata}


def write_stiffness(path: str | Path, stiffness: JointStiffness, overwrite: bool = False,
                    option: str = "--out") -> Path:
    """Write a stiffness file atomically; an existing file is kept unless ``overwrite``;
    ``option`` names the flag to change in a refusal."""
    return write_text_atomic(path, stiffness.to_json(), overwrite=overwrite, option=option)


def nominal_stiffness_path(robot_path: str | Path) -> Path:
    """The nominal stiffness file a robot ships with: ``NAME.stiffness.json`` beside
    ``NAME.urdf`` or ``NAME.mdh.toml`` (it may not exist)."""
    robot_path = Path(robot_path)
    stem = robot_path.name.split(".")[0]
    return robot_path.with_name(f"{stem}.stiffness.json")
