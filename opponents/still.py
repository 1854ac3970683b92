"""`still`: the paper's defenders, zero actions every step (cones that can be pushed)."""
import numpy as np

from opponents.registry import opponent


@opponent("still", "zero actions every step (the paper's motionless defenders)", moves=False)
def still(scene, k):
    zero = np.zeros(len(scene.ball))
    return zero, zero, zero
