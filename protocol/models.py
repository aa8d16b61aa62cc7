"""Every request, reply and event that crosses a process boundary, as pydantic v2 models
(thesis Appendix: objPose, point, obstacle, robotData; docs/architecture.md §5).

Models are frozen and reject unknown fields, so a malformed message fails at the
boundary with a message that names the field.
"""

from __future__ import annotations

import enum
from typing import Annotated, ClassVar

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from protocol.actions import N_ACTIONS

__all__ = [
    "EMPTY", "ABSENT", "SlotAction", "Message", "Empty", "Pose", "Point", "Obstacle", "BoxDimension", "RobotData", "RobotStatus",
    "RobotId", "RobotIdReply", "BoolReply", "FloatReply", "PoseReply", "PointReply", "ObstacleList",
    "RobotDataList", "RobotStatusList", "PoseList", "UrlList", "SetRobotAction", "StepReport", "SetRobotPose",
    "SetRobotStatus", "SetBoxPose", "ActionList", "StepEvent", "RoundEvent", "RoundPhase", "RoundState",
    "StepQuery",
    "RobotState", "TraceBatch", "WorldEvent", "VisionPose", "VisionPoses", "PushCommand", "StrategyCommand", "TransportState", "ErrorKind", "ErrorReply",
]


class Message(BaseModel):
    """Base of every wire model: frozen, strict about unknown fields, versioned by name."""

    model_config = ConfigDict(frozen=True, extra="forbid")
    schema_version: ClassVar[int] = 1


class Empty(Message):
    """A request or reply that carries nothing (Java ``void`` / no arguments)."""


EMPTY = Empty()  # frozen: one shared instance for the many calls that reply with nothing


Finite = Annotated[float, Field(allow_inf_nan=False)]  # checked in pydantic-core: no Python call per field


class Point(Message):
    """thesis ``point``."""

    x: Finite
    y: Finite


class Pose(Message):
    """thesis ``objPose``: position and heading (radians, counter-clockwise)."""

    x: Finite
    y: Finite
    theta: Finite = 0.0


class Obstacle(Message):
    """thesis ``obstacle``: a disc, possibly removable (§3.3)."""

    x: Finite
    y: Finite
    radius: float = Field(gt=0)
    removable: bool = False


class BoxDimension(Message):
    length: float = Field(gt=0)
    width: float = Field(gt=0)


class RobotData(Message):
    """thesis ``robotData``: what a robot registers with (``addRobot``)."""

    robot_id: int = Field(ge=0, le=999)
    url: str = Field(min_length=1, max_length=200, description="how peers reach it (its key prefix)")
    force: float = Field(10.0, gt=0)
    pose: Pose = Pose(x=0.0, y=0.0)
    status: bool = True


class RobotStatus(Message):
    robot_id: int
    alive: bool


class RobotId(Message):
    """``round`` and ``step`` (optional) make a retried ``setRobotReady`` harmless: the env
    ignores one for a step or round it has already finished (a lost reply is retried over a
    lossy link)."""

    robot_id: int = Field(ge=0, le=999)
    round: int = Field(-1, ge=-1, description="the round this call belongs to (−1: not stated)")
    step: int = Field(-1, ge=-1, description="the step this call belongs to (−1: not stated, or the round's end)")


class RobotIdReply(Message):
    robot_id: int


class BoolReply(Message):
    value: bool


class FloatReply(Message):
    value: float


class PoseReply(Message):
    pose: Pose


class PointReply(Message):
    point: Point


class ObstacleList(Message):
    obstacles: tuple[Obstacle, ...]


class RobotDataList(Message):
    robots: tuple[RobotData, ...]


class RobotStatusList(Message):
    statuses: tuple[RobotStatus, ...]


class PoseList(Message):
    poses: tuple[Pose, ...]


class UrlList(Message):
    urls: tuple[str, ...]


class SetRobotAction(Message):
    robot_id: int = Field(ge=0, le=999)
    action: int = Field(ge=0, lt=N_ACTIONS)
    round: int = Field(-1, ge=-1, description="as in RobotId: a retry for a finished round is ignored")
    step: int = Field(-1, ge=-1, description="as in RobotId: a retry for an applied step is ignored")


class StepReport(SetRobotAction):
    """``setRobotAction`` and ``setRobotReady`` in one publication: the step-critical message a
    robot sends the env without waiting for a reply. The step event is its acknowledgement; a
    robot that sees none within its wait timeout sends both again as calls (which are
    idempotent and report a refusal)."""


class SetRobotPose(Message):
    robot_id: int = Field(ge=0, le=999)
    pose: Pose


class SetRobotStatus(Message):
    robot_id: int = Field(ge=0, le=999)
    status: bool


class SetBoxPose(Message):
    pose: Pose


PushAction = Annotated[int, Field(ge=0, lt=N_ACTIONS, description="a push action of Fig 3.16")]
ABSENT = -1  # a robot's slot in a joint action when it is not in the team this step (it left or died)
SlotAction = Annotated[int, Field(ge=ABSENT, lt=N_ACTIONS,
                                  description="a push action, or −1 (ABSENT): that robot is out of the team")]


class ActionList(Message):
    """``receiveRobotActionList(actionList, isInitialAction)``: the actions chosen so far this step.

    ``planned``: the leader's planner holds the decision rights (§2.5) and the list is the
    whole team's joint action; robot i takes ``actions[i]`` and hands the list on."""

    schema_version: ClassVar[int] = 4

    actions: tuple[SlotAction, ...] = Field(max_length=N_ACTIONS)
    is_initial_action: bool
    step: int = Field(-1, description="the step these actions belong to (−1: not stated)")
    planned: bool = False
    round: int = Field(-1, description="the round of that step (−1: not stated); a list delayed past its "
                                       "round's end must not pass for the next round's step of the same number")

    @field_validator("actions")
    @classmethod
    def _distinct(cls, v: tuple[int, ...]) -> tuple[int, ...]:
        taken = [a for a in v if a != ABSENT]
        if len(set(taken)) != len(taken):
            raise ValueError("actions: an action appears twice; SQKF robots exclude taken actions (§4.2.1)")
        return v


class StepEvent(Message):
    """Published by the env after each box response. It is also the step's wake-up: a robot
    learns from it without further calls (reward, new box pose, the joint action); goal
    and obstacles it re-reads only when ``world_version`` changed."""

    schema_version: ClassVar[int] = 3
    round: int
    step: int
    actions: tuple[SlotAction, ...]
    reward: Finite
    r_distance: Finite
    r_rotation: Finite
    r_obstacle: Finite
    box: Pose
    goal: Point
    moved: bool
    reached: bool
    done: bool
    world_version: int = Field(0, description="as in RoundState: changes with the goal or the obstacle group")
    members: tuple[int, ...] = Field((), description="the robots taking part in the next step, in sequence order")


class RoundEvent(Message):
    """Published by the env when a round ends."""

    round: int
    steps: int
    reached: bool
    reward_sum: float


class RoundPhase(enum.StrEnum):
    """Where a round is: the robots are choosing this step's actions, or the round has ended
    and the env waits for every robot to have learned from its last step."""

    CHOOSING = "choosing"
    ROUND_OVER = "round_over"


class RoundState(Message):
    """Where the round stands: what a robot asks after a lost wake-up."""

    round: int
    step: int
    phase: RoundPhase
    ready: tuple[int, ...]
    done: bool
    reached: bool = False
    last_actions: tuple[int, ...] = ()
    world_version: int = Field(0, description="changes whenever the goal or the obstacle group changes")
    members: tuple[int, ...] = Field((), description="the robots taking part in this step, in sequence order")
    chosen: tuple[SlotAction, ...] = Field((), description="per robot id, its action set for this step or −1")
    env_run: str = Field("", description="which run of the env this is: a restarted env is another run, although "
                                          "it may go on with the same round numbers (from its event log)")


class StepQuery(Message):
    """Which step's event a robot asks for: the one whose wake-up it never got (its link
    dropped, or the env was restarted, while it waited for the box response)."""

    round: int = Field(ge=0)
    step: int = Field(ge=0)
    env_run: str = Field("", description="the env run the robot played that step with ('': the one answering)")


class RobotState(Message):
    """Published by each robot a few times a second: status, pose, sleeping flag, last action.

    In the kinematic world a robot stands at the contact point of its last push, facing
    the push direction (Fig 3.16)."""

    robot_id: int
    alive: bool
    sleeping: bool
    pose: Pose
    last_action: int = -1
    force: float = 0.0
    round: int = -1
    step: int = -1
    retries: int = Field(0, description="RPC calls this robot had to repeat (no reply, then sent again)")
    timeouts: int = Field(0, description="RPC calls that found no reply after every retry")
    lost_wakeups: int = Field(0, description="waits that ran out and were recovered from the env's round state")
    rejoins: int = Field(0, description="times this robot re-registered after losing the env")


class WorldEvent(Message):
    """The env's world as a late joiner (monitor, recorder) needs it: published at each
    change of goal or obstacles and every couple of seconds."""

    round: int
    step: int
    world_version: int
    width: float = Field(gt=0)
    height: float = Field(gt=0)
    box_length: float = Field(gt=0)
    box_width: float = Field(gt=0)
    detection_radius: float = Field(ge=0)
    box: Pose
    goal: Point
    goal_tolerance: float = Field(ge=0)
    obstacles: tuple[Obstacle, ...]


class TraceBatch(Message):
    """The RPCs one service served over a short interval (docs/architecture.md §5 trace key): one entry per
    call, in columns (``methods[calls[i]]`` took ``latency_us[i]`` and succeeded if ``ok[i]``,
    served at wall-clock ``at[i]``), published together so that tracing costs a call a few
    list appends rather than a publication, and a batch stays small."""

    service: str
    methods: tuple[str, ...]
    calls: tuple[int, ...]
    ok: tuple[bool, ...]
    latency_us: tuple[float, ...]
    at: tuple[float, ...]

    @model_validator(mode="after")
    def _columns(self) -> "TraceBatch":
        n = len(self.calls)
        for name in ("ok", "latency_us", "at"):
            if len(getattr(self, name)) != n:
                raise ValueError(f"{name}: {len(getattr(self, name))} entries for {n} calls")
        if any(not 0 <= c < len(self.methods) for c in self.calls):
            raise ValueError(f"calls: an index outside methods (0..{len(self.methods) - 1})")
        return self


class VisionPose(Message):
    """One object's pose as the camera saw it (world units, radians)."""

    name: str = Field(min_length=1, description='"box" or "robot/<id>"')
    x: Finite
    y: Finite
    theta: Finite
    confidence: float = Field(ge=0, le=1)


class VisionPoses(Message):
    """Published by the vision agent for every frame it processed (docs/architecture.md §5 vision/poses)."""

    stamp: float = Field(description="wall-clock time of the frame, seconds since the epoch")
    frame: int = Field(ge=0)
    round: int = Field(-1, description="with the synthetic camera: the env round the frame shows")
    step: int = Field(-1, description="with the synthetic camera: the env step the frame shows")
    poses: tuple[VisionPose, ...]


class PushCommand(Message):
    """One robot's part of a first-version cooperation strategy (thesis Fig 3.6)."""

    alpha: Finite = Field(description="polar angle of the push point on the box boundary, degrees")
    beta: float = Field(ge=-90, le=90, description="push direction from the inward normal, degrees")
    force: float = Field(ge=0)


class StrategyCommand(Message):
    """The learning/evolution agent's decision for one step (thesis §3.3): a push per robot,
    or sweeping (``pushes`` empty)."""

    step: int = Field(ge=0)
    sweep: bool = False
    pushes: tuple[PushCommand, ...] = ()
    source: str = Field("", description='"learning" or "evolution": who the arbitrator took it from')


class TransportState(Message):
    """The first-version world as the vision agent reports it (thesis Fig 3.5 inputs)."""

    step: int = Field(ge=0)
    box: Pose
    goal: Point
    obstacles: tuple[Obstacle, ...]
    reached: bool = False


class ErrorKind(enum.StrEnum):
    """What went wrong with a call: refused by the service (the first six), failed in it,
    or lost on the way (the last four, which the caller's side decides)."""

    BAD_REQUEST = "bad_request"  # malformed, out of range, or not this robot's to make
    UNKNOWN_ROBOT = "unknown_robot"
    DUPLICATE = "duplicate"  # another registration holds this robot id
    NOT_MEMBER = "not_member"  # the robot left the team; add_robot to rejoin
    WRONG_PHASE = "wrong_phase"  # not now: another step, round or phase of the barrier
    NOT_HELD = "not_held"  # no such record: a step the env never applied, or one too old to keep
    INTERNAL = "internal"  # a bug at the far end; it keeps serving
    OVERLOADED = "overloaded"  # too many requests wait at the far end: nothing done, try again later
    TIMEOUT = "timeout"  # delivered, but no reply in time
    UNREACHABLE = "unreachable"  # nobody serves the key
    TRANSPORT = "transport"  # an error reply that is not ours
    BAD_REPLY = "bad_reply"  # a reply that does not decode


class ErrorReply(Message):
    """A remote failure: what went wrong and where."""

    kind: ErrorKind
    message: str
    method: str = ""
