"""The thesis's before/after-training protocol (§4.3, §3.5.4), resumable.

For one learner: ``untrained`` rounds with tables zeroed at each round start, a
``train`` phase whose tables carry over, and ``trained`` rounds with the trained
tables reloaded at each round start. Untrained and trained phases run the same
layouts (one evaluation seed), so before/after is a paired comparison.
"""

from __future__ import annotations

import csv
import io
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from world.config import WorldConfig
from learning.learners import LearnerConfig
from learning.learners.persistence import team_file_bytes
from learning.training.checkpoint import decode_checkpoint, encode_checkpoint
from learning.training.job_files import MARKER, Checkpoints, FolderCheckpoints, write_results
from learning.training.stats import ROUND_COLUMNS, phase_summary, round_rows
from learning.training.trainer import RoundResult, Trainer, make_trainer

__all__ = ["Protocol", "run_protocol", "job_marker", "run_untrained", "run_training", "run_trained", "training_arrays",
           "resume_training"]

Progress = Callable[[str, int], None]


@dataclass(frozen=True)
class Protocol:
    untrained: int = 500
    train: int = 10_000
    trained: int = 500
    seed: int = 0
    checkpoint_every: int = 1000

    def __post_init__(self) -> None:
        for name in ("untrained", "train", "trained"):
            if getattr(self, name) < 0:
                raise ValueError(f"{name}: number of rounds must be >= 0")
        if self.checkpoint_every <= 0:
            raise ValueError("checkpoint_every: must be > 0")

    @property
    def eval_seed(self) -> int:
        return self.seed + 1_000_003


def _noop(_phase: str, _n: int) -> None:
    return None


def run_untrained(trainer: Trainer, rounds: int, seed: int, progress: Progress = _noop) -> list[RoundResult]:
    """Novice robots: every round starts from zero tables (§4.3 Fig 4.3 'before')."""
    trainer.reseed_world(seed)
    out = []
    for _ in range(rounds):
        trainer.team.reset()
        out.append(trainer.run_round())
        progress("untrained", 1)
    return out


def run_trained(trainer: Trainer, rounds: int, seed: int, progress: Progress = _noop) -> list[RoundResult]:
    """Trained robots: every round starts from the trained tables (§4.3 'after')."""
    snap = trainer.team.snapshot()
    trainer.reseed_world(seed)
    out = []
    for _ in range(rounds):
        trainer.team.restore(snap)
        out.append(trainer.run_round())
        progress("trained", 1)
    trainer.team.restore(snap)
    return out


def run_training(trainer: Trainer, rounds: int, progress: Progress = _noop,
                 on_chunk: Callable[[list[RoundResult]], None] | None = None, chunk: int = 1000,
                 done: list[RoundResult] | None = None) -> list[RoundResult]:
    """Rounds whose learning carries over; ``on_chunk`` is called every ``chunk`` rounds."""
    out = list(done or [])
    while len(out) < rounds:
        out.append(trainer.run_round())
        trainer.rounds_trained += 1
        progress("train", 1)
        if on_chunk is not None and len(out) % chunk == 0:
            on_chunk(out)
    return out


def training_arrays(trainer: Trainer, fingerprint: str, done: list[RoundResult],
                    **extra: np.ndarray) -> dict[str, np.ndarray]:
    """What a checkpoint of a training run holds: the run's ``fingerprint`` (what it is), the rounds
    ``done``, where the world's layouts have got to, the team's every array, and ``extra``."""
    return {"fingerprint": np.frombuffer(fingerprint.encode(), dtype=np.uint8), "train": _rows(done),
            "world_round": np.array(trainer.world.round_index), **extra, **trainer.team.checkpoint_arrays()}


def resume_training(trainer: Trainer, data: dict[str, np.ndarray], fingerprint: str,
                    seed: int) -> list[RoundResult] | None:
    """The trainer put back where `training_arrays` found it, and the rounds it had done; None
    (the trainer untouched) when the checkpoint is another run's. ``seed``: its layouts' seed."""
    if bytes(data["fingerprint"]).decode() != fingerprint:
        return None
    done = _results_from_rows(data["train"])
    trainer.team.restore_checkpoint(data)
    trainer.reseed_world(seed, first_round=int(data["world_round"]) + 1)
    trainer.rounds_trained = len(done)
    return done


def _results_from_rows(rows: np.ndarray) -> list[RoundResult]:
    return [RoundResult(int(r[0]), int(r[1]), bool(r[2]), float(r[3]), int(r[4]),
                        planned=int(r[5]) if len(r) > 5 else 0) for r in rows]


def _rows(results: list[RoundResult]) -> np.ndarray:
    return np.array([(r.round, r.steps, r.reached, r.reward_sum, r.blocked, r.planned) for r in results],
                    dtype=np.float64).reshape(-1, 6)


def _description(world: WorldConfig, learner: LearnerConfig, protocol: Protocol) -> dict[str, object]:
    return {"world": world.model_dump(), "learner": learner.model_dump(), "protocol": protocol.__dict__}


def job_marker(world: WorldConfig, learner: LearnerConfig, protocol: Protocol,
               bounds: list[int | None] | None = None) -> bytes:
    """What a job is (its world, learner, protocol and optimal bounds), as its folder's marker."""
    return json.dumps({**_description(world, learner, protocol), "bounds": bounds}, sort_keys=True, indent=1).encode()


def run_protocol(world: WorldConfig, learner: LearnerConfig, protocol: Protocol, out_dir: Path | None = None,
                 progress: Progress = _noop, bounds: list[int | None] | None = None,
                 checkpoints: Checkpoints | None = None) -> dict[str, object]:
    """Run the three phases for one learner; writes CSV, JSON and tables under ``out_dir``.

    The training phase checkpoints every ``checkpoint_every`` rounds (to ``out_dir``, or to
    ``checkpoints``), and a re-run with the same arguments resumes from the last checkpoint.
    With ``checkpoints`` and no ``out_dir`` the result files are returned, not written
    (``summary["_files"]``: a worker hands them to the run's driver).
    """
    trainer = make_trainer(world, learner, seed=protocol.seed)
    if checkpoints is None and out_dir is not None:
        checkpoints = FolderCheckpoints(Path(out_dir))
    untrained: list[RoundResult] | None = None
    train_done: list[RoundResult] = []
    fingerprint = json.dumps(_description(world, learner, protocol), sort_keys=True)
    raw = checkpoints.load() if checkpoints is not None else None
    if raw is not None:
        data = decode_checkpoint(raw, checkpoints.where)  # damaged: CheckpointError, reported, never loaded
        resumed = resume_training(trainer, data, fingerprint, protocol.seed)
        if resumed is not None:  # else another configuration's: start over
            untrained, train_done = _results_from_rows(data["untrained"]), resumed
            progress("resumed", len(train_done))  # where it goes on from (not rounds played now)
            progress("untrained", len(untrained))
            progress("train", len(train_done))
    if untrained is None:
        snap = trainer.team.snapshot()
        untrained = run_untrained(trainer, protocol.untrained, protocol.eval_seed, progress)
        trainer.team.restore(snap)
        trainer.reseed_world(protocol.seed)

    def checkpoint(done: list[RoundResult]) -> None:
        if checkpoints is None:
            return
        checkpoints.save(encode_checkpoint(training_arrays(trainer, fingerprint, done, untrained=_rows(untrained))))

    train = run_training(trainer, protocol.train, progress, checkpoint, protocol.checkpoint_every, train_done)
    trained = run_trained(trainer, protocol.trained, protocol.eval_seed, progress)
    summary: dict[str, object] = {
        "learner": learner.kind, "kalman": learner.kalman if learner.kind == "sqkf" else learner.kind == "iqkf",
        "n_robots": world.n_robots, "seed": protocol.seed,
        "untrained": phase_summary(untrained, bounds), "train": phase_summary(train),
        "trained": phase_summary(trained, bounds),  # both phases play rounds 0.. of the evaluation seed
    }
    if checkpoints is not None:
        buf = io.StringIO()
        writer = csv.writer(buf)
        writer.writerow(ROUND_COLUMNS)
        for phase, res in (("untrained", untrained), ("train", train), ("trained", trained)):
            writer.writerows(round_rows(phase, res))
        archive, sidecar = team_file_bytes(learner, [trainer.team.robot_arrays(i) for i in range(learner.n_robots)],
                                           {"seed": protocol.seed, "rounds_trained": len(train),
                                            "world": world.model_dump()})
        files = {"rounds.csv": buf.getvalue().encode(), "summary.json": json.dumps(summary, indent=2).encode(),
                 "tables.npz": archive, "tables.json": sidecar, MARKER: job_marker(world, learner, protocol, bounds)}
        if out_dir is not None:
            write_results(Path(out_dir), files)
        else:
            summary["_files"] = files
    summary["_results"] = {"untrained": untrained, "train": train, "trained": trained}
    return summary
