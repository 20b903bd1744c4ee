"""Rotation matrices from roll, pitch and yaw (world frame z up, x forward)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

__all__ = ["rpy_matrix"]


def rpy_matrix(rpy) -> np.ndarray:
    """Rotation from roll, pitch, yaw [rad] (R = Rz(yaw) Ry(pitch) Rx(roll))."""
    return pin.rpy.rpyToMatrix(np.asarray(rpy, float))
