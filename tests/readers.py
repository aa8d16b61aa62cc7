"""Readers the unit and the process tests share: what a rich renderable prints, and the Foxglove
scene's protobuf class from the schema a recording carries."""

from __future__ import annotations

from typing import Any

from rich.console import Console


def rendered_text(renderable: Any, width: int = 140, height: int | None = None) -> str:
    """What ``renderable`` prints at ``width`` columns (and ``height`` rows), as plain text."""
    with open("/dev/null", "w") as sink:
        console = Console(record=True, width=width, height=height, file=sink)
        console.print(renderable)
    return console.export_text()


def scene_class(schema_data: bytes) -> Any:
    """``foxglove.SceneUpdate`` built from a channel's serialized FileDescriptorSet."""
    from google.protobuf import descriptor_pb2, descriptor_pool, message_factory

    fds = descriptor_pb2.FileDescriptorSet.FromString(schema_data)
    pool = descriptor_pool.DescriptorPool()
    for fd in fds.file:
        pool.Add(fd)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName("foxglove.SceneUpdate"))
