"""The in-process harness several tests share (`robot_agent.inprocess.play`)."""

from robot_agent.inprocess import play

__all__ = ["play"]
