"""The genetic algorithm of thesis Fig 3.7 over the (3n+1)-dimensional strategy space:
p individuals (the sweeping action and p − 1 random strategies in the first generation),
fitness-proportional selection λ(i) = f(i)/Σf of (1 − η)p survivors, (ηp)/2 crossover
pairs, mutation of m of the genes, until the best fitness reaches the threshold or the
generations run out. Sweeping is always copied into the next generation (§3.3.2.2)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from first_version.strategy import SWEEP, Push, Strategy

__all__ = ["GeneticAlgorithm", "Individual"]

Individual = Strategy | str


@dataclass
class GeneticAlgorithm:
    n_robots: int
    population: int = 10
    crossover: float = 0.6  # η
    mutation: float = 0.1  # m: share of genes mutated
    threshold: float = float("inf")
    max_force: float = 10.0
    beta_max: float = 60.0
    history: list[float] = field(default_factory=list)  # best fitness per generation

    def __post_init__(self) -> None:
        if self.population < 2 or not 0 <= self.crossover <= 1 or not 0 <= self.mutation <= 1:
            raise ValueError("population >= 2, crossover and mutation in [0, 1]")

    def random_strategy(self, rng: np.random.Generator) -> Strategy:
        return tuple(Push(float(rng.uniform(0, 360)), float(rng.uniform(-self.beta_max, self.beta_max)),
                          float(rng.uniform(0, self.max_force))) for _ in range(self.n_robots))

    def _genes(self, s: Strategy) -> np.ndarray:
        return np.array([v for p in s for v in (p.alpha, p.beta, p.force)])

    def _strategy(self, g: np.ndarray) -> Strategy:
        return tuple(Push(float(g[3 * i] % 360.0), float(np.clip(g[3 * i + 1], -self.beta_max, self.beta_max)),
                          float(np.clip(g[3 * i + 2], 0.0, self.max_force))) for i in range(self.n_robots))

    def _mutate(self, g: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        g = g.copy()
        scale = np.tile([30.0, 15.0, 0.2 * self.max_force], self.n_robots)
        hit = rng.random(g.size) < self.mutation
        g[hit] += rng.normal(0.0, scale[hit])
        return g

    def run(self, fit: Callable[[Individual], float], rng: np.random.Generator, generations: int = 30,
            seed_individuals: list[Individual] | None = None) -> tuple[Individual, float]:
        """Evolve; returns the best individual and its fitness. ``seed_individuals`` (e.g. the
        learner's choice) join the first generation, as §3.3.2.3 lets RL disturb the population."""
        pop: list[Individual] = [SWEEP, *(seed_individuals or [])]
        while len(pop) < self.population:
            pop.append(self.random_strategy(rng))
        pop = pop[:self.population]
        scores = [fit(i) for i in pop]
        self.history = [max(scores)]
        for _ in range(generations):
            if max(scores) >= self.threshold:
                break
            weights = np.maximum(np.array(scores), 1e-9)
            keep = max(1, int(round((1 - self.crossover) * self.population)))
            chosen = rng.choice(len(pop), size=keep, p=weights / weights.sum())
            nxt: list[Individual] = [SWEEP]  # always carried over
            best = int(np.argmax(scores))
            if pop[best] != SWEEP:
                nxt.append(pop[best])  # and the best so far (elitism: the best never gets worse)
            nxt += [pop[i] for i in chosen if pop[i] != SWEEP]
            strategies = [i for i in pop if i != SWEEP]
            while len(nxt) < self.population and len(strategies) >= 2:
                a, b = (strategies[i] for i in rng.choice(len(strategies), size=2, replace=False,
                                                          p=_normalised([scores[pop.index(s)] for s in strategies])))
                ga, gb = self._genes(a), self._genes(b)  # type: ignore[arg-type]
                cut = int(rng.integers(1, ga.size))
                for child in (np.r_[ga[:cut], gb[cut:]], np.r_[gb[:cut], ga[cut:]]):
                    if len(nxt) < self.population:
                        nxt.append(self._strategy(self._mutate(child, rng)))
            while len(nxt) < self.population:
                nxt.append(self.random_strategy(rng))
            pop = nxt[:self.population]
            scores = [fit(i) for i in pop]
            self.history.append(max(scores))
        best = int(np.argmax(scores))
        return pop[best], scores[best]


def _normalised(values: list[float]) -> np.ndarray:
    w = np.maximum(np.array(values, dtype=float), 1e-9)
    return w / w.sum()
