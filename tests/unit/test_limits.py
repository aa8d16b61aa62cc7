"""The resource limits of every Zenoh session (issue #18, `transport.limits`): the sessions we
open, the configs `sqkf security config` writes and the files in `deploy/` all carry them, so
an oversized message is refused by Zenoh's receive side where it can be (docs/architecture.md §5: the
env is the site's rendezvous, open to every client)."""

from __future__ import annotations

import json

import pytest
import zenoh

from transport.limits import ZENOH_LIMITS
from transport.security import client_tls_config, env_tls_config
from transport.zenoh_session import make_config
from repo_paths import DEPLOY

EXPECTED = {  # written out here, not read from the code: 1 MiB of message plus 64 KiB of headers, and so on
    "transport/link/rx/max_message_size": 1_114_112,
    "transport/unicast/max_sessions": 256,
    "transport/unicast/accept_pending": 32,
    "transport/unicast/accept_timeout": 5000,
    "transport/link/tx/queue/congestion_control/block/wait_before_close": 5_000_000,
}


def _limits(cfg: zenoh.Config) -> dict[str, object]:
    return {path: json.loads(cfg.get_json(path)) for path in EXPECTED}


def test_the_limits_are_the_documented_values():
    """The limits are those the README documents."""
    assert ZENOH_LIMITS == EXPECTED


@pytest.mark.parametrize("mode", ["client", "peer", "router"])
def test_every_session_we_open_carries_the_limits(mode):
    """`make_config` (every process's own session) sets each limit, whatever the mode."""
    assert _limits(make_config(mode)) == EXPECTED


@pytest.mark.parametrize("path", sorted(DEPLOY.glob("*.json5")), ids=lambda p: p.name)
def test_every_deploy_config_carries_the_limits(path):
    """The hand-written configs of `deploy/` (a LAN's env, robots and router) set each limit."""
    assert _limits(make_config(config_file=str(path))) == EXPECTED


def test_the_generated_secured_configs_carry_the_limits(tmp_path):
    """`sqkf security config`'s env and client configs set each limit beside their TLS and rules."""
    for cfg in (env_tls_config(tmp_path, 3), client_tls_config(tmp_path, "robot-0")):
        loaded = zenoh.Config.from_json5(json.dumps(cfg))
        assert _limits(loaded) == EXPECTED
