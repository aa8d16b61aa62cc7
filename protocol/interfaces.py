"""The thesis's two remote interfaces (Appendix: envServerInterface, robotServerInterface) as
classes whose attributes are `Method`s: each names its Java method, its request and reply
models, and how it may be called.

A server implements methods of the same names (`transport.rpc.serve_interface`). A client is
the interface bound to something that can carry a call (`transport.rpc.EnvClient`): there a
`Method` is a typed call, so ``env.get_box_pose()`` returns a `PoseReply`. The README's
interface table is built from these classes as well.
"""

from __future__ import annotations

from typing import Any, ClassVar, Generic, Protocol, TypeVar, overload

from protocol import models as m

__all__ = ["Method", "Interface", "Call", "Caller", "EnvServerInterface", "RobotServerInterface", "ENV_INTERFACE",
           "ROBOT_INTERFACE", "markdown_table"]

Req = TypeVar("Req", bound=m.Message)
Rep = TypeVar("Rep", bound=m.Message)
Req_contra = TypeVar("Req_contra", bound=m.Message, contravariant=True)
Rep_co = TypeVar("Rep_co", bound=m.Message, covariant=True)


class Caller(Protocol):
    """What carries a call: a client (`transport.rpc.Client`)."""

    def invoke(self, method: Method[Any, Rep], request: m.Message | None, timeout: float | None) -> Rep: ...


class Call(Protocol[Req_contra, Rep_co]):
    """A remote method bound to a caller: ``call(request, timeout=…)`` returns the reply
    (a method that takes `Empty` may be called with no request)."""

    def __call__(self, request: Req_contra = ..., /, *, timeout: float | None = None) -> Rep_co: ...


class _Bound:
    __slots__ = ("_invoke", "_method")

    def __init__(self, caller: Caller, method: Method[Any, Any]) -> None:
        self._invoke, self._method = caller.invoke, method

    def __call__(self, request: m.Message | None = None, /, *, timeout: float | None = None) -> m.Message:
        return self._invoke(self._method, request, timeout)


class Method(Generic[Req, Rep]):
    """One remote method. ``idempotent``: safe to retry when no reply came. ``robot_scoped``:
    the request names a robot (robot_id), and the env also serves it on that robot's own key,
    ``env/rpc/<method>/robot/<id>``, where a robot_id of another robot is refused; the access
    rules (`transport.security`) let robot k use only its key, so no robot can act for another.
    ``read_only``: it changes nothing, so the env answers it from its latest view without waiting
    for its world, and the access rules let observers call it."""

    name: str

    def __init__(self, java: str, request: type[Req], reply: type[Rep], *, idempotent: bool = True,
                 robot_scoped: bool = False, read_only: bool = False) -> None:
        self.java, self.request, self.reply = java, request, reply
        self.idempotent, self.robot_scoped, self.read_only = idempotent, robot_scoped, read_only

    def __set_name__(self, owner: type, name: str) -> None:
        self.name = name

    @overload
    def __get__(self, obj: None, owner: type) -> Method[Req, Rep]: ...

    @overload
    def __get__(self, obj: Caller, owner: type) -> Call[Req, Rep]: ...

    def __get__(self, obj: Caller | None, owner: type) -> Method[Req, Rep] | Call[Req, Rep]:
        if obj is None:
            return self
        bound = _Bound(obj, self)
        vars(obj)[self.name] = bound  # the caller's next look-up finds it at once
        return bound

    def __repr__(self) -> str:
        return f"Method({self.java!r} → {self.name}: {self.request.__name__} → {self.reply.__name__})"


class Interface:
    """A remote interface: its Java name and its `Method`s, in the order declared."""

    java: ClassVar[str] = ""
    methods: ClassVar[tuple[Method[Any, Any], ...]] = ()

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        found: dict[str, Method[Any, Any]] = {}
        for klass in reversed(cls.__mro__):
            found.update({k: v for k, v in vars(klass).items() if isinstance(v, Method)})
        cls.methods = tuple(found.values())

    @classmethod
    def method(cls, name: str) -> Method[Any, Any]:
        for meth in cls.methods:
            if meth.name == name:
                return meth
        raise KeyError(f"{cls.java} has no method {name!r}")


class EnvServerInterface(Interface):
    """envServerInterface: what robots, tools and observers call on the env."""

    java = "envServerInterface"
    add_robot = Method("addRobot", m.RobotData, m.RobotIdReply, robot_scoped=True)  # a repeat is a retry
    get_goal = Method("getGoal", m.Empty, m.PointReply, read_only=True)
    get_obstacle_group = Method("getObstacleGroup", m.Empty, m.ObstacleList, read_only=True)
    get_box_pose = Method("getBoxPose", m.Empty, m.PoseReply, read_only=True)
    get_box_dimension = Method("getBoxDimension", m.Empty, m.BoxDimension, read_only=True)
    get_robot_url_list = Method("getRobotUrlList", m.Empty, m.UrlList, read_only=True)
    get_robot_status_list = Method("getRobotStatusList", m.Empty, m.RobotStatusList, read_only=True)
    get_global_reward = Method("getGlobalReward", m.Empty, m.FloatReply, read_only=True)
    get_detection_radius = Method("getDetectionRadius", m.Empty, m.FloatReply, read_only=True)
    get_robot_pose_list = Method("getRobotPoseList", m.Empty, m.PoseList, read_only=True)
    get_robot_data_list = Method("getRobotDataList", m.Empty, m.RobotDataList, read_only=True)
    awake_all_robots = Method("awakeAllRobots", m.Empty, m.Empty, idempotent=False)
    awake_robot = Method("awakeRobot", m.RobotId, m.Empty, idempotent=False)
    all_robot_ready = Method("allRobotReady", m.Empty, m.BoolReply, read_only=True)
    set_robot_action = Method("setRobotAction", m.SetRobotAction, m.Empty, robot_scoped=True)
    set_robot_ready = Method("setRobotReady", m.RobotId, m.Empty, robot_scoped=True)
    set_box_pose = Method("setBoxPose", m.SetBoxPose, m.Empty)
    clear_all_robot_ready = Method("clearAllRobotReady", m.Empty, m.Empty)
    set_robot_pose = Method("setRobotPose", m.SetRobotPose, m.Empty, robot_scoped=True)
    set_robot_status = Method("setRobotStatus", m.SetRobotStatus, m.Empty, robot_scoped=True)
    get_round_state = Method("(round state)", m.Empty, m.RoundState, read_only=True)
    get_step_event = Method("(a step's event again)", m.StepQuery, m.StepEvent, read_only=True)


class RobotServerInterface(Interface):
    """robotServerInterface: what peers and the env call on a robot."""

    java = "robotServerInterface"
    receive_robot_action_list = Method("receiveRobotActionList", m.ActionList, m.Empty, idempotent=False)
    get_pose = Method("getPose", m.Empty, m.PoseReply, read_only=True)
    awake_me = Method("awakeMe", m.Empty, m.BoolReply, idempotent=False)
    is_sleeping = Method("isSleeping", m.Empty, m.BoolReply, read_only=True)


ENV_INTERFACE = EnvServerInterface
ROBOT_INTERFACE = RobotServerInterface


def markdown_table() -> str:
    """The README's interface table: Java method → Python method → key → request/reply."""
    rows = ["| interface | Java method | Python method | key expression | request → reply |", "|---|---|---|---|---|"]
    for iface, key in ((ENV_INTERFACE, "sqkf/<world>/env/rpc/"), (ROBOT_INTERFACE, "sqkf/<world>/robot/<id>/rpc/")):
        for meth in iface.methods:
            rows.append(f"| {iface.java} | `{meth.java}` | `{meth.name}` | `{key}{meth.name}` | "
                        f"`{meth.request.__name__}` → `{meth.reply.__name__}` |")
    return "\n".join(rows)
