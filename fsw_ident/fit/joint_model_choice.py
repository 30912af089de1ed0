"""Which law each joint follows, chosen by held-out prediction; and what a person is told.

The candidates are all joints linear, then one joint at a time given another law
(:data:`fsw_ident.fit.joint_model_fit.FITTED_LAWS`; the compensator only on
:data:`COMPENSATOR_JOINT`, joint 2, where heavy robots carry one). Each is scored by two
cross-validations of :data:`FOLDS` folds, over the poses and over the load steps: each fold's
plateaus are predicted by a fit of the others, and the held-out errors, whitened by the
plateaus' own scatter, give ``RMS / noise`` (about 1 for a model that predicts to the noise).
Each sees what the other cannot: a compensator shows as poses that the other poses do not
predict, while a soft zone that one pose's loads alone pass through (joint 3 of a heavy arm,
whose gravity torque the loads reverse at one pose) is predicted only from that pose's other
steps. A candidate's shape (lost motion's ``tau0``, the breakpoint) is searched on all the
plateaus, its linear parameters per fold.

The choice is greedy and prefers the simplest model: from all linear, while either held-out
ratio is above :data:`PREDICTS_TO_NOISE`, the candidate that lowers one of them most is taken if
it lowers it below :data:`IMPROVEMENT` times the current model's; otherwise the current model
stays. A joint already given lost motion or a multilinear law is tried with hysteresis beside it,
and one given hysteresis with either gearbox law beside it
(:data:`fsw_ident.fit.joint_model_fit.COMBINED_LAWS`): a reducer with both effects reaches its
law in two steps, each of which must pay its way. An extra parameter fitted to the noise does
not predict held-out plateaus better, so a linear robot stays linear
(``benchmarks/joint_model_choice.py`` measures how often).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from fsw_ident.fit.joint_model_fit import (COMBINED_LAWS, JointModelFit, LawData,
                                           WhitenedColumns, gearbox_law, search_shapes)
from fsw_ident.fit.observations import Observations

#: A held-out ratio at or below this predicts to the noise: no more effects are looked for.
PREDICTS_TO_NOISE = 1.2
#: A candidate is taken only if it lowers a held-out ratio below this times the current model's.
IMPROVEMENT = 0.8
#: The joint (index) a compensator is looked for on: joint 2.
COMPENSATOR_JOINT = 1
#: The folds of the cross-validation over load steps.
FOLDS = 5


@dataclass
class Candidate:
    """One model tried: its laws (joint index -> law, the nonlinear ones) and its held-out
    ``RMS / noise`` over the poses and over the load steps."""

    laws: dict[int, str]
    by_pose: float
    by_step: float

    @property
    def held_out_ratio(self) -> float:
        """The worse of the two: a model predicts to the noise when both say so."""
        return max(self.by_pose, self.by_step)

    def gain(self, other: "Candidate") -> float:
        """The factor by which this model lowers ``other``'s held-out ratio in the
        cross-validation where it lowers it most."""
        return min(self.by_pose / other.by_pose, self.by_step / other.by_step)

    def describe(self, names) -> str:
        if not self.laws:
            return "all linear"
        return ", ".join(f"{names[j]}={law}" for j, law in sorted(self.laws.items()))


@dataclass
class Choice:
    """The laws chosen, and every candidate tried in order."""

    laws: dict[int, str]
    candidates: list[Candidate] = field(default_factory=list)

    def table(self, names) -> list[dict]:
        """The candidates as the stiffness file and the printed table show them."""
        return [{"model": c.describe(names), "held_out_rms_over_noise": c.held_out_ratio,
                 "by_pose": c.by_pose, "by_load_step": c.by_step,
                 "chosen": c.laws == self.laws} for c in self.candidates]


class HeldOut:
    """The folds of the two cross-validations, each fold's training and held-out plateaus'
    whitened columns kept over every candidate scored: over the poses (each fold a share of the
    poses), and over the load steps (each pose's plateaus dealt in turn into the folds, from
    the next fold at each pose, so that every fold holds out steps of every pose and no load
    direction at all of them)."""

    def __init__(self, observations: Observations, data: LawData, folds: int):
        poses = np.unique(observations.pose)
        by_pose = np.searchsorted(poses, observations.pose) % max(2, min(folds, len(poses)))
        by_step = np.zeros(observations.count, dtype=int)
        for number, pose in enumerate(poses):
            members = np.flatnonzero(observations.pose == pose)
            by_step[members] = (np.arange(members.size) + number) % folds
        self.schemes = [self._folds(observations, data, fold) for fold in (by_pose, by_step)]

    @staticmethod
    def _folds(observations, data, fold):
        folds = []
        for f in np.unique(fold):
            held = fold == f
            if held.any() and not held.all():
                folds.append((WhitenedColumns(observations.subset(~held), data.subset(~held)),
                              WhitenedColumns(observations.subset(held), data.subset(held))))
        return folds

    def ratios(self, laws: dict[int, str], shapes: dict[int, float]) -> tuple[float, float]:
        """``RMS / noise`` over the poses and over the load steps: each fold's plateaus
        predicted by a fit of the others (the shapes given), the errors whitened by the
        plateaus' own scatter."""
        return tuple(self._ratio(folds, laws, shapes) for folds in self.schemes)

    @staticmethod
    def _ratio(folds, laws, shapes) -> float:
        total, count = 0.0, 0
        for training, held in folds:
            _, x = training.fit(laws, shapes)
            error = held.design(laws, shapes) @ x - held.target
            total += float(error @ error)
            count += error.size
        return float(np.sqrt(total / count)) if count else float("inf")


def candidate_laws(joint: int, current: str | None = None) -> tuple[str, ...]:
    """The laws tried on ``joint`` whose law is ``current`` (None: linear): the single laws
    on a linear joint; hysteresis beside a lost-motion or multilinear gearbox, and either
    gearbox law beside hysteresis."""
    if current is None:
        return ("lost-motion", "multilinear", "hysteresis") + (
            ("compensator",) if joint == COMPENSATOR_JOINT else ())
    return tuple(law for law, gearbox in COMBINED_LAWS.items()
                 if current in (gearbox, "hysteresis"))


def choose_joint_models(observations: Observations, data: LawData, joints: list[int],
                        fixed: dict[int, str] | None = None) -> Choice:
    """The laws of ``joints`` (indices; the others stay ``fixed``'s or linear) chosen by
    held-out prediction (the module docstring)."""
    columns = WhitenedColumns(observations, data)
    held_out = HeldOut(observations, data, FOLDS)
    laws = dict(fixed or {})
    shapes = search_shapes(columns, laws)
    current = Candidate(dict(laws), *held_out.ratios(laws, shapes))
    choice = Choice(dict(laws), [current])
    while current.held_out_ratio > PREDICTS_TO_NOISE:
        trials = []
        for joint in joints:
            for law in candidate_laws(joint, laws.get(joint)):
                trial = {**laws, joint: law}
                others = {j: shape for j, shape in shapes.items() if j != joint}
                trial_shapes = search_shapes(columns, trial, start=others, only=(joint,))
                candidate = Candidate(trial, *held_out.ratios(trial, trial_shapes))
                trials.append((candidate, trial_shapes))
                choice.candidates.append(candidate)
        if not trials:
            break
        best, best_shapes = min(trials, key=lambda t: t[0].gain(current))
        if not best.gain(current) < IMPROVEMENT:
            break
        laws, shapes, current = dict(best.laws), best_shapes, best
        choice.laws = dict(laws)
    return choice


def joint_model_option(laws: dict[int, str]) -> str:
    """The ``--joint-model`` option that asks for ``laws`` (joint index -> law)."""
    return "--joint-model " + ",".join(f"j{joint + 1}={law}" for joint, law in sorted(laws.items()))


def describe_fit(fit: JointModelFit, names) -> str:
    """What each fitted nonlinear joint's data show, as a person would say it, and the option
    that fits them (``"joint_5: deflection bends at |tau| < 200 N*m, soft zone of about 9e-05
    rad; try --joint-model j5=lost-motion"``)."""
    phrases = []
    for joint, law in sorted(fit.laws.items()):
        model = fit.models.laws[joint]
        shapes = []
        if gearbox_law(law) == "lost-motion":
            shapes.append(f"deflection bends at |tau| < {2 * model.torque_scale:.3g} N*m, "
                          f"soft zone of about {model.width:.2g} rad")
        elif gearbox_law(law) == "multilinear":
            shapes.append(f"stiffness changes at |tau| = {model.breakpoints[0]:.3g} N*m, from "
                          f"{model.slopes[0]:.3g} to {model.stiffness:.3g} N*m/rad")
        elif law == "compensator":
            compensator = fit.models.compensators[joint]
            swing = float(np.hypot(compensator.u_cos, compensator.u_sin))
            shapes.append(f"stiffness changes with the joint's angle, by up to {swing:.3g} "
                          "N*m/rad (a gravity compensator)")
        if model.friction_torque:
            shapes.append(f"loading and unloading differ, by a friction torque of about "
                          f"{model.friction_torque:.3g} N*m")
        phrases.append(f"{names[joint]}: {', and '.join(shapes)}")
    return "; ".join(phrases) + f"; try {joint_model_option(fit.laws)}"
