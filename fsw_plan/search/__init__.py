"""The search for poses along a seam: the planning problem at a batch of seam points (apart from
any solver), the interchangeable solvers (the paper's GA, the improved GA, differential
evolution, a grid), the smooth path through near-optimal candidates, and the whole seam's plan.

A problem knows nothing of the solver that solves it. May import :mod:`fsw_plan.cell`,
:mod:`fsw_plan.index`, :mod:`fsw_plan.kinematics` and :mod:`fsw_ident`'s public names.
"""

import lazy_loader

__getattr__, __dir__, __all__ = lazy_loader.attach(__name__, submod_attrs={
    "weld_problem": ["DEFAULT_WEIGHTS", "OBJECTIVES", "ProblemSettings", "WeldProblem"],
    "solvers": ["SOLVERS", "GaSettings", "SolverResult"],
    "planning": ["SMOOTH_STEP_DEG", "Plan", "PlanSettings", "plan_seam", "plan_and_compare"],
})
