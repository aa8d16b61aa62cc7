"""Make the world a configuration names (docs/architecture.md §7). The backends are
``"module:Class"`` strings (`world.config.WORLD_BACKENDS`), as Gymnasium's registry names its
environments, imported only when a world is made: a process that runs the kinematic world never
loads pymunk."""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

from world.config import WORLD_BACKENDS, WorldConfig

if TYPE_CHECKING:
    from world.kinematic import World

__all__ = ["make_world"]


def make_world(config: WorldConfig, seed: int | None = None) -> World:
    """The world ``config.backend`` names, seeded with ``seed``."""
    module, _, name = WORLD_BACKENDS[config.backend].partition(":")
    world_class: type[World] = getattr(importlib.import_module(module), name)
    return world_class(config, seed)
