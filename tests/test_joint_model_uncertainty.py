"""The joint laws' statistical std against the profile likelihood: a multilinear joint's
breakpoint and slopes.

The fit takes the std of a searched shape (here the breakpoint ``T1``) and its share in the
other parameters' std from the Gauss-Newton columns of the prediction's derivative by the shape
(:func:`fsw_ident.fit.joint_model_fit.fit_joint_models`). Independently, a parameter's std is
``sqrt(2 s^2 / chi2''(value))``, ``chi2`` profiled over every other parameter (the shape
included, by a 1-D minimization) and ``s^2`` the variance factor. Between the plateaus' torques
the prediction is linear in ``T1``, and at the optimum the exact Hessian's residual term
vanishes for this law (the two slopes' derivatives by ``T1`` are one column of opposite signs,
orthogonal to the residuals where the gradient in ``T1`` is zero), so both ways give the same
std but for the search's tolerance. The generator is the tests' exact statics
(``exact_joint_laws``), not the toolkit's laws.
"""

from functools import partial

import numpy as np
import pytest
from exact_joint_laws import equilibrium_with_laws, multilinear
from exact_statics import exact_statics_topics
from scipy import optimize
from synthetic import LOADS, POSES_DEG, TRUE_K, protocol

from fsw_ident.fit.joint_model_fit import (bounded_least_squares, fit_joint_models, law_data,
                                           law_design)
from fsw_ident.fit.observations import build_observations
from fsw_ident.fit.relinearization import relinearized_fit
from fsw_ident.fit.stiffness_fit import FitSettings, deflection_rows, whitened_design
from fsw_ident.logs.mcap_writer import write_log
from fsw_ident.logs.recording import TopicNames
from fsw_ident.logs.recording_stream import read_recording

#: Joint 4 a third as stiff below 200 N*m (benchmarks/joint_model_choice.py's truth).
JOINT, LAWS, BREAKPOINT = 3, {3: "multilinear"}, 200.0
#: Three poses, both signs of each load direction at 0.3 and 1.0, low rates: about 100
#: plateaus, joint 4's torques through the breakpoint.
PROTOCOL = protocol(poses_deg=POSES_DEG[:3], loads=np.concatenate([LOADS, -LOADS]),
                    increments=(0.3, 1.0), hold_s=1.3, ramp_s=0.3, move_s=1.5,
                    rates_hz={"joint_states": 50.0, "wrench": 100.0, "joint_deflection": 50.0,
                              "tracker": 10.0})
#: The std of both derivations may differ by this fraction: the shape's search stops within
#: 1e-4 of it (log), the profile's within 1e-3 of its std (they agree to 3e-5 here). What the
#: test guards is far larger: the shape's share widens the low slope's std by more than half
#: (checked below), and a shape column a third too large makes the breakpoint's std a quarter
#: too small.
RTOL = 1e-2


@pytest.fixture(scope="module")
def multilinear_fit(tmp_path_factory, robot):
    laws = [partial(lambda torque, k: torque / k, k=k) for k in TRUE_K]
    laws[JOINT] = partial(multilinear, slopes=[TRUE_K[JOINT] / 3, TRUE_K[JOINT]],
                          breakpoints=[BREAKPOINT])
    topics = exact_statics_topics(
        robot, PROTOCOL, TRUE_K, np.random.default_rng(3),
        deflection_of=lambda q, w: equilibrium_with_laws(robot, q, w, "ft_sensor", laws))
    path = write_log(tmp_path_factory.mktemp("multilinear") / "test.mcap", topics)
    recording = read_recording([path], TopicNames(), robot_joints=robot.joint_names,
                               robot_name=robot.name, robot_frames=frozenset(robot.frames))
    observations = build_observations(recording, robot, "tracker_target")
    settings = FitSettings()
    deflected, linear = relinearized_fit(observations, robot, settings)
    data = law_data(observations, deflected, robot, linear.supported_compliance)
    return deflected, data, settings, fit_joint_models(deflected, data, LAWS, settings, linear)


def test_the_breakpoint_and_slopes_std_are_the_profile_likelihoods(multilinear_fit):
    deflected, data, settings, fit = multilinear_fit
    breakpoint = fit.models.laws[JOINT].breakpoints[0]
    std = fit.uncertainty["joint_4"]["std"]
    breakpoint_std = std["breakpoints_nm"][0]
    torques = np.abs(np.concatenate([data.reference_torque[:, JOINT],
                                     data.reference_torque[:, JOINT] + data.torque[:, JOINT]]))
    bracket = (breakpoint - 5 * breakpoint_std, breakpoint + 5 * breakpoint_std)
    assert not np.any((torques > bracket[0]) & (torques < bracket[1]))   # linear in T1 there

    def chi2(shape, fixed=None, value=0.0):
        """The whitened chi^2 at the breakpoint ``shape``, minimized over the parameters but
        ``fixed`` (held at ``value``)."""
        design = law_design(LAWS, {JOINT: shape}, data, settings.k_bounds)
        matrix, target = whitened_design(deflection_rows(deflected, design.mapped),
                                         fit.result.noise_scale)
        free = [m for m in range(matrix.shape[1]) if m != fixed]
        if fixed is not None:
            target = target - matrix[:, fixed] * value
        x = bounded_least_squares(matrix[:, free], target, design.low[free], design.high[free])
        residual = matrix[:, free] @ x - target
        return float(residual @ residual)

    best = chi2(breakpoint)
    variance_factor = best / fit.result.degrees_of_freedom

    def profile_std(chi2_of, value, step):
        curvature = (chi2_of(value + step) - 2 * chi2_of(value) + chi2_of(value - step)) / step ** 2
        return np.sqrt(2 * variance_factor / curvature)

    assert profile_std(chi2, breakpoint, 0.5 * breakpoint_std) == pytest.approx(
        breakpoint_std, rel=RTOL)
    design = law_design(LAWS, {JOINT: breakpoint}, data, settings.k_bounds)
    slopes = {"c_low": (1.0 / fit.models.laws[JOINT].slopes[0], std["stiffness_nm_per_rad"][0]),
              "c": (1.0 / fit.models.laws[JOINT].stiffness, std["stiffness_nm_per_rad"][1])}
    for name, (compliance, k_std) in slopes.items():
        m = design.owner.index((JOINT, name))
        c_std = k_std * compliance ** 2                       # the file's k std: std_c / c^2

        def profiled(value):
            return optimize.minimize_scalar(lambda shape: chi2(shape, m, value), bounds=bracket,
                                            method="bounded",
                                            options={"xatol": 1e-3 * breakpoint_std}).fun

        assert profile_std(profiled, compliance, 0.5 * c_std) == pytest.approx(c_std, rel=RTOL)
        if name == "c_low":         # the breakpoint's share matters: held, the std is far less
            held = profile_std(lambda value: chi2(breakpoint, m, value), compliance, 0.5 * c_std)
            assert c_std > 1.5 * held
