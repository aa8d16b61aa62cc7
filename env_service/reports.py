"""The step-critical path into the env (issue #17): each robot's `StepReport` arrives as a
publication on its own key and is applied as ``set_robot_action`` + ``set_robot_ready``, on the
env's executor where it lands.
Nothing is replied; the step event acknowledges it, and a refused or lost report is
recovered by the robot, which sends the two calls after its wait timeout."""

from __future__ import annotations

import logging
import time

from env_service.service import EnvService
from protocol.codec import DecodeError, decode
from protocol.keys import Keys
from protocol.models import ErrorKind, StepReport
from transport.rpc import ServiceError
from transport.trace import Tracer
from transport.base import Transport
from transport.executor import Executor
from transport.wire_faults import WireFaults

__all__ = ["StepReports"]

log = logging.getLogger(__name__)

METHOD = "report_step"  # how a report appears in the env's traces


class StepReports:
    """Subscribes to every robot's report key; a report must name the robot whose key it came on."""

    def __init__(self, transport: Transport, keys: Keys, service: EnvService, trace: Tracer | None = None,
                 executor: Executor | None = None) -> None:
        self.service, self._trace = service, trace
        self._prefix = keys.step_report("")
        self.refused = 0  # reports dropped: undecodable, on another robot's key, or refused by the barrier
        self.undecodable = WireFaults(log)
        self._sub = transport.subscribe(keys.step_report("*"), self._on_report, executor)

    def _on_report(self, key: str, payload: bytes) -> None:
        t0 = time.perf_counter()
        ok = False
        try:
            report = decode(payload, StepReport)
            if key != self._prefix + str(report.robot_id):
                raise ServiceError(ErrorKind.BAD_REQUEST, f"robot {report.robot_id}'s report on {key}")
            self.service.report_step(report)
            ok = True
        except DecodeError as exc:
            self.refused += 1
            self.undecodable(key, exc)
        except ServiceError as exc:
            self.refused += 1
            log.debug("step report on %s refused: %s", key, exc)  # the robot's timeout sends it as calls
        if self._trace is not None:
            self._trace(METHOD, ok, (time.perf_counter() - t0) * 1e6, time.time())

    def close(self) -> None:
        self._sub.close()
