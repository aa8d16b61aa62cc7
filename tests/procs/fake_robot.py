"""A separate process serving robotServerInterface over Zenoh, for the multi-process
tests: connects to the hub given on the command line, serves, then declares its
liveliness token; exits cleanly on SIGTERM."""

from __future__ import annotations

import signal
import sys
import threading

from protocol.interfaces import ROBOT_INTERFACE
from protocol.keys import Keys
from protocol.models import ActionList, BoolReply, Empty, ErrorKind, Pose, PoseReply
from transport.rpc import ServiceError, serve_interface
from transport.zenoh_session import ZenohTransport


class Robot:
    def __init__(self, robot_id: int) -> None:
        self.robot_id = robot_id
        self.sleeping = True
        self.last: tuple[int, ...] = ()

    def receive_robot_action_list(self, req: ActionList) -> Empty:
        if req.is_initial_action and req.actions:
            raise ServiceError(ErrorKind.WRONG_PHASE, "an initial action list must be empty")
        self.last = req.actions
        self.sleeping = False
        return Empty()

    def get_pose(self, req: Empty) -> PoseReply:
        return PoseReply(pose=Pose(x=float(self.robot_id), y=float(len(self.last)), theta=0.0))

    def awake_me(self, req: Empty) -> BoolReply:
        was, self.sleeping = self.sleeping, False
        return BoolReply(value=was)

    def is_sleeping(self, req: Empty) -> BoolReply:
        return BoolReply(value=self.sleeping)


def main() -> None:
    endpoint, world, robot_id = sys.argv[1], sys.argv[2], int(sys.argv[3])
    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    keys = Keys(world)
    transport = ZenohTransport.open("client", connect=[endpoint])
    try:
        serve_interface(transport, ROBOT_INTERFACE, Robot(robot_id), lambda m: keys.robot_rpc(robot_id, m))
        transport.declare_token(keys.alive("robot", robot_id))
        stop.wait()
    finally:
        transport.close()


if __name__ == "__main__":
    main()
