"""What eq 3.15–3.18 allow the average global reward per round (§4.3, Fig 4.4) to be.

The distance term telescopes: over a round, Σ R_distance = c_d·(D_start − D_end), whatever
the path. So a round's average reward is w1·c_d·(D_start − D_end)/steps plus the averages
of the rotation and obstacle terms, each bounded (eq 3.16: at most 0.1; eq 3.17: at most
1.05 near an obstacle, 1.0 without). Fig 4.4's scale is therefore a statement about how far
the box starts from the goal and how long a round lasts, not only about how well the
robots push: `average_reward_bound` is that statement, `needed_start_distance` its inverse.
"""

from __future__ import annotations

import math

import numpy as np

from world.config import WorldConfig

__all__ = ["MAX_ROTATION_TERM", "MAX_OBSTACLE_TERM", "average_reward_bound", "needed_start_distance",
           "longest_start_distance", "reward_budget"]

MAX_ROTATION_TERM = 0.1  # eq 3.16: cos(0) − 0.9
MAX_OBSTACLE_TERM = 1.5 * (1.0 - 0.3)  # eq 3.17: pushing straight away from the closest obstacle


def average_reward_bound(start_distance: float, steps: int, cfg: WorldConfig) -> float:
    """The largest average reward per round a round of ``steps`` steps can have when the
    box starts ``start_distance`` from the goal (and ends on it)."""
    w1, w2, w3 = cfg.weights
    return w1 * cfg.c_d * start_distance / steps + w2 * MAX_ROTATION_TERM + w3 * MAX_OBSTACLE_TERM


def needed_start_distance(average_reward: float, steps: int, cfg: WorldConfig) -> float:
    """The least start distance for which a round of ``steps`` steps can average ``average_reward``."""
    w1, w2, w3 = cfg.weights
    if w1 * cfg.c_d <= 0:
        return math.inf
    return (average_reward - w2 * MAX_ROTATION_TERM - w3 * MAX_OBSTACLE_TERM) * steps / (w1 * cfg.c_d)


def longest_start_distance(cfg: WorldConfig) -> float:
    """The farthest the box centre can start from a goal in the world: corner to corner of the
    region the centre can reach with the box axis-aligned (the box's half length and half width
    from the walls)."""
    return math.hypot(cfg.width - cfg.box_length, cfg.height - cfg.box_width)


def reward_budget(start_distance: np.ndarray, end_distance: np.ndarray, steps: np.ndarray,
                  terms_mean: np.ndarray, cfg: WorldConfig) -> dict[str, float]:
    """Rounds' average rewards split into eq 3.18's parts, as means over the rounds:
    progress (w1·c_d·(D_start − D_end)/steps), rotation and obstacle (w2, w3 times the round's
    mean term; ``terms_mean`` holds each round's mean (r_d, r_r, r_o))."""
    w1, w2, w3 = cfg.weights
    progress = w1 * cfg.c_d * (start_distance - end_distance) / steps
    return {"start_distance": float(np.mean(start_distance)), "steps": float(np.mean(steps)),
            "progress": float(np.mean(progress)), "rotation": float(np.mean(w2 * terms_mean[:, 1])),
            "obstacle": float(np.mean(w3 * terms_mean[:, 2])),
            "average_reward": float(np.mean(progress + w2 * terms_mean[:, 1] + w3 * terms_mean[:, 2]))}
