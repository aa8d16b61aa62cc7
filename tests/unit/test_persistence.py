"""Tables and filter state saved as .npz + JSON metadata, atomically, and refused clearly
when they do not fit (issue #2 'Bad input')."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from world.config import WorldConfig
from sqkf.cli import main
from learning.learners import LearnerConfig, make_team
from learning.learners.persistence import TableFileError, load_robot_arrays, load_team_arrays, save_team
from learning.training.trainer import Trainer


def trained(kind: str) -> Trainer:
    t = Trainer(WorldConfig(max_steps=300), LearnerConfig(kind=kind), seed=8)
    for _ in range(3):
        t.run_round()
    return t


@pytest.mark.parametrize("kind", ["independent", "team", "sqkf"])
def test_saved_tables_restore_the_same_robots(tmp_path: Path, kind: str):
    """A robot loaded from the file chooses exactly as the trained one would."""
    t = trained(kind)
    path = tmp_path / "tables.npz"
    save_team(path, t.team.config, [t.team.robot_arrays(i) for i in range(3)], {"seed": 8, "rounds_trained": 3})
    original = t.team.learners()
    restored = make_team(t.team.config, seed=123)
    for i, lr in enumerate(restored):
        lr.load_arrays(load_robot_arrays(path, t.team.config, i))
    for a, b in zip(original, restored):
        np.testing.assert_array_equal(a.table, b.table)
        assert [a.select(s, ()) if not a.sequential else a.select(s, tuple(range(a.position))) for s in range(50)] == \
               [b.select(s, ()) if not b.sequential else b.select(s, tuple(range(b.position))) for s in range(50)]
    meta = json.loads(path.with_suffix(".json").read_text())
    assert meta["learner"] == kind and meta["rounds_trained"] == 3 and meta["seed"] == 8


def test_save_leaves_no_temporary_files(tmp_path: Path):
    t = trained("independent")
    save_team(tmp_path / "t.npz", t.team.config, [t.team.robot_arrays(i) for i in range(3)], {})
    assert sorted(p.name for p in tmp_path.iterdir()) == ["t.json", "t.npz"]


def test_mismatched_file_names_the_field(tmp_path: Path):
    t = trained("independent")
    path = tmp_path / "t.npz"
    save_team(path, t.team.config, [t.team.robot_arrays(i) for i in range(3)], {})
    with pytest.raises(TableFileError, match="n_states"):
        load_team_arrays(path, LearnerConfig(kind="independent", n_states=64))
    with pytest.raises(TableFileError, match="kind"):
        load_team_arrays(path, LearnerConfig(kind="sqkf"))


def test_unreadable_file_is_refused_as_damaged_without_advice_to_load_it_unsafely(tmp_path: Path):
    """A file that is not a zip (numpy would read it as a pickle) and a real one cut in half:
    both refused as damaged, and never with numpy's advice to set allow_pickle (issue #29)."""
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"not a zip archive")
    config = LearnerConfig(kind="independent", n_states=64)
    good = tmp_path / "good.npz"
    save_team(good, config, [{"q": np.zeros((64, 6))} for _ in range(3)], {})
    cut = tmp_path / "cut.npz"
    cut.write_bytes(good.read_bytes()[: good.stat().st_size // 2])
    for path in (bad, cut):
        with pytest.raises(TableFileError, match="damaged") as err:
            load_team_arrays(path, config)
        assert str(path) in str(err.value) and "pickle" not in str(err.value)


def test_cli_train_then_evaluate(tmp_path: Path, capsys):
    """`sqkf train` exports tables that `sqkf evaluate` loads (the §6.4 export path)."""
    out = tmp_path / "sqkf.npz"
    assert main(["train", "--learner", "sequential", "--rounds", "3", "--max-steps", "300", "--out", str(out)]) == 0
    assert main(["evaluate", "--tables", str(out), "--rounds", "2"]) == 0
    assert "trained" in capsys.readouterr().out


def test_cli_reports_a_bad_learner_name_without_a_traceback(capsys):
    """An unknown `--learner` is refused by the parser, exit 2, with the learners there are (issue #19)."""
    with pytest.raises(SystemExit) as stopped:
        main(["train", "--learner", "nope", "--rounds", "1"])
    said = capsys.readouterr().err
    assert stopped.value.code == 2 and "invalid choice: 'nope'" in said and "sqkf+planner" in said


def test_cli_experiment_writes_results_and_merges_later_cases(tmp_path: Path):
    """`sqkf experiment` writes per-case CSV/JSON/tables (+ figures), and a later run into the
    same folder adds its cases to the index instead of replacing it: the first run draws no
    figures (`--no-figures`), the second draws them for both cases."""
    common = ["--untrained", "1", "--train", "2", "--trained", "1", "--max-steps", "200", "--out", str(tmp_path),
              "--jobs", "1", "--quiet", "--seed", "0"]
    assert main(["experiment", "thesis", "--learners", "independent", *common, "--no-figures"]) == 0
    assert not (tmp_path / "thesis" / "compare_steps.png").exists()
    assert main(["experiment", "thesis", "--learners", "team", *common]) == 0
    index = json.loads((tmp_path / "thesis" / "summary.json").read_text())
    assert set(index) == {"independent", "team"}
    for case in ("independent", "team"):
        folder = tmp_path / "thesis" / case / "seed0"
        assert {"rounds.csv", "summary.json", "tables.npz", "tables.json"} <= {p.name for p in folder.iterdir()}
    assert (tmp_path / "thesis" / "compare_steps.png").exists()
    assert (tmp_path / "thesis" / "independent" / "density_steps.png").exists()
