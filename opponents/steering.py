"""Driving a BoxHead to a point: the controller every moving opponent shares.

BoxHead is a ball on a wheel: roll drives it along one axis (either way), steer is a torque
about the vertical (+1 turns it clockwise, spinning up to about 10 rad/s; measured here). So
it turns the nearer end of its drive axis towards the target with a PD law on the yaw rate
and rolls that way: flat out (a chaser), or with a PD law on the distance along the axis and
the speed (it coasts metres on a free wheel otherwise), standing once within `arrive`.
"""
from __future__ import annotations

import numpy as np

KP, KD = 1.5, 0.35  # turn command per radian of heading error and per rad/s of yaw rate
KP_ROLL, KD_ROLL = 1.5, 0.8  # roll command per metre to go and per m/s (a little under critical damping)


def unit(v: np.ndarray) -> np.ndarray:
    return v / np.maximum(np.linalg.norm(v, axis=-1, keepdims=True), 1e-9)


def _angle(f: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Signed angle from f to v (counter-clockwise positive), over the last axis."""
    return np.arctan2(f[..., 0] * v[..., 1] - f[..., 1] * v[..., 0], (f * v).sum(-1))


def _nearer_end(angle: np.ndarray):
    """(angle to turn, roll sign): drive backwards when the target is behind the axis."""
    back = np.abs(angle) > np.pi / 2
    return np.where(back, angle - np.copysign(np.pi, angle), angle), np.where(back, -1.0, 1.0)


def drive_to(scene, k: int, target: np.ndarray, arrive: float = None, face=None):
    """(roll, steer) for defender k towards target (n, 2): flat out with arrive None, else brake to
    stand within `arrive` m of it and, with `face` (n, 2), turn towards that point there."""
    pos, f = scene.defenders[:, k], scene.drive[:, k]
    delta = target - pos
    turn, sign = _nearer_end(_angle(f, delta))
    if arrive is None:
        roll = sign * np.cos(turn)
    else:
        here = np.linalg.norm(delta, axis=-1) < arrive
        along = np.where(here, 0.0, (delta * f).sum(-1))
        roll = np.clip(KP_ROLL * along - KD_ROLL * (scene.velocity[:, k] * f).sum(-1), -1.0, 1.0)
        if face is not None and here.any():
            turn = np.where(here, _nearer_end(_angle(f, face - pos))[0], turn)
    steer = -np.clip(KP * turn - KD * scene.turn_rate[:, k], -1.0, 1.0)
    return roll, steer
