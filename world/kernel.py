"""One compiled world step: box response, the stay-free rule, reward and goal test.

The `World` class and the fast trainer both call `step_box`, so training and the
distributed env run the same arithmetic. World constants travel in one float64 vector
(`pack_params`) because compiled code takes arrays, not pydantic models.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from world.config import WorldConfig
from world.dynamics import box_response, net_push, pose_is_free
from world.reward import step_reward
from kernels import rng as prng

__all__ = [
    "pack_params", "step_box", "toggle_obstacles", "drift_reward", "world_step", "STEP_FIELDS", "STEP_SIZE", "step_out",
    "S_REWARD", "S_R_DISTANCE", "S_R_ROTATION", "S_R_OBSTACLE", "S_MOVED", "S_REACHED", "S_DISTANCE",
    "P_WIDTH", "P_HEIGHT", "P_HL", "P_HW", "P_CF", "P_CT", "P_CD", "P_W1", "P_W2", "P_W3",
    "P_RADIUS", "P_TOL", "P_RATE", "P_BIAS",
]

(P_WIDTH, P_HEIGHT, P_HL, P_HW, P_CF, P_CT, P_CD, P_W1, P_W2, P_W3, P_RADIUS, P_TOL, P_RATE, P_BIAS) = range(14)

# Layout of the float64 vector that step_box fills (a compiled function's several results), by name:
# what the env logs for every step. `step_out()` makes one.
STEP_FIELDS = ("reward", "r_distance", "r_rotation", "r_obstacle", "moved", "reached", "distance")
(S_REWARD, S_R_DISTANCE, S_R_ROTATION, S_R_OBSTACLE, S_MOVED, S_REACHED, S_DISTANCE) = range(len(STEP_FIELDS))
STEP_SIZE = len(STEP_FIELDS)


def step_out() -> np.ndarray:
    """A vector for `step_box` to fill (read it with the S_* names)."""
    return np.zeros(STEP_SIZE)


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
    reward, r_d, r_r, r_o, d_new = step_reward((x, y, a), (nx, ny, na), goal[0], goal[1], wx, wy, params[P_CD],
                                               params[P_RADIUS], (params[P_W1], params[P_W2], params[P_W3]),
                                               obstacles, active)
    pose[0], pose[1], pose[2] = nx, ny, na
    out[S_REWARD] = reward
    out[S_R_DISTANCE] = r_d
    out[S_R_ROTATION] = r_r
    out[S_R_OBSTACLE] = r_o
    out[S_MOVED] = 1.0 if moved else 0.0
    out[S_REACHED] = 1.0 if d_new <= params[P_TOL] else 0.0
    out[S_DISTANCE] = d_new


@njit(cache=True)
def drift_reward(out: np.ndarray, bias: np.ndarray, params: np.ndarray, rng_state: np.ndarray) -> None:
    """With ``reward_bias`` σ > 0, b ← b + σ·N(0, 1) and the step's reward becomes r + b (eq 4.3–4.4):
    what the robots receive carries a drifting offset none of them caused. A no-op at σ = 0."""
    sigma = params[P_BIAS]
    if sigma > 0.0:
        bias[0] += sigma * prng.normal(rng_state)
        out[S_REWARD] += bias[0]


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


@njit(cache=True)
def world_step(
    pose: np.ndarray, obstacles: np.ndarray, active: np.ndarray, removable: np.ndarray, goal: np.ndarray,
    actions: np.ndarray, forces: np.ndarray, contacts: np.ndarray, directions: np.ndarray, params: np.ndarray,
    bias: np.ndarray, rng_state: np.ndarray, out: np.ndarray,
) -> int:
    """A whole step of the world in one call: `step_box`, `drift_reward`, `toggle_obstacles`, in
    the trainer's order; returns how many obstacles changed."""
    step_box(pose, obstacles, active, goal, actions, forces, contacts, directions, params, out)
    drift_reward(out, bias, params, rng_state)
    return toggle_obstacles(pose, obstacles, active, removable, goal, params, rng_state)
