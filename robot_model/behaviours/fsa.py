"""A finite state automaton (Q, δ, q₀, F) declared as data (thesis §2.6.5): states named by
their place in the behaviour hierarchy ("assume_formation/find_object/…"), transitions
δ(q, a) = q′ with an optional output (what the robot reports when it takes one), an
initial state and final states. It checks itself at construction and prints itself."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Iterable

__all__ = ["Transition", "Fsa", "FsaRun"]


@dataclass(frozen=True)
class Transition:
    source: str
    input: str
    target: str
    output: str = ""  # e.g. "report_collision": what the robot tells its learning/planning unit


@dataclass(frozen=True)
class Fsa:
    name: str
    states: tuple[str, ...]
    initial: str
    finals: tuple[str, ...]
    transitions: tuple[Transition, ...]
    _delta: dict[tuple[str, str], Transition] = field(default_factory=dict, repr=False, compare=False)

    def __post_init__(self) -> None:
        known = set(self.states)
        if len(known) != len(self.states):
            raise ValueError(f"{self.name}: a state is declared twice")
        if self.initial not in known:
            raise ValueError(f"{self.name}: initial state {self.initial!r} is not a state")
        for f in self.finals:
            if f not in known:
                raise ValueError(f"{self.name}: final state {f!r} is not a state")
        for t in self.transitions:
            for end in (t.source, t.target):
                if end not in known:
                    raise ValueError(f"{self.name}: transition {t.source} --{t.input}--> {t.target} names unknown "
                                     f"state {end!r}")
            if t.source in self.finals:
                raise ValueError(f"{self.name}: final state {t.source!r} has an outgoing transition")
            if (t.source, t.input) in self._delta:
                raise ValueError(f"{self.name}: two transitions from {t.source!r} on {t.input!r} (δ must be a function)")
            self._delta[(t.source, t.input)] = t

    def delta(self, state: str, symbol: str) -> Transition | None:
        """δ(q, a), or None where δ is undefined (the input does not concern that state)."""
        return self._delta.get((state, symbol))

    @property
    def inputs(self) -> tuple[str, ...]:
        return tuple(dict.fromkeys(t.input for t in self.transitions))

    def path(self, state: str) -> tuple[str, ...]:
        """The behaviours active in ``state``, outermost first (Fig 2.9's hierarchy)."""
        parts = state.split("/")
        return tuple("/".join(parts[: i + 1]) for i in range(len(parts)))

    def describe(self) -> str:
        """The automaton as text: states (indented by hierarchy) and δ as a table."""
        lines = [f"FSA {self.name}: q0 = {self.initial}, F = {{{', '.join(self.finals)}}}", "states:"]
        for s in self.states:
            depth = s.count("/")
            tag = " (initial)" if s == self.initial else " (final)" if s in self.finals else ""
            lines.append(f"  {'  ' * depth}{s.rsplit('/', 1)[-1]}{tag}")
        lines.append("transitions:")
        for t in self.transitions:
            out = f"  / {t.output}" if t.output else ""
            lines.append(f"  {t.source} --{t.input}--> {t.target}{out}")
        return "\n".join(lines)

    def to_dot(self) -> str:
        """Graphviz source, for a picture of the automaton."""
        body = [f'  "{t.source}" -> "{t.target}" [label="{t.input}{" / " + t.output if t.output else ""}"];'
                for t in self.transitions]
        finals = " ".join(f'"{f}"' for f in self.finals)
        return "\n".join([f'digraph "{self.name}" {{', "  rankdir=LR;", f"  node [shape=doublecircle]; {finals};",
                          "  node [shape=box];", f'  start [shape=point]; start -> "{self.initial}";', *body, "}"])


class FsaRun:
    """One execution of an `Fsa`: the current state and what was visited and reported."""

    def __init__(self, fsa: Fsa) -> None:
        self.fsa = fsa
        self.state = fsa.initial
        self.visited: list[str] = [fsa.initial]
        self.outputs: list[str] = []

    @property
    def done(self) -> bool:
        return self.state in self.fsa.finals

    def feed(self, symbol: str) -> str:
        """Apply δ; an input with no transition from the current state leaves it unchanged."""
        if symbol not in self.fsa.inputs:
            raise ValueError(f"{self.fsa.name}: unknown input {symbol!r} (inputs: {', '.join(self.fsa.inputs)})")
        t = self.fsa.delta(self.state, symbol)
        if t is not None:
            self.state = t.target
            self.visited.append(t.target)
            if t.output:
                self.outputs.append(t.output)
        return self.state

    def feed_all(self, symbols: Iterable[str]) -> str:
        for s in symbols:
            self.feed(s)
        return self.state
