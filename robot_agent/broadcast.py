"""What a robot tells observers, a few times a second: its `RobotState` on
``robot/<id>/state`` and the trace of the calls its server answered on
``trace/robot/<id>`` (docs/architecture.md §5). A timer of the robot's executor: it runs
between the robot's other work, on the robot thread."""

from __future__ import annotations

from protocol.codec import encode
from protocol.keys import Keys
from robot_agent.agent import RobotAgent
from transport.base import Transport
from transport.trace import TraceBuffer, Tracer

__all__ = ["RobotBroadcast"]


class RobotBroadcast:
    def __init__(self, transport: Transport, keys: Keys, agent: RobotAgent, *, tick: float = 0.25,
                 trace: bool = True) -> None:
        self.transport, self.keys, self.agent = transport, keys, agent
        service = f"robot/{agent.robot_id}"
        trace_key = keys.trace(service)
        self._state_key = keys.robot_state(agent.robot_id)
        self.traces = TraceBuffer(service, lambda b: transport.publish(trace_key, encode(b))) if trace else None
        self._timer = agent.executor.every(tick, self._publish)

    @property
    def tracer(self) -> Tracer | None:
        """What the robot's server records each call with (None: not traced)."""
        return self.traces.record if self.traces is not None else None

    def _publish(self) -> None:
        self.transport.publish(self._state_key, encode(self.agent.state()))
        if self.traces is not None:
            self.traces.flush()

    def close(self) -> None:
        """Stop, after a last state (alive: false once the agent stopped) and the last traces."""
        if not self._timer.cancelled:
            self._timer.cancel()
            self._publish()
