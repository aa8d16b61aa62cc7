"""The key-expression scheme (docs/architecture.md §5), in one place.

Everything lives under ``sqkf/<world>/`` so several experiments can share one LAN.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

__all__ = ["Keys", "ENV", "DEFAULT_CONNECT"]

ENV = "env"
DEFAULT_CONNECT = "tcp/127.0.0.1:7447"  # `sqkf env`'s default listen endpoint, on this host
_CHUNK = re.compile(r"^[A-Za-z0-9_\-.]+$")


@dataclass(frozen=True)
class Keys:
    """Key expressions of one world."""

    world: str = "default"

    def __post_init__(self) -> None:
        if not _CHUNK.match(self.world):
            raise ValueError(f"world: {self.world!r} must be one key chunk of letters, digits, '_', '-' or '.'")

    @property
    def root(self) -> str:
        return f"sqkf/{self.world}"

    def env_rpc(self, method: str) -> str:
        return f"{self.root}/env/rpc/{method}"

    def env_robot_rpc(self, method: str, robot_id: int) -> str:
        """A robot-scoped env method on that robot's own key (protocol.interfaces.Method.robot_scoped)."""
        return f"{self.root}/env/rpc/{method}/robot/{robot_id}"

    def robot_prefix(self, robot_id: int) -> str:
        return f"{self.root}/robot/{robot_id}"

    def robot_rpc(self, robot_id: int, method: str) -> str:
        return f"{self.robot_prefix(robot_id)}/rpc/{method}"

    def step_report(self, robot_id: int | str = "*") -> str:
        """Where a robot publishes its `StepReport` (its action and readiness in one message)."""
        return f"{self.root}/env/report/{robot_id}"

    def action_list(self, robot_id: int) -> str:
        """Where robot ``robot_id`` receives the action list as a publication (the one-way
        counterpart of its ``receive_robot_action_list`` method)."""
        return f"{self.robot_prefix(robot_id)}/actions"

    @property
    def env_events(self) -> str:
        return f"{self.root}/env/events"

    def robot_state(self, robot_id: int | str = "*") -> str:
        return f"{self.root}/robot/{robot_id}/state"

    @property
    def vision_poses(self) -> str:
        return f"{self.root}/vision/poses"

    @property
    def transport_state(self) -> str:
        """The first version's world state (thesis §3.3)."""
        return f"{self.root}/fv/state"

    @property
    def strategy(self) -> str:
        """The first version's cooperation strategy commands."""
        return f"{self.root}/fv/strategy"

    def assistant_done(self, robot_id: int | str = "*") -> str:
        return f"{self.root}/fv/done/{robot_id}"

    @property
    def sim_truth(self) -> str:
        """The simulated world's own state, for the synthetic camera (observed mode)."""
        return f"{self.root}/sim/truth"

    def trace(self, service: str = "*") -> str:
        return f"{self.root}/trace/{service}"

    def alive(self, service: str, robot_id: int | None = None) -> str:
        base = f"{self.root}/alive/{service}"
        return base if robot_id is None else f"{base}/{robot_id}"

    @property
    def alive_all(self) -> str:
        return f"{self.root}/alive/**"

    @property
    def everything(self) -> str:
        return f"{self.root}/**"
