"""Composite behaviours ρ = C(G·B(S)) (eq 2.9): a coordination operator over component
behaviours (primitive or composite). The competitive operator (Fig 2.7) lets only the
winner through: here subsumption, the first active component in priority order. The
cooperative operator (Fig 2.8) fuses them: the vector sum of the gain-scaled responses."""

from __future__ import annotations

from typing import Mapping, Protocol, Sequence

from robot_model.behaviours.core import ZERO, Response, Stimulus

__all__ = ["Responder", "Competitive", "Cooperative"]


class Responder(Protocol):
    name: str

    def respond(self, stimuli: Mapping[str, Stimulus]) -> Response | None: ...


class _Composite:
    def __init__(self, name: str, components: Sequence[Responder], gains: Sequence[float] | None = None) -> None:
        if not components:
            raise ValueError(f"{name}: a composite behaviour needs at least one component")
        gains = [1.0] * len(components) if gains is None else list(gains)
        if len(gains) != len(components) or any(g < 0 for g in gains):
            raise ValueError(f"{name}: one gain >= 0 per component (the diagonal of G in eq 2.9)")
        self.name, self.components, self.gains = name, list(components), gains
        self.winner: str | None = None


class Competitive(_Composite):
    """Subsumption: components in priority order; the first that responds wins."""

    def respond(self, stimuli: Mapping[str, Stimulus]) -> Response | None:
        for comp, g in zip(self.components, self.gains):
            r = comp.respond(stimuli)
            if r is not None:
                self.winner = comp.name
                return r.scaled(g)
        self.winner = None
        return None


class Cooperative(_Composite):
    """Vector sum of every responding component's gain-scaled response."""

    def respond(self, stimuli: Mapping[str, Stimulus]) -> Response | None:
        total, any_active = ZERO, False
        for comp, g in zip(self.components, self.gains):
            r = comp.respond(stimuli)
            if r is not None:
                total, any_active = total + r.scaled(g), True
        return total if any_active else None
