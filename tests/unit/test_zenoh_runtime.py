"""Zenoh's runtimes by the role of a process (docs/architecture.md §6): a robot, a client that
serves nobody, runs them all on one worker; the env (a router, or a server as a hub's client)
keeps a transmit thread of its own, without which a flood of queries froze it (issue #18).
Each case is a fresh interpreter, since the choice is the process's once made."""

from __future__ import annotations

import os
import subprocess
import sys

from transport.zenoh_session import CLIENT_RUNTIME, RUNTIME
from repo_paths import REPO


def _chosen(call: str, env: dict[str, str]) -> str:
    """ZENOH_RUNTIME in a fresh process after ``call`` (a make_config), given ``env``."""
    code = f"import os; from transport.zenoh_session import make_config; {call}; print(os.environ['ZENOH_RUNTIME'])"
    out = subprocess.run([sys.executable, "-c", code], env=env, cwd=REPO, capture_output=True, text=True, check=True)
    return out.stdout.strip()


def _clean() -> dict[str, str]:
    return {k: v for k, v in os.environ.items() if k not in ("ZENOH_RUNTIME", "SQKF_ZENOH_RUNTIME")}


def test_a_robots_client_session_runs_zenoh_on_one_worker():
    """What a robot's step receives and sends never crosses a thread (§6)."""
    assert _chosen("make_config('client', connect=['tcp/127.0.0.1:1'])", _clean()) == CLIENT_RUNTIME


def test_the_env_keeps_the_routers_layout_even_as_a_hubs_client():
    """`sqkf env --mode client --connect HUB` serves the team's calls: it is no robot."""
    assert _chosen("make_config('client', connect=['tcp/127.0.0.1:1'], admin=True)", _clean()) == RUNTIME
    assert _chosen("make_config('router', listen=['tcp/127.0.0.1:0'])", _clean()) == RUNTIME


def test_a_runtime_the_user_set_is_kept():
    """zenoh-runtime's own knob stays the user's."""
    mine = "(app: (worker_threads: 3))"
    assert _chosen("make_config('client', connect=['tcp/127.0.0.1:1'])", {**_clean(), "ZENOH_RUNTIME": mine}) == mine


def test_a_runtime_a_parent_chose_for_itself_is_chosen_again():
    """A test or `sqkf run`, a client, starts the env: the env must not inherit the client's one worker."""
    inherited = {**_clean(), "ZENOH_RUNTIME": CLIENT_RUNTIME, "SQKF_ZENOH_RUNTIME": CLIENT_RUNTIME}
    assert _chosen("make_config('router', listen=['tcp/127.0.0.1:0'])", inherited) == RUNTIME
