"""Eq. (5.2): the weighted machine-axis distance the industry's nearest neighbour orders by."""

from __future__ import annotations

import numpy as np

from holeseq.machine import Machine

__all__ = ["weighted_distance", "weighted_distance_matrix"]


def weighted_distance_matrix(axes: np.ndarray, alpha: float, beta: float, modulo=(False, False)):
    """Eq. (5.2): R = sqrt(alpha (dX^2 + dY^2 + dZ^2) + beta (dR1^2 + dR2^2)), shape (n, n);
    ``modulo``: which rotary axes go the shortest way round."""
    q = np.asarray(axes, dtype=float)
    d = q[:, None, :] - q[None, :, :]
    for k, mod in enumerate(modulo):
        if mod:
            d[..., 3 + k] = (d[..., 3 + k] + 180.0) % 360.0 - 180.0
    return np.sqrt(alpha * (d[..., :3] ** 2).sum(-1) + beta * (d[..., 3:] ** 2).sum(-1))


def weighted_distance(
    machine: Machine, poses: np.ndarray, alpha: float = 1.0, beta: float | None = None
) -> np.ndarray:
    """Eq. (5.2) between the holes at workpiece ``poses`` (n, 5), in machine axes, shape
    (n, n). ``beta`` defaults to the squared ratio of the mean linear to the mean rotary
    velocity limit, so that a degree weighs what it costs in time."""
    if beta is None:
        v = machine.max_velocity
        beta = float((v[:3].mean() / v[3:].mean()) ** 2)
    q = machine.to_machine(np.asarray(poses, dtype=float))
    return weighted_distance_matrix(q, alpha, beta, machine.modulo)
