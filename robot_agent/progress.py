"""What a robot says while it plays: on a terminal one line kept up to date (round, step,
steps/s), otherwise one log line per round, so a robot's terminal or journal is never silent
between "waiting …" and its summary."""

from __future__ import annotations

import logging
import sys
import time
from typing import IO, TYPE_CHECKING

if TYPE_CHECKING:
    from robot_agent.agent import AgentStats, RobotAgent

__all__ = ["RobotProgress", "SUMMARY_HELP"]

log = logging.getLogger("robot_agent")

# what each figure of a robot's last line means (`sqkf robot --help` shows it)
SUMMARY_HELP = ("When it ends, a robot prints one line: the rounds it played a step of; the steps it played; its "
                "lost wake-ups, the times it waited --wait-timeout s for its turn (a wake-up, §6.3) and asked the "
                "env again, a few on a slow or lossy link and none on a quick one; its rejoins, the times it "
                "registered again after the env went away or the team re-formed; with --arbitrate, the steps the "
                "leader planned (§2.5); and with --faults, the faults injected, RPCs sent again, calls unanswered "
                "and action lists rebuilt.")


class RobotProgress:
    """Called each ``every`` s on the robot's executor, and after each round."""

    def __init__(self, agent: "RobotAgent", rounds: int, out: IO[str] | None = None, every: float = 0.5) -> None:
        self.agent, self.rounds = agent, rounds
        self.out = out or sys.stderr
        self.live = self.out.isatty()
        self.t0 = time.monotonic()
        self.round_t0, self.round_steps0 = self.t0, 0
        self._timer = agent.executor.every(every, self.draw) if self.live else None

    def _rate(self, steps: int, since: float) -> float:
        return steps / max(time.monotonic() - since, 1e-9)

    def draw(self) -> None:
        stats = self.agent.stats
        line = (f"robot {self.agent.robot_id}: round {min(stats.rounds + 1, self.rounds)}/{self.rounds}, "
                f"step {max(self.agent.step + 1, 0)}, {self._rate(stats.steps, self.t0):.0f} steps/s")
        self.out.write(f"\r{line}\x1b[K")
        self.out.flush()

    def round_done(self, stats: "AgentStats") -> None:
        if self.live:
            self.draw()
            return
        steps = stats.steps - self.round_steps0
        log.info("robot %d: round %d of %d played, %d steps (%.0f steps/s)", self.agent.robot_id, stats.rounds,
                 self.rounds, steps, self._rate(steps, self.round_t0))
        self.round_t0, self.round_steps0 = time.monotonic(), stats.steps

    def close(self) -> None:
        if self._timer is not None:
            self._timer.cancel()
            self.out.write("\n")
            self.out.flush()
