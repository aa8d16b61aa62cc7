"""The monitor's screen: rich renderables drawn from a `WorldView`. Pure functions of the
view, so a test can render them into a recording console and read the text."""

from __future__ import annotations

import math

from rich.box import HEAVY_HEAD, SIMPLE_HEAD
from rich.console import Group, RenderableType
from rich.panel import Panel
from rich.table import Table
from rich.text import Text

from protocol.actions import ACTIONS, box_to_world
from observer.traffic import TrafficRow
from observer.world_view import CallStats, RobotView, WorldView

__all__ = ["screen", "sparkline", "scaled_sparkline", "world_map", "legend"]

_BLOCKS = "▁▂▃▄▅▆▇█"
_STATUS_WIDTH = 60


def sparkline(values: list[float], width: int = 40) -> str:
    """The last ``width`` values as block characters scaled between their min and max."""
    vals = [v for v in values[-width:] if math.isfinite(v)]
    if not vals:
        return ""
    lo, hi = min(vals), max(vals)
    if hi - lo < 1e-12:
        return _BLOCKS[len(_BLOCKS) // 2] * len(vals)
    return "".join(_BLOCKS[min(len(_BLOCKS) - 1, int((v - lo) / (hi - lo) * len(_BLOCKS)))] for v in vals)


def scaled_sparkline(values: list[float], width: int) -> str:
    """A sparkline between the two ends of its scale: ``-0.12 ▁▃▅█ 0.98`` (its min and max)."""
    vals = [v for v in values if math.isfinite(v)]
    if not vals:
        return "–"
    lo, hi = f"{min(vals[-width:]):.2f}", f"{max(vals[-width:]):.2f}"
    room = max(4, width - len(lo) - len(hi) - 2)
    return f"{lo} {sparkline(vals[-room:], room)} {hi}"


LEGENDS = ("o obstacle  G goal  # box  0-9 robot", "o obst. G goal # box 0-9 robot", "o obst G goal # box 0-9")


def legend(width: int) -> str:
    """The map's key, as long as the width allows."""
    return next((text for text in LEGENDS if len(text) <= width), LEGENDS[-1][:width])


def world_map(view: WorldView, cols: int = 64, rows: int = 20) -> list[str]:
    """A top-down character map: ``o`` obstacle, ``G`` goal, ``#`` box, ``0``–``9`` robots, y up."""
    if view.world is None:
        return ["(waiting for the env's world snapshot)"]
    w = view.world
    grid = [[" "] * cols for _ in range(rows)]

    def cell(x: float, y: float) -> tuple[int, int] | None:
        c, r = int(x / w.width * cols), rows - 1 - int(y / w.height * rows)
        return (r, c) if 0 <= c < cols and 0 <= r < rows else None

    def put(x: float, y: float, ch: str) -> None:
        rc = cell(x, y)
        if rc is not None:
            grid[rc[0]][rc[1]] = ch

    cw, ch = w.width / cols, w.height / rows
    for o in w.obstacles:  # discs, filled at cell resolution (at least their centre's cell)
        reach = max(o.radius, 0.5 * cw)
        for r in range(max(0, int((w.height - o.y - reach) / ch)), min(rows, int((w.height - o.y + reach) / ch) + 1)):
            for c in range(max(0, int((o.x - reach) / cw)), min(cols, int((o.x + reach) / cw) + 1)):
                if math.hypot((c + 0.5) * cw - o.x, (rows - r - 0.5) * ch - o.y) <= reach:
                    grid[r][c] = "o"
    box = view.box
    if box is not None:
        hl, hw = w.box_length / 2, w.box_width / 2
        steps = 12
        for i in range(steps + 1):
            for j in range(steps + 1):
                put(*box_to_world(box, (-hl + 2 * hl * i / steps, -hw + 2 * hw * j / steps)), "#")
    goal = view.goal
    if goal is not None:
        put(goal[0], goal[1], "G")
    if box is not None:
        for rid, rv in sorted(view.robots.items()):
            st = rv.state
            if st is not None and 0 <= st.last_action < len(ACTIONS):
                put(*box_to_world(box, ACTIONS[st.last_action].contact), str(rid % 10))
    border = "+" + "-" * cols + "+"
    return [border, *("|" + "".join(row) + "|" for row in grid), border]


def _fmt(v: float | None, spec: str = ".1f", none: str = "–") -> str:
    return none if v is None or (isinstance(v, float) and not math.isfinite(v)) else format(v, spec)


def _status(view: WorldView, width: int) -> tuple[RenderableType, int]:
    """The world panel and its height in lines."""
    s, w = view.last_step, view.world
    box, goal = view.box, view.goal
    t = Table.grid(padding=(0, 1))
    t.add_column(style="bold", no_wrap=True, min_width=12)
    t.add_column(no_wrap=True, overflow="ellipsis")
    if w is not None and (s is None or w.round > s.round):  # a new round, no step yet
        round_index, step = w.round, None
    else:
        round_index, step = (s.round, s.step) if s is not None else (None, None)
    dist = view.distance_to_goal
    rate = view.steps_rate
    t.add_row("env", _env(view))
    t.add_row("round / step", f"{_fmt(round_index, 'd')} / {_fmt(step, 'd')}"
                              + ("" if rate is None else f", {rate:.0f} steps/s"))
    t.add_row("box x, y, θ°", "–" if box is None else f"{box[0]:.1f}, {box[1]:.1f}, {math.degrees(box[2]):.1f}")
    t.add_row("goal", "–" if goal is None else f"{goal[0]:.1f}, {goal[1]:.1f} ({_fmt(dist)} away)")
    t.add_row("reward", f"last {_fmt(s.reward if s else None, '.3f')}, avg {_fmt(view.average_reward, '.3f')}")
    t.add_row("", Text(scaled_sparkline(list(view.rewards), width - 18), style="cyan"))
    if view.rounds:
        r = view.rounds[-1]
        t.add_row("last round", f"{r.round}: {'reached' if r.reached else 'missed'}, {r.steps} steps")
        t.add_row("its Σ reward", f"{r.reward_sum:.2f}")
    return Panel(t, title="world", border_style="blue", width=width), t.row_count + 2


def _env(view: WorldView) -> str:
    """Whether the env is there, and how long since it was last heard (or since it went)."""
    if view.env_alive is False:
        return f"[red]gone[/] {view.now - view.env_since:.1f} s ago"
    if view.env_heard is None:
        return "–" if view.env_alive is None else "[green]up[/], silent"
    return f"{'[green]up[/]' if view.env_alive else 'heard'}, last {view.now - view.env_heard:.1f} s ago"


def _table(title: str, compact: bool) -> Table:
    # compact: no outer border, so a row costs one line and 80 columns hold the columns
    return Table(title=title, box=SIMPLE_HEAD if compact else HEAVY_HEAD, expand=False, show_edge=not compact,
                 pad_edge=not compact)


def _overhead(compact: bool) -> int:
    return 3 if compact else 5  # title, header (and its rule); the borders when not compact


def _robots(view: WorldView, compact: bool, rows: int | None = None) -> RenderableType:
    robots = sorted(view.robots.items())
    shown = robots if rows is None else robots[:rows]
    t = _table("robots" + (f", {len(shown)} of {len(robots)}" if len(shown) < len(robots) else ""), compact)
    numeric = ("id", "force", "retries", "unanswered", "lost wakes")
    cols = ["id", "alive", "state", "last action", "pose (x, y, θ°)"]
    if not compact:
        cols += ["force", "retries", "unanswered", "lost wakes", "left / back (round.step)"]
    for col in cols:
        t.add_column(col, justify="right" if col in numeric else "left", no_wrap=True)
    for rid, rv in shown:
        st = rv.state
        alive = rv.alive if rv.alive is not None else (st.alive if st is not None else None)
        action = ACTIONS[st.last_action].name if st is not None and 0 <= st.last_action < len(ACTIONS) else "–"
        turn = view.turn(rid)
        if alive is False:
            state = "[dim]gone[/]"  # its last state is stale: it has left (or died)
        elif view.rejoining(rid):
            state = "[yellow]rejoining[/]"  # back, and in the team from the next round
        elif turn is not None:
            state = "[bold green]acting[/]" if turn == "acting" else turn
        elif st is None:
            state = "–"
        else:
            state = "sleeping" if st.sleeping else "awake"
        placed = st is not None and st.step >= 0  # before its first step a robot has no pose yet
        row = [str(rid), {True: "[green]yes[/]", False: "[red]no[/]", None: "?"}[alive], state, action,
               "–" if not placed else f"({st.pose.x:.1f}, {st.pose.y:.1f}, {math.degrees(st.pose.theta):.0f})"]
        if not compact:
            row += ["–" if st is None else f"{st.force:g}",
                    *(("–",) * 3 if st is None else (str(st.retries), str(st.timeouts), str(st.lost_wakeups))),
                    _left_and_back(rv)]
        t.add_row(*row)
    return t


def _left_and_back(rv: RobotView) -> str:
    """When the robot last left the team and came back (``×N``: how often it left)."""
    if rv.left is None:
        return "–"
    back = f"{rv.back[0]}.{rv.back[1]}" if rv.back is not None else "…"
    times = f" ×{rv.departures}" if rv.departures > 1 else ""
    return f"{rv.left[0]}.{rv.left[1]} / {back}{times}"


def _calls(calls: list[CallStats], compact: bool, rows: int | None) -> RenderableType:
    shown = calls if rows is None else calls[:rows]
    more = f", busiest {len(shown)} of {len(calls)}" if len(shown) < len(calls) else ""
    t = _table(f"RPC calls (from the services' traces{more})", compact)
    cols = ("service", "method", "calls/s", "p50 µs", "p99 µs", "total") if compact else \
        ("service", "method", "calls/s", "p50 µs", "p90 µs", "p99 µs", "errors", "total")
    for col in cols:
        t.add_column(col, justify="left" if col in ("service", "method") else "right",
                     no_wrap=True, min_width=25 if col == "method" and not compact else None)  # method names whole
    for c in shown:
        row = [c.service, c.method, f"{c.rate:.1f}", _fmt(c.p50_us, ".0f")]
        row += [_fmt(c.p99_us, ".0f")] if compact else [_fmt(c.p90_us, ".0f"), _fmt(c.p99_us, ".0f"), str(c.errors)]
        t.add_row(*row, str(c.calls))
    return t


def _calls_line(calls: list[CallStats], width: int) -> Text:
    """The busiest calls' median latencies in one line, whole items only (a short terminal)."""
    line = "RPC p50:"
    for c in calls:
        item = f" {c.method} {_fmt(c.p50_us, '.0f')} µs"
        if len(line) + len(item) > width - 1:
            break
        line += item
    return Text(line, no_wrap=True, style="dim")


def _traffic(view: WorldView, found: list[TrafficRow], compact: bool, rows: int | None) -> RenderableType:
    """``found``: the traffic rows, busiest first."""
    shown = found if rows is None else found[:rows]
    more = f", busiest {len(shown)} of {len(found)}" if len(shown) < len(found) else ""
    t = _table(f"traffic per key expression{more}", compact)
    for col in ("key", "msgs/s", "KiB/s", "last seen", "count", "errors"):
        t.add_column(col, justify="left" if col == "key" else "right", no_wrap=True)
    prefix = view.keys.root + "/"
    for r in shown:
        t.add_row(r.key.removeprefix(prefix), f"{r.rate:.1f}", f"{r.bandwidth / 1024:.2f}", f"{r.age:.1f} s ago",
                  str(r.count), f"[red]{r.errors}[/]" if r.errors else "0")
    return t


def _errors(view: WorldView) -> RenderableType:
    t = Table(title=f"undecodable messages ({view.error_count})", border_style="red")
    t.add_column("key")
    t.add_column("error")
    prefix = view.keys.root + "/"
    for e in list(view.errors)[-5:]:
        t.add_row(e.key.removeprefix(prefix), e.reason)
    return t


def screen(view: WorldView, now: float | None = None, width: int = 120, height: int | None = None) -> RenderableType:
    """The whole monitor screen for ``view`` at time ``now`` (default: the view's latest time),
    laid out for a terminal ``width`` × ``height`` (None: as tall as it needs). Narrower than
    110 columns it is compact (80 × 24 holds the world, map, robots and the busiest keys); the
    tables get what height is left, split between traffic and calls, busiest rows first."""
    now = view.now if now is None else now
    compact = width < 110
    status_width = 46 if compact else _STATUS_WIDTH
    status, status_lines = _status(view, status_width)
    map_cols = max(16, min(72, width - status_width - 7))  # the panel's border and padding, the map's own
    top = Table.grid(padding=(0, 1))
    map_rows = max(4, status_lines - 4) if compact else 14
    if compact:
        map_rows -= 1  # the legend's line
    drawn = "\n".join([*world_map(view, map_cols, map_rows), legend(map_cols + 2)])
    obstacles = f", {len(view.world.obstacles)} obstacles" if view.world is not None else ""
    top.add_row(status, Panel(Text(drawn, no_wrap=True, overflow="crop"), title=f"map (y up{obstacles})",
                              border_style="blue"))
    header = Text(f"sqkf monitor — world {view.keys.world!r} — {view.message_count} messages", style="bold",
                  no_wrap=True, overflow="ellipsis")
    calls, keys = view.calls(), sorted(view.traffic.rows(now), key=lambda r: -r.rate)  # each once a screen
    calls_rows = traffic_rows = robot_rows = None
    if height is not None:
        over = _overhead(compact)
        errors = 7 + min(5, len(view.errors)) if view.error_count else 0
        left = height - 1 - 1 - max(status_lines, map_rows + 4) - errors - over  # the cursor has the last line
        n = len(view.robots)  # a team of up to 8 is shown whole; a larger one gets half of what is left
        robot_rows = min(n, max(min(n, 8), (left - 2 * over) // 2), max(1, left - over - 1))
        left -= robot_rows
        n_calls, n_keys = len(calls), len(keys)
        if left >= 2 * over + 2 and n_calls:
            traffic_rows = max(1, min(n_keys, (left - 2 * over) // 2))
            calls_rows = max(0, left - 2 * over - traffic_rows)
        else:  # no room for a second table: the calls get one line (below), the traffic the rest
            one_line = 1 if n_calls else 0
            traffic_rows, calls_rows = max(0, left - over - one_line), 0
    parts: list[RenderableType] = [header, top, _robots(view, compact, robot_rows)]
    if traffic_rows != 0:
        parts.append(_traffic(view, keys, compact, traffic_rows))
    if calls_rows != 0:
        parts.append(_calls(calls, compact, calls_rows))
    elif calls:
        parts.append(_calls_line(calls, width))
    if view.error_count:
        parts.append(_errors(view))
    return Group(*parts)
