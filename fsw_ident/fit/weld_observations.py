"""What a production weld observes of the joint stiffness, and how much it tells.

During a weld the robot moves along the seam and the process force never rests, so there are no
plateaus to compare. Instead every sample is used, window by window (:data:`WINDOW_S`). Within a
window the model of the fit (:mod:`fsw_ident.fit.observations`) holds sample by sample,

    y_k = M_k D_k s + a + b (t_k - t_mean),

with ``y`` the measured deflection (link minus motor angles, or the tracker target's position
less its place at the motor-side angles), ``M`` the identity or the target's Jacobian, ``D_k``
the diagonal of the deflections the current stiffness predicts, ``C tau_k``
(:func:`fsw_ident.fit.observations.predicted_joint_deflection`; a joint law would predict them
instead), and ``s`` the scale of each joint's compliance the weld implies (1: the robot is as
the stiffness says). ``tau = J_s(theta)^T W - g(theta)`` is the joint torque of the measured
wrench at the link-side angles less the gravity torque (the robot model's), as the equilibrium
``K (theta - q) = J^T W - g(theta)`` has it: the arm's own sag as the pose changes is predicted,
not left to the windows (it bends where the robot starts to move, as the traverse force comes
on, and a straight line would not take it out).

``a + b t``: what changes slowly within a window and is not modelled (the F/T sensor's bias and
the tool's weight if the sensor was not tared with it, an encoder's offset, the gravity model's
error) is taken out by removing each window's straight line from ``y`` and from the design
alike (Frisch-Waugh: the least squares of the rest is that of the whole model), so only what
the force changes within a second or so identifies: the spindle's fluctuation of the forging
force, the ramps and the steps of the plunge, traverse and exit.

The information matrix of ``s`` is ``I = sum A^T A / sigma^2`` over the set-ups, ``sigma`` each
set-up's per-sample noise estimated from its residuals (white noise: encoder or tracker); the
weld's estimate is ``I^-1 A^T y / sigma^2``, its covariance ``I^-1``
(:func:`fsw_ident.fit.stiffness_fit.parameter_covariance`: no variance where the welds give no
information). A wrench sample that jumps from both its neighbours (a loose cable's spike, a step
of the force) is left out before the wrench is interpolated at the deflection's stamps (by a
cubic spline), the deflection's samples near it are not compared, and samples whose
residual is beyond :data:`OUTLIER` robust standard deviations are left out and the windows
fitted again. The information of
several welds adds up.

A weld is compared a segment at a time (:data:`SEGMENT_S`, a whole number of windows on one
grid from the wrench's first sample): each segment's spikes, wrench noise, outliers and
per-sample noise are its own, and the segments' information adds up as the welds' does. So a
weld read a batch of chunks at a time (:func:`streamed_weld_information`, bounded memory) gives
what it gives read whole (:func:`weld_information`), and a noise that changes over a long weld
is weighed where it is.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from fsw_ident.errors import InputError
from fsw_ident.fit.observations import predicted_joint_deflection
from fsw_ident.fit.stiffness_fit import parameter_covariance
from fsw_ident.logs.recording_series import RecordingSeries, SeriesStream, series_segments
from fsw_ident.model.gravity import gravity_torque
from fsw_ident.model.robot import RobotModel

#: Length of a window (s): ten periods of a 600 rpm spindle, a few mm of seam.
WINDOW_S = 1.0
#: Fewest samples a window needs to count.
MIN_WINDOW_SAMPLES = 10
#: Residuals beyond this many robust standard deviations are outliers.
OUTLIER = 6.0
#: Deflection samples closer than this many wrench sample periods to a wrench sample left out
#: (a spike, a step) are not compared.
SPIKE_MARGIN = 8
#: A joint counts as turned by the process force when its torque's RMS within the windows is
#: this many times what the wrench's noise makes (the noise then biases its scale by 1 %).
TORQUE_SIGNIFICANCE = 10.0
#: A weld is compared a segment of about this long at a time (s; a whole number of windows):
#: each segment's spikes, noise and outliers its own, their information summed, so that a weld
#: of any length is read in bounded memory (:class:`fsw_ident.logs.recording_series.
#: SeriesStream`) and gives what it gives read whole.
SEGMENT_S = 30.0
#: A segment reads the other topics this far beyond its ends (s), for the interpolation at its
#: samples and the spikes near them (:data:`SPIKE_MARGIN` wrench periods).
MARGIN_S = 0.5
#: The set-ups a weld may observe, by name, and the unit of their samples.
SETUPS = {"joint_deflection": "rad", "tracker": "m"}


@dataclass
class SetupRows:
    """One set-up's samples after the windows' lines are taken out: ``design`` (K, d, n) and
    ``target`` (K, d); ``window`` (K,) their window; ``kept`` (K,) not outliers; ``sigma`` the
    per-sample noise (m or rad) the residuals show."""

    name: str
    design: np.ndarray
    target: np.ndarray
    window: np.ndarray
    kept: np.ndarray
    sigma: float


@dataclass
class WeldInformation:
    """What one weld (or several, summed) tells of the scales ``s`` of the joints' compliance:
    ``information`` (n, n) and ``moment`` (n,) (``I`` and ``A^T y / sigma^2``), and per joint
    the RMS of the wrench's torque within the windows and of the part of it the wrench's noise
    makes (N*m), and
    of the deflection the current stiffness predicts (rad); how many samples and windows were
    used, each set-up's noise; how the process force lies to each joint's axis
    (:func:`force_line_summary`): ``line_distance`` (n,) m and ``line_angle`` (n,) rad,
    ``force_rms`` the RMS of its magnitude within the windows (N) and ``line_weight`` what the
    lines of several are weighted by."""

    joint_names: tuple[str, ...]
    information: np.ndarray
    moment: np.ndarray
    torque_rms: np.ndarray
    torque_noise_rms: np.ndarray
    predicted_rms: np.ndarray
    samples: int
    rejected: int
    windows: int
    sigma: dict[str, float]
    welds: int = 1
    line_distance: np.ndarray | None = None
    line_angle: np.ndarray | None = None
    force_rms: float = np.nan
    line_weight: float = 0.0

    def __add__(self, other: "WeldInformation") -> "WeldInformation":
        total = max(self.samples + other.samples, 1)

        def rms(a, b):
            return np.sqrt((self.samples * a ** 2 + other.samples * b ** 2) / total)

        def mean(a, b):
            if a is None or b is None:
                return None
            weights = np.array([self.line_weight, other.line_weight])
            if weights.sum() <= 0:
                return a
            both = np.array([a, b])
            known = np.isfinite(both) & (weights[:, None] > 0)
            with np.errstate(invalid="ignore"):
                return (np.sum(np.where(known, both * weights[:, None], 0.0), axis=0)
                        / np.sum(known * weights[:, None], axis=0))
        sigma = {name: float(rms(self.sigma[name], other.sigma[name]))
                 if name in self.sigma and name in other.sigma
                 else self.sigma.get(name, other.sigma.get(name))
                 for name in {**self.sigma, **other.sigma}}
        return WeldInformation(self.joint_names, self.information + other.information,
                               self.moment + other.moment,
                               rms(self.torque_rms, other.torque_rms),
                               rms(self.torque_noise_rms, other.torque_noise_rms),
                               rms(self.predicted_rms, other.predicted_rms),
                               self.samples + other.samples, self.rejected + other.rejected,
                               self.windows + other.windows,
                               sigma, self.welds + other.welds,
                               mean(self.line_distance, other.line_distance),
                               mean(self.line_angle, other.line_angle),
                               float(rms(self.force_rms, other.force_rms)),
                               self.line_weight + other.line_weight)

    @property
    def turned(self) -> np.ndarray:
        """(n,) the joints the process force turns: their torque's RMS within the windows
        beyond :data:`TORQUE_SIGNIFICANCE` times what the wrench's noise alone makes (below,
        the noise itself would pass for information, and bias ``s`` towards zero)."""
        return self.torque_rms > TORQUE_SIGNIFICANCE * self.torque_noise_rms

    def scale(self) -> tuple[np.ndarray, np.ndarray]:
        """``s`` (n,) and its covariance (n, n): infinite variance (and ``s`` NaN) for a
        joint the force does not turn (:attr:`turned`) or the welds give no information on."""
        n = len(self.moment)
        turned = np.flatnonzero(self.turned)
        covariance = np.full((n, n), 0.0)
        np.fill_diagonal(covariance, np.inf)
        estimate = np.full(n, np.nan)
        if turned.size:
            block = np.ix_(turned, turned)
            covariance[block] = parameter_covariance(self.information[block], 1.0)
            reached = turned[np.isfinite(np.diag(covariance)[turned])]
            if reached.size:
                estimate[reached] = np.linalg.solve(self.information[np.ix_(reached, reached)],
                                                    self.moment[reached])
        return estimate, covariance


def window_index(stamp: np.ndarray, window_s: float = WINDOW_S,
                 origin: float | None = None) -> np.ndarray:
    """``(K,)`` the window of each (sorted) time, s: windows of ``window_s`` from ``origin``
    (default: the first time)."""
    origin = stamp[0] if origin is None else origin
    return np.floor((stamp - origin) / window_s).astype(np.int64)


def detrended(values: np.ndarray, stamp: np.ndarray, window: np.ndarray) -> np.ndarray:
    """``values (K, ...)`` less, in each window (``window (K,)`` non-decreasing), its least-
    squares straight line in time ``stamp (K,)`` s."""
    starts = np.flatnonzero(np.r_[True, window[1:] != window[:-1]])
    counts = np.diff(np.r_[starts, len(window)])
    flat = values.reshape(len(values), -1)
    centred_time = stamp - np.repeat(np.add.reduceat(stamp, starts) / counts, counts)
    centred = flat - np.repeat(np.add.reduceat(flat, starts, axis=0) / counts[:, None], counts,
                               axis=0)
    spread = np.maximum(np.add.reduceat(centred_time ** 2, starts), 1e-300)
    slope = np.add.reduceat(centred_time[:, None] * centred, starts, axis=0) / spread[:, None]
    return (centred - centred_time[:, None] * np.repeat(slope, counts, axis=0)).reshape(
        values.shape)


def _jumps(values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Each inner sample's distance from its neighbours' mean ``(K - 2, d)``, and its robust
    standard deviation per component (d,)."""
    jump = values[1:-1] - 0.5 * (values[:-2] + values[2:])
    return jump, 1.4826 * np.median(np.abs(jump), axis=0)


def sample_noise(values: np.ndarray) -> np.ndarray:
    """(d,) the per-sample standard deviation of white noise on a smooth series ``(K, d)``,
    robustly, from its fourth differences (their variance is 70 times the noise's; a 10 Hz
    fluctuation sampled at 1 kHz adds 1.6e-5 of its amplitude to them)."""
    if len(values) < 5:
        return np.zeros(values.shape[1])
    return 1.4826 * np.median(np.abs(np.diff(values, n=4, axis=0)), axis=0) / np.sqrt(70.0)


def without_spikes(stamp: np.ndarray, values: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The samples of a wrench series ``values (K, 6)`` at ``stamp (K,)`` less those that jump
    from both neighbours (a loose cable's spike, either side of a step of the force): their
    distance from the neighbours' mean beyond :data:`OUTLIER` robust standard deviations of
    that distance in a force or torque component; and the times of those left out. A smooth
    force (its curvature between samples far below the noise) is kept whole."""
    if len(stamp) < 3:
        return stamp, values, stamp[:0]
    jump, spread = _jumps(values)
    spike = np.r_[False, np.any(np.abs(jump) > OUTLIER * np.maximum(spread, 1e-300), axis=1),
                  False]
    return stamp[~spike], values[~spike], stamp[spike]


def far_from(stamp: np.ndarray, events: np.ndarray, distance: float) -> np.ndarray:
    """Which of ``stamp`` lie ``distance`` (s) or further from every one of the sorted times
    ``events``."""
    if len(events) == 0:
        return np.ones(len(stamp), dtype=bool)
    after = np.clip(np.searchsorted(events, stamp), 1, len(events) - 1)
    nearest = np.minimum(np.abs(stamp - events[after - 1]), np.abs(events[after] - stamp))
    if len(events) == 1:
        nearest = np.abs(stamp - events[0])
    return nearest >= distance


def _on(stamp: np.ndarray, own_stamp: np.ndarray, values: np.ndarray) -> np.ndarray:
    """``values (N, d)`` sampled at ``own_stamp`` interpolated at ``stamp``."""
    return np.column_stack([np.interp(stamp, own_stamp, column) for column in values.T])


def _smoothly_on(stamp: np.ndarray, own_stamp: np.ndarray, values: np.ndarray) -> np.ndarray:
    """``values (N, d)`` sampled at ``own_stamp`` at the times ``stamp``, by a cubic spline:
    straight lines between the samples would shrink the spindle's fluctuation (by up to
    ``(omega h)^2 / 8``, 5e-4 at 10 Hz and 1 kHz), and with it the stiffness the weld implies."""
    from scipy.interpolate import CubicSpline
    own_stamp, first = np.unique(own_stamp, return_index=True)
    return CubicSpline(own_stamp, values[first], axis=0, extrapolate=False)(stamp)


def _covered(stamp: np.ndarray, *others: np.ndarray) -> np.ndarray:
    """Which of ``stamp`` lie within the span every one of ``others`` covers."""
    inside = np.ones(len(stamp), dtype=bool)
    for other in others:
        inside &= (stamp >= other[0]) & (stamp <= other[-1])
    return inside


def setup_samples(series: RecordingSeries, robot: RobotModel, compliance: np.ndarray,
                  setup: str, target_frame: str | None = None,
                  span: tuple[float, float] = (-np.inf, np.inf)) -> tuple[np.ndarray, ...]:
    """One set-up's samples on its own stamps: ``stamp (K,)``, the measurement ``y (K, d)``,
    ``M (K, d, n)``, the joint torques of the wrench ``J_s^T W`` and with gravity's,
    ``tau (K, n)`` N*m, and the standard deviation of each torque that the wrench's noise makes
    ``(K, n)`` N*m. The link-side angles (where the wrench's and the target's Jacobians and
    the gravity torque are taken) are the measured ones with joint-side encoders, those
    ``compliance`` (n, n) predicts with a tracker. Only the set-up's samples within ``span``
    (s, from its start to before its end) are compared; the others topics' beyond it are read
    for the interpolation."""
    where = f"{series.source.path}"
    joints, wrench = series.joint_states, series.wrench
    if wrench.frame_id not in robot.frames:
        raise InputError(f"{where}: topic {wrench.topic}: header.frame_id '{wrench.frame_id}' "
                         f"is not a frame of robot {robot.name}")
    measured = series.joint_deflection if setup == "joint_deflection" else series.tracker
    clean_stamp, clean, left_out = without_spikes(wrench.stamp, wrench.values)
    period = float(np.median(np.diff(wrench.stamp))) if len(wrench.stamp) > 1 else 0.0
    # no sample where the wrench is interpolated across a spike or a step (a cubic rings
    # there, by about a quarter less from one sample to the next)
    inside = (_covered(measured.stamp, joints.stamp, wrench.stamp)
              & far_from(measured.stamp, left_out, SPIKE_MARGIN * period)
              & (measured.stamp >= span[0]) & (measured.stamp < span[1]))
    stamp = measured.stamp[inside]
    q = _on(stamp, joints.stamp, joints.position)
    n = robot.n_joints
    load = _smoothly_on(stamp, clean_stamp, clean)
    if setup == "joint_deflection":
        y = measured.position[inside]
        theta = q + y
        mapping = np.broadcast_to(np.eye(n), (len(stamp), n, n))
    else:
        target_frame = target_frame or wrench.frame_id
        tracker = robot.frame(measured.frame_id) if measured.frame_id in robot.frames else None
        if tracker is None or tracker.parent != -1:
            raise InputError(f"{where}: topic {measured.topic}: frame '{measured.frame_id}' is "
                             f"not a frame of robot {robot.name} fixed to its base; monitoring "
                             "reads a tracker registered to the robot")
        robot.frame(target_frame)
        points = measured.values[inside] @ tracker.rotation.T + tracker.translation
        _, at_motor_side = robot.frame_pose(q, target_frame)
        y = points - at_motor_side
        # the link side as the stiffness predicts it, K (theta - q) = J^T W - g(q)
        torque = np.einsum("kir,kr->ki", robot.wrench_torque_map(q, wrench.frame_id), load)
        theta = q + predicted_joint_deflection(compliance, torque - gravity_torque(robot, q))
        mapping = robot.jacobian(theta, target_frame)[:, :3, :]
    to_torque = robot.wrench_torque_map(theta, wrench.frame_id)
    load_torque = np.einsum("kir,kr->ki", to_torque, load)
    noise = np.sqrt(np.einsum("kir,r->ki", to_torque ** 2, sample_noise(clean) ** 2))
    return stamp, y, mapping, load_torque, load_torque - gravity_torque(robot, theta), noise


#: The samples whose force is at least this share of the weld's largest describe how it lies to
#: the joints (the plunge's and the exit's ramps left out).
LOADED_SHARE = 0.5
#: At most this many samples describe it (evenly spread over the weld).
LINE_SAMPLES = 2000


def force_line_summary(series: RecordingSeries, robot: RobotModel, window_s: float = WINDOW_S,
                       span: tuple[float, float] = (-np.inf, np.inf),
                       origin: float | None = None
                       ) -> tuple[np.ndarray, np.ndarray, float, float]:
    """How a weld's process force (its samples within ``span``, s) lies to each joint's axis
    (:func:`fsw_ident.fit.force_lines.force_lines`, at the motor-side angles: the deflection
    moves it by far less than it matters here): the median distance (n,) m and angle (n,) rad
    over the samples under load (:data:`LOADED_SHARE`), the RMS of the force's magnitude within
    the windows (N) and the sum of the squared force over those samples (N^2, what the medians
    of several segments are weighted by)."""
    from fsw_ident.fit.force_lines import force_lines
    wrench, joints = series.wrench, series.joint_states
    stamp, values, _ = without_spikes(wrench.stamp, wrench.values)
    inside = _covered(stamp, joints.stamp) & (stamp >= span[0]) & (stamp < span[1])
    stamp, values = stamp[inside], values[inside]
    n = robot.n_joints
    if len(stamp) < 2:
        return np.full(n, np.nan), np.full(n, np.nan), 0.0, 0.0
    magnitude = np.linalg.norm(values[:, :3], axis=1)
    window = window_index(stamp, window_s, origin)
    fluctuation = float(np.sqrt(np.mean(detrended(magnitude, stamp, window) ** 2)))
    loaded = np.flatnonzero(magnitude >= LOADED_SHARE * magnitude.max())
    loaded = loaded[np.linspace(0, len(loaded) - 1, min(len(loaded), LINE_SAMPLES)).astype(int)]
    q = _on(stamp[loaded], joints.stamp, joints.position)
    rotation, _ = robot.frame_pose(q, wrench.frame_id)
    distance, angle = force_lines(robot.jacobian(q, wrench.frame_id), rotation, values[loaded])
    with np.errstate(all="ignore"):
        return (np.nanmedian(distance, axis=0), np.nanmedian(angle, axis=0), fluctuation,
                float(np.sum(magnitude[loaded] ** 2)))


def setup_rows(name: str, stamp: np.ndarray, y: np.ndarray, mapping: np.ndarray,
               predicted: np.ndarray, window_s: float = WINDOW_S,
               origin: float | None = None) -> SetupRows:
    """A set-up's rows with the windows' lines taken out (windows from ``origin``), its
    outliers left out (a second pass without them) and its noise from the residuals."""
    design = mapping * predicted[:, None, :]
    window = window_index(stamp, window_s, origin)
    window = window - window[0]
    counts = np.bincount(window)
    kept = counts[window] >= MIN_WINDOW_SAMPLES
    for attempt in range(3):
        rows = np.flatnonzero(kept)
        a = detrended(design[rows], stamp[rows], window[rows])
        b = detrended(y[rows], stamp[rows], window[rows])
        flat_a, flat_b = a.reshape(-1, a.shape[2]), b.reshape(-1)
        estimate = np.linalg.lstsq(flat_a, flat_b, rcond=None)[0]
        residual = (flat_b - flat_a @ estimate).reshape(b.shape)
        robust = 1.4826 * float(np.median(np.abs(residual)))
        outlier = np.any(np.abs(residual) > OUTLIER * max(robust, 1e-300), axis=1)
        if not outlier.any() or attempt == 2:
            break
        kept[rows[outlier]] = False
    full_design = np.zeros_like(design)
    full_target = np.zeros_like(y)
    full_design[rows], full_target[rows] = a, b
    dof = max(b.size - 2 * len(np.unique(window[rows])) * b.shape[1] - a.shape[2], 1)
    sigma = float(np.sqrt(np.sum(residual ** 2) / dof))
    return SetupRows(name, full_design, full_target, window, kept, sigma)


def segment_information(series: RecordingSeries, robot: RobotModel, compliance: np.ndarray,
                        target_frame: str | None = None,
                        setups: tuple[str, ...] = tuple(SETUPS), window_s: float = WINDOW_S,
                        span: tuple[float, float] = (-np.inf, np.inf),
                        origin: float | None = None) -> WeldInformation | None:
    """What one segment of a weld's recording (its samples within ``span``, s; the windows from
    ``origin``) tells of the scales of the joints' compliance ``compliance`` (n, n)
    rad/(N*m), from the deflection set-ups it recorded among ``setups``; None when no set-up
    has samples enough in it."""
    n = robot.n_joints
    information, moment = np.zeros((n, n)), np.zeros(n)
    torque_square, predicted_square, noise_square = np.zeros(n), np.zeros(n), np.zeros(n)
    samples = rejected = windows = 0
    sigma = {}
    recorded = {"joint_deflection": series.joint_deflection, "tracker": series.tracker}
    present = [name for name in setups if recorded[name] is not None]
    if not present:
        raise InputError(f"{series.source.path}: none of the deflection set-ups "
                         f"{', '.join(setups)} is recorded")
    if min(len(series.joint_states.stamp), len(series.wrench.stamp)) < 2:
        return None
    for name in present:
        if len(recorded[name].stamp) < 2 * MIN_WINDOW_SAMPLES:
            continue
        stamp, y, mapping, load_torque, torque, noise = setup_samples(
            series, robot, compliance, name, target_frame, span)
        if len(stamp) < 2 * MIN_WINDOW_SAMPLES:
            continue
        predicted = predicted_joint_deflection(compliance, torque)
        rows = setup_rows(name, stamp, y, mapping, predicted, window_s, origin)
        kept = rows.kept
        if not kept.any():
            continue
        a = rows.design[kept].reshape(-1, n) / rows.sigma
        information += a.T @ a
        moment += a.T @ (rows.target[kept].reshape(-1) / rows.sigma)
        stamp, window = stamp[kept], rows.window[kept]
        predicted_square += np.sum(detrended(predicted[kept], stamp, window) ** 2, axis=0)
        torque_square += np.sum(detrended(load_torque[kept], stamp, window) ** 2, axis=0)
        noise_square += np.sum(noise[kept] ** 2, axis=0)
        samples += int(kept.sum())
        rejected += int((~kept).sum())
        windows += len(np.unique(window))
        sigma[name] = rows.sigma
    if not samples:
        return None

    def rms(square):
        return np.sqrt(square / samples)

    return WeldInformation(tuple(robot.joint_names), information, moment, rms(torque_square),
                           rms(noise_square), rms(predicted_square), samples, rejected,
                           windows, sigma, 1,
                           *force_line_summary(series, robot, window_s, span, origin))


def segment_length(window_s: float = WINDOW_S) -> float:
    """The length of a segment (s): a whole number of windows, about :data:`SEGMENT_S`."""
    return window_s * max(1, round(SEGMENT_S / window_s))


def combined_information(parts, path, wrench_topic: str, setups: tuple[str, ...]
                         ) -> WeldInformation:
    """One weld's information from its segments' (``parts``, None for a segment without samples
    enough): their sum, one weld. Refused: a weld with no samples to compare, or whose wrench
    turns no joint beyond its own noise (no process force)."""
    total = None
    for part in parts:
        if part is not None:
            total = part if total is None else total + part
    if total is None:
        raise InputError(f"{path}: {', '.join(setups)}: too few samples where the joint states "
                         "and the wrench were recorded too; too few to compare")
    total = replace(total, welds=1)
    if not total.turned.any():
        raise InputError(f"{path}: no process force: the wrench on {wrench_topic} turns no "
                         f"joint beyond its own noise (at most {np.max(total.torque_rms):.3g} "
                         "N*m RMS within the windows); is it the recording of a weld, and are "
                         "its wrench and deflection recorded at rates that resolve the "
                         "spindle's fluctuation?")
    return total


def weld_information(series: RecordingSeries, robot: RobotModel, compliance: np.ndarray,
                     target_frame: str | None = None, setups: tuple[str, ...] = tuple(SETUPS),
                     window_s: float = WINDOW_S) -> WeldInformation:
    """What one weld's recording, read whole, tells of the scales of the joints' compliance
    ``compliance`` (n, n) rad/(N*m) (the current stiffness's), from the deflection set-ups it
    recorded among ``setups``: its segments' (:func:`segment_information`, cut by
    :func:`fsw_ident.logs.recording_series.series_segments`) together."""
    parts = (segment_information(part, robot, compliance, target_frame, setups, window_s, span,
                                 series.first)
             for part, span in series_segments(series, segment_length(window_s), MARGIN_S))
    return combined_information(parts, series.source.path, series.wrench.topic, setups)


def streamed_weld_information(stream: SeriesStream, robot: RobotModel, compliance: np.ndarray,
                              target_frame: str | None = None,
                              setups: tuple[str, ...] = tuple(SETUPS),
                              window_s: float = WINDOW_S) -> WeldInformation:
    """:func:`weld_information` of a recording read a batch of chunks at a time
    (:class:`fsw_ident.logs.recording_series.SeriesStream`): the same segments, in bounded
    memory."""
    def parts():
        for part, span in stream.segments(segment_length(window_s), MARGIN_S):
            yield segment_information(part, robot, compliance, target_frame, setups, window_s,
                                      span, stream.first)
    return combined_information(parts(), stream.path, stream.topics.wrench, setups)
