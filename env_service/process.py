"""``sqkf env``: the env service as its own process. Its session is the rendezvous
(router mode, listening); robots, vision and monitor connect to it (docs/architecture.md §5)."""

from __future__ import annotations

from pathlib import Path

from env_service.runtime import EnvRuntime
from env_service.service import RejoinAt
from protocol.keys import ENV, Keys
from transport.executor import Executor
from transport.faults import FaultyTransport, LinkOptions
from transport.signals import stop_on_signals
from transport.zenoh_session import ZenohTransport
from world.backends import make_world
from world.config import WorldConfig

__all__ = ["run_env"]


def run_env(world: WorldConfig, seed: int, keys: Keys, listen: list[str], connect: list[str],
            mode: str = "router", trace: bool = True, event_log: Path | None = None,
            zenoh_config: str | None = None, observed: bool = False, link: LinkOptions = LinkOptions(),
            pace: float | None = None, rejoin_at: RejoinAt = "round") -> int:
    """Serve until SIGTERM/SIGINT. Prints ``READY <locator>`` once serving (for launchers)."""
    executor = Executor("env", where_it_lands=True)
    stop_on_signals(executor.stop)
    bus = ZenohTransport.open(mode, listen=listen, connect=connect, admin=True, config_file=zenoh_config)
    transport = link.wrap(bus)
    try:
        _refuse_a_second_env(bus, keys)
        runtime = EnvRuntime(transport, keys, make_world(world), seed=seed, trace=trace, event_log=event_log,
                             observed=observed, rpc_timeout=link.rpc_timeout, executor=executor, pace=pace,
                             rejoin_at=rejoin_at)
        locators = bus.router_locators()
        print("READY " + (" ".join(locators) or "-"), flush=True)
        runtime.spin()  # this thread is the env's one flow of control until a signal
        if runtime.camera is not None:
            print(f"observed mode: {runtime.camera.received} estimates, {runtime.camera.misses} steps without one",
                  flush=True)
        runtime.close()
        if isinstance(transport, FaultyTransport):
            print(f"env: faults injected: {transport.counts.summary()}", flush=True)
    finally:
        transport.close()
    return 0


def _refuse_a_second_env(bus: ZenohTransport, keys: Keys) -> None:
    """One env per world: two would each run the barrier, and robots would get the other's
    ``wrong_phase`` errors. The first env's liveliness token names the world; the session it
    was seen through (in the default set-up, the first env itself) names where it is."""
    if not bus.token_holders(keys.alive(ENV)):
        return
    info = bus.session.info
    through = [f"{zid} ({', '.join(bus.router_locators(str(zid))) or 'locators unknown'})"
               for zid in [*info.routers_zid(), *info.peers_zid()]]
    raise ValueError(f"world {keys.world!r} already has an env: its token {keys.alive(ENV)} is live, seen through "
                     f"{'; '.join(through) or 'this session'}. Stop that env first, or give this one another --world")
