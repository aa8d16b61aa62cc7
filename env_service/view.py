"""What the env's read-only methods answer from: a frozen copy of its state, taken by the
thread that owns the World after every change, so readers never touch the World itself and
never wait behind a slow step."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping

from world.config import WorldConfig
from protocol.models import (ABSENT, BoolReply, BoxDimension, Empty, FloatReply, Obstacle, ObstacleList, Point,
                             PointReply, Pose, PoseList, PoseReply, RobotData, RobotDataList, RobotStatus,
                             RobotStatusList, RoundPhase, RoundState, UrlList, WorldEvent)

__all__ = ["EnvView"]


@dataclass(frozen=True)
class EnvView:
    config: WorldConfig
    robots: Mapping[int, RobotData]
    status: Mapping[int, bool]
    poses: Mapping[int, Pose]
    ready: frozenset[int]
    actions: Mapping[int, int]
    members: frozenset[int]
    round_index: int
    step_index: int
    round_done: bool
    reached: bool
    last_actions: tuple[int, ...]
    world_version: int
    global_reward: float
    box: Pose
    goal: Point
    obstacles: tuple[Obstacle, ...]

    def get_goal(self, req: Empty) -> PointReply:
        return PointReply(point=self.goal)

    def get_obstacle_group(self, req: Empty) -> ObstacleList:
        return ObstacleList(obstacles=self.obstacles)

    def get_box_pose(self, req: Empty) -> PoseReply:
        return PoseReply(pose=self.box)

    def get_box_dimension(self, req: Empty) -> BoxDimension:
        return BoxDimension(length=self.config.box_length, width=self.config.box_width)

    def get_detection_radius(self, req: Empty) -> FloatReply:
        return FloatReply(value=self.config.detection_radius)

    def get_global_reward(self, req: Empty) -> FloatReply:
        return FloatReply(value=self.global_reward)

    def get_robot_url_list(self, req: Empty) -> UrlList:
        return UrlList(urls=tuple(self.robots[i].url for i in sorted(self.robots)))

    def get_robot_status_list(self, req: Empty) -> RobotStatusList:
        return RobotStatusList(statuses=tuple(RobotStatus(robot_id=i, alive=self.status[i]) for i in sorted(self.robots)))

    def get_robot_pose_list(self, req: Empty) -> PoseList:
        return PoseList(poses=tuple(self.poses[i] for i in sorted(self.robots)))

    def get_robot_data_list(self, req: Empty) -> RobotDataList:
        return RobotDataList(robots=tuple(self.robots[i].model_copy(update={"pose": self.poses[i],
                                                                          "status": self.status[i]})
                                          for i in sorted(self.robots)))

    def all_robot_ready(self, req: Empty) -> BoolReply:
        return BoolReply(value=bool(self.members) and self.members <= self.ready)

    def get_round_state(self, req: Empty) -> RoundState:
        return RoundState(round=self.round_index, step=self.step_index,
                          phase=RoundPhase.ROUND_OVER if self.round_done else RoundPhase.CHOOSING,
                          ready=tuple(sorted(self.ready)), done=self.round_done,
                          reached=bool(self.round_done and self.reached), last_actions=self.last_actions,
                          world_version=self.world_version, members=tuple(sorted(self.members)),
                          chosen=tuple(self.actions.get(i, ABSENT) for i in range(self.config.n_robots)))

    def world_event(self) -> WorldEvent:
        """The world as an observer joining now needs it (goal, obstacles, sizes, box)."""
        cfg = self.config
        return WorldEvent(round=self.round_index, step=self.step_index, world_version=self.world_version,
                          width=cfg.width, height=cfg.height, box_length=cfg.box_length, box_width=cfg.box_width,
                          detection_radius=cfg.detection_radius, box=self.box, goal=self.goal,
                          goal_tolerance=cfg.goal_tolerance, obstacles=self.obstacles)
