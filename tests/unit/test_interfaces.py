"""The thesis's remote interfaces (Appendix: envServerInterface, robotServerInterface) as one
declaration: the servers implement each method with its request and reply models, and the clients
call it as a typed method."""

from __future__ import annotations

import typing

import pytest

from env_service.service import EnvService
from protocol.interfaces import ENV_INTERFACE, ROBOT_INTERFACE, Interface, Method
from protocol.keys import Keys
from protocol.models import PoseReply, RobotData, RobotIdReply
from robot_agent.agent import RobotServer
from transport.inprocess import InProcessTransport
from transport.rpc import EnvClient, RobotClient, serve_interface



def _signature(cls: type, meth: Method) -> tuple[object, object]:
    hints = typing.get_type_hints(getattr(cls, meth.name))
    return hints.get("req"), hints.get("return")


@pytest.mark.parametrize("meth", ENV_INTERFACE.methods, ids=lambda m: m.java)
def test_the_env_implements_each_method_with_its_models(meth: Method) -> None:
    """Appendix, envServerInterface: every method is served with the request and reply it declares."""
    assert _signature(EnvService, meth) == (meth.request, meth.reply)


@pytest.mark.parametrize("meth", ROBOT_INTERFACE.methods, ids=lambda m: m.java)
def test_the_robot_implements_each_method_with_its_models(meth: Method) -> None:
    """Appendix, robotServerInterface: every method is served with the request and reply it declares."""
    assert _signature(RobotServer, meth) == (meth.request, meth.reply)


def test_the_interfaces_keep_the_appendix_order_and_names() -> None:
    """Appendix: envServerInterface opens with addRobot and getGoal; robotServerInterface is
    receiveRobotActionList, getPose, awakeMe, isSleeping."""
    assert [m.java for m in ENV_INTERFACE.methods[:2]] == ["addRobot", "getGoal"]
    assert [m.java for m in ROBOT_INTERFACE.methods] == ["receiveRobotActionList", "getPose", "awakeMe", "isSleeping"]
    assert ENV_INTERFACE.method("get_box_pose").java == "getBoxPose"
    with pytest.raises(KeyError, match="no method 'get_nothing'"):
        ENV_INTERFACE.method("get_nothing")


def test_a_client_is_its_interface_with_typed_methods() -> None:
    """A client carries every method of its interface, and nothing of the other's."""
    transport = InProcessTransport()
    env, robot = EnvClient(transport, Keys("t").env_rpc), RobotClient(transport, lambda m: m)
    assert isinstance(env, ENV_INTERFACE) and isinstance(robot, ROBOT_INTERFACE)
    assert all(callable(getattr(env, m.name)) for m in ENV_INTERFACE.methods)
    assert not hasattr(robot, "get_box_pose") and not hasattr(env, "awake_me")
    assert issubclass(ENV_INTERFACE, Interface) and ENV_INTERFACE.get_box_pose.reply is PoseReply


def test_a_typed_call_sends_its_request_and_returns_its_reply_model() -> None:
    """addRobot(robotData) → the robot's id: the request reaches the server as sent, the reply
    comes back as the interface's reply model."""
    transport, keys, seen = InProcessTransport(), Keys("t"), []

    class Env:
        def __getattr__(self, name: str):  # any other method: not called here
            return lambda req: None

        def add_robot(self, req: RobotData) -> RobotIdReply:
            seen.append(req)
            return RobotIdReply(robot_id=req.robot_id)

    serve_interface(transport, ENV_INTERFACE, Env(), keys.env_rpc)
    data = RobotData(robot_id=2, url="sqkf/t/robot/2")
    reply = EnvClient(transport, keys.env_rpc).add_robot(data)
    assert reply == RobotIdReply(robot_id=2) and seen == [data]
