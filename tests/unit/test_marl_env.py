"""The world as a PettingZoo ParallelEnv (issue #10): PettingZoo's own API test, and a
multi-step determinism test (the bundled seed test checks one step only, marl.md §2b)."""

from __future__ import annotations

import numpy as np
from pettingzoo.test import parallel_api_test

from world.config import WorldConfig
from world.marl_env import BoxPushingEnv

CFG = WorldConfig(max_steps=60)


def test_pettingzoo_parallel_api_test_passes_for_both_observations():
    for observation in ("state", "continuous"):
        parallel_api_test(BoxPushingEnv(CFG, observation=observation), num_cycles=300)


def rollout(seed: int, steps: int = 150) -> list[tuple]:
    env = BoxPushingEnv(CFG, observation="continuous")
    obs, _ = env.reset(seed=seed)
    rng = np.random.default_rng(seed)  # the policy's own seeded generator
    out = []
    for _ in range(steps):
        if not env.agents:
            obs, _ = env.reset()
        actions = {a: int(rng.integers(6)) for a in env.agents}
        obs, rewards, terms, truncs, _ = env.step(actions)
        out.append((tuple(np.concatenate(list(obs.values()))) if obs else (), tuple(rewards.values()),
                    tuple(terms.values()), tuple(truncs.values())))
    return out


def test_the_same_seed_gives_the_same_rounds_step_after_step_across_resets():
    """Seeding only through reset(seed=…): 150 steps over several rounds come out identical."""
    a, b = rollout(42), rollout(42)
    assert a == b and rollout(43) != a
    assert sum(any(t) or any(tr) for _, _, t, tr in a) >= 2  # the run crossed round ends


def test_rgb_render_draws_the_round():
    env = BoxPushingEnv(CFG, render_mode="rgb_array")
    env.reset(seed=1)
    env.step({a: 0 for a in env.agents})
    frame = env.render()
    assert frame.ndim == 3 and frame.shape[2] == 3 and frame.dtype == np.uint8 and frame.std() > 0
