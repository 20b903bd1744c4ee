"""A sampled motion's velocities, accelerations and zero-moment point (numeric, Pinocchio).

Shared by the planners (the sequential baseline's waist iteration), the dense re-check and
the figures. Units: m, s, rad.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from .model import RobotModel
from .rbd import zmp_from_wrench

__all__ = ["finite_differences", "rectangle_signed_distance", "zmp_trajectory"]


def rectangle_signed_distance(x: float, y: float, rect) -> float:
    """Signed distance of a point to the edge of a sole rectangle, positive inside [m].

    Inside it is the distance to the nearest edge; outside it is minus the Euclidean
    distance to the rectangle.

    Args:
        x, y: Point in the sole frame [m].
        rect: Object with ``x_min, x_max, y_min, y_max`` [m] (a SoleRectangle).
    """
    dx = max(rect.x_min - x, 0.0, x - rect.x_max)
    dy = max(rect.y_min - y, 0.0, y - rect.y_max)
    if dx > 0.0 or dy > 0.0:
        return -math.hypot(dx, dy)
    return min(x - rect.x_min, rect.x_max - x, y - rect.y_min, rect.y_max - y)


def _phases(n: int, impact_index: int | None) -> list[tuple[int, int]]:
    """Index ranges [start, stop) of the phases for the finite differences."""
    if impact_index is None or impact_index <= 0 or impact_index >= n - 1:
        return [(0, n)]
    return [(0, impact_index + 1), (impact_index, n)]


def finite_differences(model: pin.Model, t, q, impact_index: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Velocities and accelerations of sampled configurations by finite differences.

    Second order (``numpy.gradient``, central inside, one-sided second order at the ends) on
    the tangent coordinates ``pin.difference(q[0], q[k])`` of each phase.  With an
    ``impact_index`` the kick phase ``[0, impact_index]`` and the recovery phase
    ``[impact_index, N-1]`` are differentiated separately; the impact sample keeps the
    kick-phase (pre-impact) values.  Exact for a base of constant orientation; for a rotating
    base the tangent coordinates are a (second-order accurate) approximation.

    Args:
        model: Pinocchio model.
        t: Sample times [s], shape (N,), strictly increasing (need not be uniform).
        q: Configurations, shape (N, nq).
        impact_index: Impact sample, or ``None`` for a single phase.

    Returns:
        ``(v, a)``, each of shape (N, nv); ``v`` in rad/s (base: m/s, rad/s local frame).
    """
    t = np.asarray(t, float)
    q = np.asarray(q, float)
    n = len(t)
    v = np.zeros((n, model.nv))
    a = np.zeros((n, model.nv))
    for k, (s, e) in enumerate(_phases(n, impact_index)):
        x = np.array([pin.difference(model, q[s], q[i]) for i in range(s, e)])
        ts = t[s:e]
        order = 2 if e - s >= 3 else 1
        vs = np.gradient(x, ts, axis=0, edge_order=order)
        as_ = np.gradient(vs, ts, axis=0, edge_order=order)
        first = s if k == 0 else s + 1  # the impact sample keeps the pre-impact values
        v[first:e] = vs[first - s :]
        a[first:e] = as_[first - s :]
    return v, a


def zmp_trajectory(robot: RobotModel, q, v, a) -> tuple[np.ndarray, np.ndarray]:
    """Multibody ZMP of sampled motion, from the RNEA base wrench (single support).

    The RNEA base wrench (``tau[:6]``, base LOCAL frame) is mapped to the world with
    ``oMi[1].act`` and cut with the horizontal plane at the support-sole height
    (:func:`pedi_opt.robot.rbd.zmp_from_wrench`).

    Args:
        robot: The robot.
        q, v, a: Samples, shapes (N, nq), (N, nv), (N, nv).

    Returns:
        ``(zmp (N, 2) [m] world, ground_height (N,) [m])``.
    """
    model = robot.model
    data = model.createData()
    fid_s = robot.support_foot_frame_id
    q, v, a = (np.atleast_2d(np.asarray(x, float)) for x in (q, v, a))
    out = np.zeros((len(q), 2))
    heights = np.zeros(len(q))
    for k in range(len(q)):
        tau = pin.rnea(model, data, q[k], v[k], a[k])
        pin.framesForwardKinematics(model, data, q[k])  # rnea does not update data.oMi
        w = data.oMi[1].act(pin.Force(tau[:6]))
        heights[k] = data.oMf[fid_s].translation[2]
        out[k] = zmp_from_wrench(np.r_[w.linear, w.angular], heights[k])
    return out, heights
