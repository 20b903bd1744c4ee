r"""The contact wrench cone of a rectangular sole (Caron, Pham and Nakamura 2015).

A flat rectangular sole of half-length :math:`X` and half-width :math:`Y` pressed on the
ground with Coulomb friction :math:`\mu` at its four corners (linearised, pyramidal
friction) can transmit exactly the wrenches :math:`(f, \tau)` (at the rectangle's centre,
sole axes) that satisfy the 16 linear inequalities of Caron, Pham and Nakamura,
*Stability of surface contacts for humanoid robots: closed-form formulae of the contact
wrench cone for rectangular support areas* (ICRA 2015), eq (7)-(9):

.. math::

    |f_x| \le \mu f_z, \quad |f_y| \le \mu f_z, \quad
    |\tau_x| \le Y f_z, \quad |\tau_y| \le X f_z, \\
    \tau_{min} \le \tau_z \le \tau_{max}, \\
    \tau_{min} = -\mu (X + Y) f_z + |Y f_x - \mu \tau_x| + |X f_y - \mu \tau_y|, \\
    \tau_{max} = +\mu (X + Y) f_z - |Y f_x + \mu \tau_x| - |X f_y + \mu \tau_y|.

The CoP rows are the ZMP inside the sole; the yaw rows bound the moment about the
vertical that friction can resist, which a ZMP constraint alone does not (a sole can spin
with its ZMP inside). The friction pyramid is the one inscribed in the Coulomb cone,
:math:`\mu_{pyr} = \mu / \sqrt 2`, so that every wrench the rows admit is physically
transmittable by the circular cones at the corners (:func:`inscribed_pyramid_friction`).

Every function works on numpy arrays and on CasADi expressions.
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np

__all__ = ["contact_wrench_cone", "inscribed_pyramid_friction", "sole_wrench"]


def inscribed_pyramid_friction(mu: float) -> float:
    r"""Friction coefficient of the 4-sided pyramid inscribed in a Coulomb cone of coefficient ``mu`` [-]."""
    return float(mu) / math.sqrt(2.0)


def _casadi(*xs) -> bool:
    return any(isinstance(x, (ca.SX, ca.MX)) for x in xs)


def sole_wrench(wrench_world, R_ws, sole, margin: float = 0.0):
    r"""A contact wrench expressed at the centre of a (shrunk) sole rectangle, in sole axes.

    Args:
        wrench_world: ``[f; tau]`` on the robot at the sole frame's origin, world axes
            [N, N m] (or an impulse [N s, N m s]). Shape (6,); a CasADi matrix may hold one
            wrench per column, shape (6, N).
        R_ws: Rotation of the sole frame in the world. Shape (3, 3).
        sole: Rectangle with ``x_min, x_max, y_min, y_max`` in the sole frame [m].
        margin: Distance [m] by which every edge is moved inwards.

    Returns:
        ``(w, X, Y)``: the wrench ``[f; tau]`` at the rectangle's centre in sole axes (the shape
        of ``wrench_world``), and the half-length and half-width [m] of the shrunk rectangle.
    """
    R = np.asarray(R_ws, float)
    cx, cy = 0.5 * (sole.x_min + sole.x_max), 0.5 * (sole.y_min + sole.y_max)
    X = 0.5 * (sole.x_max - sole.x_min) - margin
    Y = 0.5 * (sole.y_max - sole.y_min) - margin
    if _casadi(wrench_world):  # one column per wrench
        f = ca.DM(R.T) @ wrench_world[0:3, :]
        t = ca.DM(R.T) @ wrench_world[3:6, :]
        # moment about the centre c: tau_c = tau_o - c x f
        tc = ca.vertcat(t[0, :] - cy * f[2, :], t[1, :] + cx * f[2, :], t[2, :] - cx * f[1, :] + cy * f[0, :])
        return ca.vertcat(f, tc), X, Y
    w = np.asarray(wrench_world, float)
    f, t = R.T @ w[:3], R.T @ w[3:]
    c = np.array([cx, cy, 0.0])
    return np.r_[f, t - np.cross(c, f)], X, Y


def contact_wrench_cone(w_centre, X: float, Y: float, mu: float, cop_margin=0.0):
    r"""The 16 rows ``g(w) <= 0`` of the rectangular contact wrench cone (module docstring).

    Args:
        w_centre: ``[f; tau]`` at the rectangle's centre, sole axes [N, N m]. Shape (6,); a
            CasADi matrix may hold one wrench per column, shape (6, N).
        X, Y: Half-length and half-width of the rectangle [m] (> 0).
        mu: Pyramidal friction coefficient of the corners [-] (see
            :func:`inscribed_pyramid_friction`).
        cop_margin: Margin [m] of the centre of pressure inside the rectangle (rows 4-7 on the
            rectangle shrunk by it); the friction and yaw rows stay those of the whole rectangle,
            what its corners can transmit.

    Returns:
        Shape (16,) (CasADi: (16, N), a column per wrench): rows 0-3 friction [N], 4-7 centre of
        pressure, 8-11 ``tau_z <= tau_max``, 12-15 ``tau_z >= tau_min`` [N m] (N s and N m s for
        an impulse).
    """
    fx, fy, fz, tx, ty, tz = (w_centre[i, :] if _casadi(w_centre) else w_centre[i] for i in range(6))
    rows = [fx - mu * fz, -fx - mu * fz, fy - mu * fz, -fy - mu * fz,
            tx - (Y - cop_margin) * fz, -tx - (Y - cop_margin) * fz,
            ty - (X - cop_margin) * fz, -ty - (X - cop_margin) * fz]
    for s1 in (1.0, -1.0):
        for s2 in (1.0, -1.0):
            rows.append(tz - mu * (X + Y) * fz + s1 * (Y * fx + mu * tx) + s2 * (X * fy + mu * ty))
    for s1 in (1.0, -1.0):
        for s2 in (1.0, -1.0):
            rows.append(-tz - mu * (X + Y) * fz + s1 * (Y * fx - mu * tx) + s2 * (X * fy - mu * ty))
    return ca.vertcat(*rows) if _casadi(w_centre) else np.array(rows, float)
