"""What a robot knows of the world between steps (thesis §3.4.3.1): the box pose of the last
step, and the goal and obstacle group, which it reads again from the env only when the
env's ``world_version`` says they changed. From them comes the 13-bit state code."""

from __future__ import annotations

from robot_model.perception import state_of
from transport.rpc import EnvClient

__all__ = ["Surroundings"]


class Surroundings:
    def __init__(self, env: EnvClient) -> None:
        self.env = env
        self.radius = 0.0  # the detection radius R of §3.5.2, read once at registration
        self.box: tuple[float, float, float] = (0.0, 0.0, 0.0)
        self.goal: tuple[float, float] = (0.0, 0.0)
        self.obstacles: tuple[tuple[float, float, float], ...] = ()
        self._version: int | None = None

    @property
    def version(self) -> int | None:
        """The world version the goal and obstacles were read at (None: not read yet)."""
        return self._version

    def forget(self) -> None:
        """Another env run numbers its world versions afresh: read goal and obstacles again."""
        self._version = None

    def read_radius(self) -> None:
        self.radius = self.env.get_detection_radius().value

    def state(self, world_version: int | None = None, box: tuple[float, float, float] | None = None) -> int:
        """The state code from the box pose (read from the env unless given), goal and obstacles."""
        if box is None:
            p = self.env.get_box_pose().pose
            box = (p.x, p.y, p.theta)
        self.box = box
        if world_version is None or world_version != self._version:
            goal = self.env.get_goal().point
            obstacles = self.env.get_obstacle_group().obstacles
            self.goal = (goal.x, goal.y)
            self.obstacles = tuple((o.x, o.y, o.radius) for o in obstacles)
            self._version = world_version
        return state_of(box, self.goal, self.obstacles, self.radius)
