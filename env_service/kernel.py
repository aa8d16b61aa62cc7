"""One compiled world step: box response, the stay-free rule, reward and goal test.

The `World` class and the fast trainer both call `step_box`, so training and the
distributed env run the same arithmetic. World constants travel in one float64 vector
(`pack_params`) because compiled code takes arrays, not pydantic models.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from env_service.config import WorldConfig
from env_service.dynamics import box_response, net_push, pose_is_free
from env_service.reward import distance_term, obstacle_term, rotation_term
from protocol import rng as prng

__all__ = [
    "pack_params", "step_box", "toggle_obstacles", "drift_reward", "STEP_FIELDS",
    "P_WIDTH", "P_HEIGHT", "P_HL", "P_HW", "P_CF", "P_CT", "P_CD", "P_W1", "P_W2", "P_W3",
    "P_RADIUS", "P_TOL", "P_RATE", "P_BIAS",
]

(P_WIDTH, P_HEIGHT, P_HL, P_HW, P_CF, P_CT, P_CD, P_W1, P_W2, P_W3, P_RADIUS, P_TOL, P_RATE, P_BIAS) = range(14)

# Layout of the float64[7] that step_box fills: what the env logs for every step.
STEP_FIELDS = ("reward", "r_distance", "r_rotation", "r_obstacle", "moved", "reached", "distance")


def pack_params(cfg: WorldConfig) -> np.ndarray:
    """The world constants as the vector the kernels index with the P_* names."""
    w1, w2, w3 = cfg.weights
    return np.array(
        [cfg.width, cfg.height, cfg.box_length / 2, cfg.box_width / 2, cfg.c_f, cfg.c_t, cfg.c_d,
         w1, w2, w3, cfg.detection_radius, cfg.goal_tolerance, cfg.dynamic_rate, cfg.reward_bias],
        dtype=np.float64,
    )


@njit(cache=True)
def step_box(
    pose: np.ndarray, obstacles: np.ndarray, active: np.ndarray, goal: np.ndarray,
    actions: np.ndarray, forces: np.ndarray, contacts: np.ndarray, directions: np.ndarray,
    params: np.ndarray, out: np.ndarray,
) -> None:
    """Apply one joint push to ``pose`` in place and write the step's figures to ``out``."""
    x, y, a = pose[0], pose[1], pose[2]
    fx, fy, torque = net_push(actions, forces, contacts, directions)
    nx, ny, na, wx, wy = box_response(x, y, a, fx, fy, torque, params[P_CF], params[P_CT])
    moved = pose_is_free(nx, ny, na, params[P_HL], params[P_HW], params[P_WIDTH], params[P_HEIGHT], obstacles, active)
    if not moved:
        nx, ny, na = x, y, a
    d_old = math.hypot(goal[0] - x, goal[1] - y)
    d_new = math.hypot(goal[0] - nx, goal[1] - ny)
    r_d = distance_term(d_old, d_new, params[P_CD])
    r_r = rotation_term(na - a)
    r_o = obstacle_term(x, y, wx, wy, params[P_RADIUS], obstacles, active)
    pose[0], pose[1], pose[2] = nx, ny, na
    out[0] = params[P_W1] * r_d + params[P_W2] * r_r + params[P_W3] * r_o
    out[1] = r_d
    out[2] = r_r
    out[3] = r_o
    out[4] = 1.0 if moved else 0.0
    out[5] = 1.0 if d_new <= params[P_TOL] else 0.0
    out[6] = d_new


@njit(cache=True)
def drift_reward(out: np.ndarray, bias: np.ndarray, params: np.ndarray, rng_state: np.ndarray) -> None:
    """With ``reward_bias`` σ > 0, b ← b + σ·N(0, 1) and the step's reward becomes r + b (eq 4.3–4.4):
    what the robots receive carries a drifting offset none of them caused. A no-op at σ = 0."""
    sigma = params[P_BIAS]
    if sigma > 0.0:
        bias[0] += sigma * prng.normal(rng_state)
        out[0] += bias[0]


@njit(cache=True)
def toggle_obstacles(
    pose: np.ndarray, obstacles: np.ndarray, active: np.ndarray, removable: np.ndarray,
    goal: np.ndarray, params: np.ndarray, rng_state: np.ndarray,
) -> int:
    """Dynamic environment: each removable obstacle flips presence with probability rate.

    An obstacle only appears where it touches neither the box nor the goal's clearance
    disc, so the world never becomes invalid. Returns how many obstacles changed.
    """
    rate = params[P_RATE]
    if rate <= 0.0:
        return 0
    changed = 0
    clearance = math.hypot(params[P_HL], params[P_HW])
    for j in range(obstacles.shape[0]):
        if not removable[j] or prng.uniform(rng_state) >= rate:
            continue
        if active[j]:
            active[j] = False
            changed += 1
        else:
            ox, oy, r = obstacles[j, 0], obstacles[j, 1], obstacles[j, 2]
            active[j] = True
            blocked = not pose_is_free(pose[0], pose[1], pose[2], params[P_HL], params[P_HW],
                                       params[P_WIDTH], params[P_HEIGHT], obstacles, active)
            if blocked or math.hypot(ox - goal[0], oy - goal[1]) < r + clearance:
                active[j] = False
            else:
                changed += 1
    return changed
