"""Faults are never silent (issue #28 item 5; thesis §1.2: the channel between agents is not
to be trusted). A step message that fails to decode, or that carries another schema
version, is logged at WARNING by the process that received it, with its key and the
reason; the round goes on."""

from __future__ import annotations

import msgpack
import pytest

from protocol.models import ActionList
from waiting import wait_until


def _envelope(schema: str, version: int, data: object) -> bytes:
    return msgpack.packb({"schema": schema, "v": version, "data": data})


@pytest.mark.long
def test_malformed_step_messages_are_logged_with_their_key_and_the_round_goes_on(local_system):
    """Mid-round, a StepEvent of schema version 99, 50 events that are not msgpack, 50 action
    lists with a field of the wrong type and 50 step reports that are no message reach the
    robots and the env: each receiver says so at WARNING, naming the key and what was wrong,
    and the robots still finish their round."""
    with local_system(3, learner="independent", rounds=1, seed=5, max_steps=3000, logs=True) as system:
        keys, bus = system.keys, system.transport
        assert wait_until(lambda: len(system.events("StepEvent")) > 20, 60)
        bus.publish(keys.env_events, _envelope("StepEvent", 99, {}))
        assert wait_until(lambda: "StepEvent version 99 is not the supported version"
                          in system.robot_output(1).read_text(), 20)
        robot, env = system.robot_output(1), system.env_output()
        garbage = {(keys.env_events, b"\xc1 not msgpack"): (robot, "payload is not msgpack"),
                   (keys.action_list(1), _envelope("ActionList", ActionList.schema_version, {"step": "three"})):
                       (robot, "invalid ActionList: "),
                   (keys.step_report(0), b"\x00"): (env, "payload is not a message envelope")}

        def flood_until_said() -> bool:  # one line per key a second: a flood is summarised, not repeated
            for (key, payload), (log, _) in garbage.items():
                for _ in range(50):
                    bus.publish(key, payload)
            return all(f"a message on {key} did not decode: {why}" in log.read_text()
                       for (key, _), (log, why) in garbage.items())
        assert wait_until(flood_until_said, 20)
        assert "WARNING" in robot.read_text()
        assert system.wait_robots(240) == [0, 0, 0]
