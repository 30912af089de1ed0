"""The identification: the observations a static load test made (loaded plateaus against their
pose's reference), the constrained least-squares fit of the joint stiffness (cvxpy + Clarabel)
with its statistical and Type B uncertainty, the fit re-taken at the deflected arm, each joint's
law beyond the linear spring fitted and chosen by held-out prediction, experiment design before
a test, validation on held-out data, and what a production weld's recording tells of the
stiffness (its information, window by window) and the stiffness fitted from it.

May import :mod:`fsw_ident.errors`, :mod:`fsw_ident.files`, :mod:`fsw_ident.model`,
:mod:`fsw_ident.logs` and :mod:`fsw_ident.rig` (the design's sensor and protocol models).
"""

import lazy_loader

__getattr__, __dir__, __all__ = lazy_loader.attach(__name__, submod_attrs={
    "observations": ["Observations", "build_observations"],
    "stiffness_fit": ["MODELS", "FitResult", "FitSettings", "bounded_least_squares",
                      "fit_stiffness"],
    "relinearization": ["relinearized", "relinearized_fit"],
    "joint_model_fit": ["FITTED_LAWS", "JointModelFit", "fit_joint_models", "law_data"],
    "joint_model_choice": ["Choice", "choose_joint_models"],
    "joint_residuals": ["JointMisfit", "joint_misfits"],
    "compensator_split": ["split_compensator"],
    "systematic_uncertainty": ["Budget", "Equipment", "combined_uncertainty", "systematic_budget"],
    "experiment_design": ["CRITERIA", "Design", "NoiseModel", "candidate_poses", "choose_poses",
                          "evaluate_design", "expected_observations", "sensor_noise"],
    "weld_observations": ["WeldInformation", "streamed_weld_information", "weld_information"],
    "weld_fit": ["bounded_scale"],
    "force_lines": ["force_lines"],
    "validation": ["CrossValidation", "ErrorSummary", "SetupComparison", "compare_predictions",
                   "cross_validate", "per_pose", "summarize"],
})
