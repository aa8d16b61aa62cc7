"""Start the env and N robots as separate OS processes on loopback and tear them down:
the "run everything locally in one harness" of the design card, for `sqkf run`, the
tests (`tests/conftest.py`'s fixture) and user code.

Processes are all started before this process opens any Zenoh session (never fork
after a session exists); the env writes its step and round events to a JSONL file so
nothing is missed while the harness connects.
"""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from types import TracebackType
from typing import Any, Callable, Sequence

from protocol.keys import ENV, Keys
from transport.rpc import EnvClient
from transport.signals import held

__all__ = ["LocalSystem"]


class LocalSystem:
    """``with LocalSystem(n_robots=3, rounds=2) as system: ...`` — env + robots as processes."""

    def __init__(self, n_robots: int = 3, *, learner: str = "sqkf", rounds: int = 1, seed: int = 0,
                 world: str | None = None, max_steps: int | None = None, tables: Path | None = None,
                 world_config: Path | None = None, startup_timeout: float = 60.0, connect_session: bool = True,
                 robot_args: Sequence[str] = (), standalone_router: bool = False, start_robots: bool = True,
                 observers: Sequence[Sequence[str]] = (), env_args: Sequence[str] = (),
                 robot_extra: dict[int, Sequence[str]] | None = None, listen: str = "tcp/127.0.0.1:0",
                 session_config: Path | None = None, quiet: bool = False, log_level: str = "WARNING",
                 logs: bool = False, own_session: bool = False, pace: float | None = None,
                 place: Callable[[str], Sequence[str]] | None = None) -> None:
        self.n_robots, self.learner, self.rounds, self.seed = n_robots, learner, rounds, seed
        self.keys = Keys(world or f"local{int(time.time() * 1000) % 10**9}")
        self.max_steps, self.tables, self.world_config = max_steps, tables, world_config
        self.startup_timeout, self.connect_session = startup_timeout, connect_session
        self.robot_args = list(robot_args)
        self.standalone_router = standalone_router
        self.start_robots = start_robots  # False: only the env (a test or user code plays the robots)
        # sqkf sub-commands (monitor, record) started once the env serves and before the robots,
        # each given --world and --connect; started when they say they are subscribed
        self.observers = [list(o) for o in observers]
        self.observer_procs: list[subprocess.Popen[str]] = []
        self.env_args = list(env_args)
        self.robot_extra = {i: list(a) for i, a in (robot_extra or {}).items()}  # per-robot arguments
        self.router_proc: subprocess.Popen[str] | None = None
        self.listen = listen  # tls/127.0.0.1:0 with a TLS env config in env_args
        self.session_config = session_config  # the harness's own Zenoh config (e.g. a monitor's certificate)
        self.quiet = quiet  # robots' summaries to /dev/null (benchmarks with many robots)
        self.log_level = log_level  # the env's and robots' --log-level (a harness shows only faults)
        self.logs = logs  # each process's log to a file of its own (robot_output, env_output)
        # the processes in a session of their own: a terminal's Ctrl-C reaches only the caller, which
        # then stops them (`sqkf run`: one line, not one per process)
        self.own_session = own_session
        # the env's --pace: at most this many steps a second (a test that only needs a team at play
        # spends a fraction of the CPU a team at full speed takes)
        self.pace = pace
        # where each process runs: a command prefix for "env", "robot <id>" or "observer" (e.g. the
        # `ip netns exec HOST` of a LAN of network namespaces); nothing: on this host
        self.place = place or (lambda who: ())
        self._starts: dict[int, int] = {}  # how many processes each robot id has had
        self._tail = 0  # how far `new_events` has read the event log
        self._dir = tempfile.TemporaryDirectory(prefix="sqkf-run-")
        self.event_log = Path(self._dir.name) / "events.jsonl"
        self.env_proc: subprocess.Popen[str] | None = None
        self.robot_procs: list[subprocess.Popen[str]] = []
        self._spawned: list[subprocess.Popen[str]] = []  # every process started, in order
        self.endpoint = ""
        self.transport: Any = None

    def _popen(self, args: list[str], **kwargs: Any) -> subprocess.Popen[str]:
        """Start a process and record it, with a stop held off until it is recorded: whatever
        comes, `__exit__` ends every process started."""
        with held():
            proc = subprocess.Popen(args, start_new_session=self.own_session, **kwargs)
            self._spawned.append(proc)
        return proc

    def _cli(self, *args: str, who: str = "observer") -> list[str]:
        return [*self.place(who), sys.executable, "-m", "sqkf", *args]

    def _world_args(self, env: bool = True) -> list[str]:
        """What the env and robots are told of the world (the step cap only the env: it ends rounds)."""
        out = ["--world", self.keys.world, "--seed", str(self.seed), "--robots", str(self.n_robots),
               "--log-level", self.log_level]
        if self.max_steps and env:
            out += ["--max-steps", str(self.max_steps)]
        if self.world_config:
            out += ["--world-config", str(self.world_config)]
        return out

    @staticmethod
    def _ready_endpoint(proc: subprocess.Popen[str], what: str, need_locator: bool = True) -> str:
        """Wait for the process's ``READY <locators>`` line; its TCP locator."""
        line = proc.stdout.readline() if proc.stdout else ""
        if not line.startswith("READY"):
            raise RuntimeError(f"{what} did not start (said {line!r}, exit {proc.poll()})")
        locators = [loc for loc in line.split()[1:] if loc.startswith(("tcp/", "tls/"))]
        if need_locator and not locators:
            raise RuntimeError(f"{what} reported no TCP locator ({line.strip()!r})")
        return locators[0] if locators else ""

    def __enter__(self) -> "LocalSystem":
        try:
            if self.standalone_router:  # the router set-up: a hub, the env as one of its clients
                self.router_proc = self._popen(self._cli("router", "--listen", "tcp/127.0.0.1:0", who="env"),
                                                    stdout=subprocess.PIPE, text=True)
                self.endpoint = self._ready_endpoint(self.router_proc, "router")
                env_net = ["--mode", "client", "--connect", self.endpoint]
            else:
                env_net = ["--listen", self.listen]
            self._start_env(env_net)
            for i, args in enumerate(self.observers):
                out = self.observer_output(i)
                with open(out, "w") as f:
                    self.observer_procs.append(self._popen(
                        self._cli(*args, "--world", self.keys.world, "--connect", self.endpoint),
                        stdout=f, stderr=subprocess.STDOUT, text=True))
                self._await_line(self.observer_procs[-1], out, ("RECORDING", "MONITORING", "VISION", "BRIDGING"))
            if self.start_robots:
                self.start_robot_processes()
            if self.connect_session:
                from transport.zenoh_session import ZenohTransport

                self.transport = ZenohTransport.open("client", connect=[self.endpoint],
                                                     config_file=str(self.session_config) if self.session_config
                                                     else None)
                watch = self.transport.watch(self.keys.alive_all)
                want = {self.keys.alive(ENV),
                        *(self.keys.alive("robot", i) for i in range(self.n_robots if self.start_robots else 0))}
                ok = watch.wait_for(lambda alive: want <= alive or self._any_failed(), self.startup_timeout)
                watch.close()
                if not ok or self._any_failed():
                    raise RuntimeError(f"system did not come up within {self.startup_timeout:.0f} s")
        except BaseException:
            self.__exit__(None, None, None)
            raise
        return self

    def _start_env(self, env_net: list[str], extra: Sequence[str] = ()) -> None:
        paced = ["--pace", str(self.pace)] if self.pace else []
        args = self._cli("env", *env_net, "--events", str(self.event_log), *self._world_args(), *paced, *self.env_args,
                         *extra, who="env")
        if self.logs:
            with open(self.env_output(), "a") as err:
                self.env_proc = self._popen(args, stdout=subprocess.PIPE, stderr=err, text=True)
        else:
            self.env_proc = self._popen(args, stdout=subprocess.PIPE, text=True)
        if self.standalone_router:
            self._ready_endpoint(self.env_proc, "env", need_locator=False)
        else:
            self.endpoint = self._ready_endpoint(self.env_proc, "env")

    def _start_robot(self, i: int, rounds: int) -> subprocess.Popen[str]:
        args = ["robot", "--id", str(i), "--learner", self.learner, "--rounds", str(rounds),
                "--connect", self.endpoint, *self._world_args(env=False), *self.robot_args, *self.robot_extra.get(i, [])]
        if self.tables:
            args += ["--tables", str(self.tables)]
        self._starts[i] = self._starts.get(i, 0) + 1
        cli = self._cli(*args, who=f"robot {i}")
        if not self.logs:
            return self._popen(cli, text=True, stdout=subprocess.DEVNULL if self.quiet else None)
        with open(self.robot_output(i), "w") as out:
            return self._popen(cli, text=True, stdout=out, stderr=subprocess.STDOUT)

    def robot_output(self, i: int, start: int | None = None) -> Path:
        """What robot ``i``'s process printed (``logs=True``): its latest process, or its
        ``start``-th (1 for the first)."""
        return Path(self._dir.name) / f"robot-{i}.{start or self._starts.get(i, 1)}.out"

    def start_robot_processes(self, count: int | None = None) -> None:
        """Start the next ``count`` robots by id, every one left by default (done on entry unless
        ``start_robots=False``: e.g. to start several worlds together, or to hold a team unassembled)."""
        left = self.n_robots - len(self.robot_procs)
        if left == 0:
            raise RuntimeError("the robots are already started")
        if count is not None and not 0 < count <= left:
            raise ValueError(f"start_robot_processes: count must be 1..{left} (robots not yet started), got {count}")
        first = len(self.robot_procs)
        self.robot_procs += [self._start_robot(i, self.rounds) for i in range(first, first + (count or left))]

    def start_next_team(self, rounds: int | None = None) -> None:
        """Start a new team of processes with the same ids, once the last team's have all ended:
        a long-running env serves team after team."""
        running = [p.pid for p in self.robot_procs if p.poll() is None]
        if running:
            raise RuntimeError(f"the last team is still running (pids {running})")
        self.robot_procs = [self._start_robot(i, self.rounds if rounds is None else rounds)
                            for i in range(self.n_robots)]

    def restart_robot(self, i: int, rounds: int | None = None) -> subprocess.Popen[str]:
        """Start robot ``i`` again (after it died): it registers again and rejoins the team."""
        old = self.robot_procs[i]
        if old.poll() is None:
            raise RuntimeError(f"robot {i} is still running (pid {old.pid})")
        self.robot_procs[i] = self._start_robot(i, self.rounds if rounds is None else rounds)
        return self.robot_procs[i]

    def restart_env(self, extra: Sequence[str] = ()) -> None:
        """Start the env again on the same endpoint (after it died), with ``extra`` arguments
        (e.g. another ``--robots``); the robots find it and register again."""
        if self.standalone_router:
            raise RuntimeError("restart_env: the router set-up keeps its endpoint on the router; restart the env "
                               "there by hand")
        if self.env_proc is not None and self.env_proc.poll() is None:
            raise RuntimeError(f"the env is still running (pid {self.env_proc.pid})")
        if self.env_proc is not None and self.env_proc.stdout:
            self.env_proc.stdout.close()
        self._start_env(["--listen", self.endpoint], extra)

    def env_output(self) -> Path:
        """What the env's processes logged (``logs=True``; its stdout carries only READY)."""
        return Path(self._dir.name) / "env.log"

    def observer_output(self, i: int) -> Path:
        """What observer ``i`` printed (its stdout and stderr)."""
        return Path(self._dir.name) / f"observer-{i}.out"

    def _await_line(self, proc: subprocess.Popen[str], out: Path, prefixes: tuple[str, ...]) -> None:
        deadline = time.monotonic() + self.startup_timeout
        while not any(line.startswith(prefixes) for line in out.read_text().splitlines()):
            if proc.poll() is not None or time.monotonic() > deadline:
                raise RuntimeError(f"observer {proc.args} did not start: {out.read_text()[-500:]!r}")
            time.sleep(0.02)

    def stop_observers(self, timeout: float = 20.0) -> list[int]:
        """SIGINT every observer (a recorder then finishes its file) and wait; their exit codes."""
        for p in self.observer_procs:
            if p.poll() is None:
                p.send_signal(signal.SIGINT)
        return [p.wait(timeout) for p in self.observer_procs]

    def _any_failed(self) -> bool:
        return any(p.poll() not in (None, 0) for p in [self.router_proc, self.env_proc, *self.robot_procs]
                   if p is not None)

    def env_client(self, timeout: float = 2.0) -> EnvClient:
        if self.transport is None:
            raise RuntimeError("no session: LocalSystem(connect_session=True) gives typed clients")
        return EnvClient(self.transport, self.keys.env_rpc, timeout=timeout)

    def wait_robots(self, timeout: float, progress: Callable[[], None] | None = None,
                    every: float = 0.5) -> list[int]:
        """Wait for every robot process to finish its rounds (calling ``progress`` every
        ``every`` s meanwhile); returns their exit codes."""
        deadline = time.monotonic() + timeout
        codes = []
        for p in self.robot_procs:
            while True:
                try:
                    codes.append(p.wait(max(0.01, min(every, deadline - time.monotonic()))))
                    break
                except subprocess.TimeoutExpired:
                    if time.monotonic() >= deadline:
                        raise
                    if progress is not None:
                        progress()
        return codes

    def new_events(self) -> list[dict[str, Any]]:
        """The env's event log rows written since the last call (whole lines only)."""
        if not self.event_log.exists():
            return []
        with open(self.event_log, "rb") as f:
            f.seek(self._tail)
            data = f.read()
        end = data.rfind(b"\n") + 1
        self._tail += end
        return [json.loads(line) for line in data[:end].splitlines() if line.strip()]

    def events(self, schema: str | None = None) -> list[dict[str, Any]]:
        """The env's events so far (``schema`` 'StepEvent' / 'RoundEvent' to filter)."""
        return [r["data"] for r in self.event_rows(schema)]

    def event_rows(self, schema: str | None = None) -> list[dict[str, Any]]:
        """The env's event log rows so far: ``{"t": wall-clock s, "schema": name, "data": fields}``."""
        if not self.event_log.exists():
            return []
        text = self.event_log.read_text()
        text = text[:text.rfind("\n") + 1]  # a line the env is still writing is not a row yet
        rows = [json.loads(line) for line in text.splitlines() if line.strip()]
        return [r for r in rows if schema is None or r["schema"] == schema]

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        again: KeyboardInterrupt | None = None
        while True:  # a second stop (Ctrl-C again, or an interrupt sent again) cannot cut the ending short
            try:
                self._end_processes()
                break
            except KeyboardInterrupt as stop:
                again = stop
        if again is not None:
            raise again

    def _end_processes(self) -> None:
        if self.transport is not None:
            self.transport.close()
            self.transport = None
        try:
            self.stop_observers()
        except subprocess.TimeoutExpired:
            pass
        procs = self._spawned
        for p in procs:
            if p.poll() is None:
                p.terminate()
        for p in procs:
            try:
                p.wait(10)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait(5)
            if p.stdout:
                p.stdout.close()
        self._dir.cleanup()
