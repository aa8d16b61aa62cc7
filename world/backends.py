"""Choose the world backend a configuration asks for (DESIGN §6): the kinematic world of
§3.4.3.3 (the default, for training) or the pymunk physics world."""

from __future__ import annotations

from world.config import WorldConfig
from world.kinematic import World

__all__ = ["make_world"]


def make_world(config: WorldConfig, seed: int | None = None) -> World:
    if config.backend == "physics":
        from world.physics import PhysicsWorld

        return PhysicsWorld(config, seed)
    return World(config, seed)
