"""Tabular value decomposition (VDN; Sunehag et al., AAMAS 2018, in tabular form):
Q_tot(s, a) = Σ_i Q_i(s, a_i), trained on one shared error
δ = r + γ·Σ_i max Q_i(s′,·) − Σ_i Q_i(s, a_i), each Q_i += (α/n)·δ.

Training is centralised: δ needs every robot's table, so the team's learners share a
`VDNMixer` that computes δ once per step from the tables as they were before the step's
updates. Acting is decentralised: each robot selects from its own Q_i like independent
Q, so trained tables run in the distributed runtime as they are.
"""

from __future__ import annotations

from typing import Sequence


from learning.learners.independent import IndependentQ

__all__ = ["VDN", "VDNMixer"]


class VDNMixer:
    """The team's tables, and the shared δ of the step being learned from."""

    def __init__(self) -> None:
        self.members: list["VDN"] = []
        self._step_key: tuple | None = None
        self._delta = 0.0
        self._calls = 0

    def delta(self, s: int, actions: Sequence[int], reward: float, s2: int, gamma: float, terminal: bool) -> float:
        key = (s, tuple(int(a) for a in actions), float(reward), s2, bool(terminal))
        if self._calls % len(self.members) == 0 or key != self._step_key:  # the first learner of a new step
            q_sa = sum(float(m.table[s, int(actions[m.position])]) for m in self.members)
            future = 0.0 if terminal else sum(float(m.table[s2].max()) for m in self.members)
            self._delta, self._step_key, self._calls = reward + gamma * future - q_sa, key, 0
        self._calls += 1
        return self._delta


class VDN(IndependentQ):
    kind = "vdn"

    def __init__(self, *args, mixer: VDNMixer | None = None, **kwargs) -> None:  # type: ignore[no-untyped-def]
        self.mixer = mixer if mixer is not None else VDNMixer()
        super().__init__(*args, **kwargs)
        self.mixer.members.append(self)
        self.mixer.members.sort(key=lambda m: m.position)

    def learn(self, state: int, actions: Sequence[int], reward: float, next_state: int, terminal: bool) -> float:
        s, s2 = self.check_state(state), self.check_state(next_state, "next_state")
        if len(actions) != len(self.mixer.members):
            raise ValueError(f"actions: VDN trains the whole team ({len(self.mixer.members)} robots share a mixer), "
                             f"got {len(actions)} actions")
        delta = self.mixer.delta(s, actions, float(reward), s2, self.config.discount, bool(terminal))
        # each of the n tables takes α/n of δ, so Q_tot moves by α·δ as one Q-learning step would;
        # α·δ per table moves the sum n·α·δ, which diverges once n·α > 2 (the thesis's α = 0.8, 3 robots)
        self.table[s, int(actions[self.position])] += self.config.learning_rate * delta / len(self.mixer.members)
        return float(reward)
