"""The thesis's two remote interfaces (Appendix: envServerInterface, robotServerInterface)
as data: Java name, Python name, request and reply model of every method. The RPC layer,
the typed stubs and the README's interface table are all built from these tables."""

from __future__ import annotations

from dataclasses import dataclass

from protocol import models as m

__all__ = ["Method", "Interface", "ENV_INTERFACE", "ROBOT_INTERFACE", "markdown_table"]


@dataclass(frozen=True)
class Method:
    java: str
    name: str
    request: type[m.Message]
    reply: type[m.Message]
    idempotent: bool = True  # safe to retry when no reply came
    # the request names a robot (robot_id); the env also serves it on that robot's own key,
    # env/rpc/<method>/robot/<id>, where a robot_id of another robot is refused. Access rules
    # (protocol/security.py) let robot k use only its key, so no robot can act for another.
    robot_scoped: bool = False
    # it changes nothing: the env answers it from its latest view without waiting for its loop,
    # and the access rules let observers (and robots, on the env) call it
    read_only: bool = False


@dataclass(frozen=True)
class Interface:
    java: str
    methods: tuple[Method, ...]

    def method(self, name: str) -> Method:
        for meth in self.methods:
            if meth.name == name:
                return meth
        raise KeyError(f"{self.java} has no method {name!r}")


ENV_INTERFACE = Interface("envServerInterface", (
    Method("addRobot", "add_robot", m.RobotData, m.RobotIdReply, robot_scoped=True),  # a repeat is a retry
    Method("getGoal", "get_goal", m.Empty, m.PointReply, read_only=True),
    Method("getObstacleGroup", "get_obstacle_group", m.Empty, m.ObstacleList, read_only=True),
    Method("getBoxPose", "get_box_pose", m.Empty, m.PoseReply, read_only=True),
    Method("getBoxDimension", "get_box_dimension", m.Empty, m.BoxDimension, read_only=True),
    Method("getRobotUrlList", "get_robot_url_list", m.Empty, m.UrlList, read_only=True),
    Method("getRobotStatusList", "get_robot_status_list", m.Empty, m.RobotStatusList, read_only=True),
    Method("getGlobalReward", "get_global_reward", m.Empty, m.FloatReply, read_only=True),
    Method("getDetectionRadius", "get_detection_radius", m.Empty, m.FloatReply, read_only=True),
    Method("getRobotPoseList", "get_robot_pose_list", m.Empty, m.PoseList, read_only=True),
    Method("getRobotDataList", "get_robot_data_list", m.Empty, m.RobotDataList, read_only=True),
    Method("awakeAllRobots", "awake_all_robots", m.Empty, m.Empty, idempotent=False),
    Method("awakeRobot", "awake_robot", m.RobotId, m.Empty, idempotent=False),
    Method("allRobotReady", "all_robot_ready", m.Empty, m.BoolReply, read_only=True),
    Method("setRobotAction", "set_robot_action", m.SetRobotAction, m.Empty, robot_scoped=True),
    Method("setRobotReady", "set_robot_ready", m.RobotId, m.Empty, robot_scoped=True),
    Method("setBoxPose", "set_box_pose", m.SetBoxPose, m.Empty),
    Method("clearAllRobotReady", "clear_all_robot_ready", m.Empty, m.Empty),
    Method("setRobotPose", "set_robot_pose", m.SetRobotPose, m.Empty, robot_scoped=True),
    Method("setRobotStatus", "set_robot_status", m.SetRobotStatus, m.Empty, robot_scoped=True),
    Method("(round state)", "get_round_state", m.Empty, m.RoundState, read_only=True),
))

ROBOT_INTERFACE = Interface("robotServerInterface", (
    Method("receiveRobotActionList", "receive_robot_action_list", m.ActionList, m.Empty, idempotent=False),
    Method("getPose", "get_pose", m.Empty, m.PoseReply, read_only=True),
    Method("awakeMe", "awake_me", m.Empty, m.BoolReply, idempotent=False),
    Method("isSleeping", "is_sleeping", m.Empty, m.BoolReply, read_only=True),
))


def markdown_table() -> str:
    """The README's interface table: Java method → Python method → key → request/reply."""
    rows = ["| interface | Java method | Python method | key expression | request → reply |", "|---|---|---|---|---|"]
    for iface, key in ((ENV_INTERFACE, "sqkf/<world>/env/rpc/"), (ROBOT_INTERFACE, "sqkf/<world>/robot/<id>/rpc/")):
        for meth in iface.methods:
            rows.append(f"| {iface.java} | `{meth.java}` | `{meth.name}` | `{key}{meth.name}` | "
                        f"`{meth.request.__name__}` → `{meth.reply.__name__}` |")
    return "\n".join(rows)
