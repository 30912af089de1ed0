"""Hysteresis: a friction torque in parallel with a joint's gearbox spring, so that the loading
and the unloading curves differ.

The gearbox's spring carries the elastic torque ``e`` (N*m) and the deflection is the gearbox
law's ``f(e)``; the friction carries the rest, ``tau - e``, at most the friction torque
``tau_f`` (N*m) either way. While the torque ``tau`` rises, the friction slips against it and
``e = tau - tau_f`` (loading); while it falls, ``e = tau + tau_f`` (unloading); after a reversal
the joint sticks until the torque has changed by ``2 tau_f``. That is the play operator::

    e_m = clip(e_(m-1), tau_m - tau_f, tau_m + tau_f)

over the torques a joint passes through in time. The *branch* ``s = (tau - e) / tau_f`` is
``+1`` on the loading branch, ``-1`` on the unloading one, ``0`` on the mean curve (``f`` itself,
the catalogues' curve that the loop surrounds) and in between inside the loop, and
``dtheta = f(tau - s tau_f)``. A load step larger than ``2 tau_f`` puts a joint on the branch of
its direction, whatever came before. A history starts on the mean curve.
"""

from __future__ import annotations

import numpy as np


def elastic_torque(torque: np.ndarray, friction_torque) -> np.ndarray:
    """``(M, ...)`` the gearbox spring's torque (N*m) along the torques ``torque`` (M, ...)
    (N*m) a joint passes through in time, each monotone between its samples, with friction
    torques ``friction_torque`` (N*m, broadcast over the trailing axes), starting on the mean
    curve (the spring carries the first torque whole)."""
    torque = np.asarray(torque, dtype=float)
    if torque.shape[0] == 0:
        return torque.copy()
    friction = np.broadcast_to(np.asarray(friction_torque, dtype=float), torque.shape[1:])
    series = torque.reshape(torque.shape[0], -1).T          # one joint's torques per row
    elastic = np.empty_like(series)
    # the recursion is sequential in time: a loop over plain floats per series is many times
    # faster than numpy's per-step calls on small arrays
    for row, (values, slack) in enumerate(zip(series.tolist(), friction.reshape(-1).tolist())):
        state, path = values[0], []
        for value in values:
            state = min(max(state, value - slack), value + slack)
            path.append(state)
        elastic[row] = path
    # a torque that is not a number leaves the state unknown from there on (max and min of
    # plain floats would step over it)
    elastic[np.cumsum(~np.isfinite(series), axis=1) > 0] = np.nan
    return elastic.T.reshape(torque.shape)


def branch(torque: np.ndarray, elastic: np.ndarray, friction_torque) -> np.ndarray:
    """The branch ``(tau - e) / tau_f`` in [-1, 1] (``+1`` loading, ``-1`` unloading, ``0`` the
    mean curve, and where ``tau_f`` is 0) of the torque ``torque`` and the spring's torque
    ``elastic`` (N*m, same shape) with friction torques ``friction_torque`` (N*m)."""
    friction = np.broadcast_to(np.asarray(friction_torque, dtype=float), np.shape(torque))
    offset = np.asarray(torque, dtype=float) - np.asarray(elastic, dtype=float)
    share = np.divide(offset, friction, out=np.zeros(np.shape(offset)), where=friction > 0)
    return np.clip(share, -1.0, 1.0)
