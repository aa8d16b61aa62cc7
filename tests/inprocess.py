"""The in-process harness several tests share (`sqkf.inprocess.play`)."""

from sqkf.inprocess import play

__all__ = ["play"]
