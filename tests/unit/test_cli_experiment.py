"""`sqkf experiment` over seeds and parameter values, and learner parameters from a file
(thesis §4.3's protocol; Chapter 4 leaves η, τ and the filter's index open, so they must
be settable and sweepable without code)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from sqkf.cli import main
from learning.commands.experiment import parse_seeds, parse_sweep
from learning.training.variants import learner_config, read_learner_config

TINY = ["--untrained", "1", "--train", "2", "--trained", "1", "--max-steps", "150", "--jobs", "1", "--quiet"]


def test_thesis_experiment_runs_every_seed_and_reports_the_spread(tmp_path: Path):
    """Each learner runs the protocol once per seed, in its own folder; the index holds every
    seed's summary and their mean ± spread, and the Markdown table shows ± for several seeds."""
    assert main(["experiment", "thesis", "--learners", "independent", "--seeds", "3,4", "--out", str(tmp_path),
                 *TINY]) == 0
    out = tmp_path / "thesis"
    index = json.loads((out / "summary.json").read_text())
    entry = index["independent"]
    assert set(entry["seeds"]) == {"3", "4"}
    per_seed = [entry["seeds"][k]["trained"]["steps_mean"] for k in ("3", "4")]
    assert entry["trained"]["steps_mean"] == pytest.approx(sum(per_seed) / 2)
    assert entry["trained"]["steps_mean_min"] == min(per_seed) and entry["trained"]["seeds"] == 2
    for k in (3, 4):
        assert (out / "independent" / f"seed{k}" / "rounds.csv").exists()
    assert " ± " in (out / "results.md").read_text()
    assert (out / "independent" / "learning_curve.png").exists() and (out / "learning_curves.png").exists()


def test_a_later_run_with_another_seed_joins_the_same_case(tmp_path: Path):
    common = ["experiment", "thesis", "--learners", "team", "--out", str(tmp_path), "--no-figures", *TINY]
    assert main([*common, "--seed", "1"]) == 0
    assert main([*common, "--seed", "2"]) == 0
    entry = json.loads((tmp_path / "thesis" / "summary.json").read_text())["team"]
    assert set(entry["seeds"]) == {"1", "2"} and entry["trained"]["seeds"] == 2


def test_sweep_runs_each_value_per_seed_and_draws_the_sensitivity_figure(tmp_path: Path):
    """`sqkf experiment sweep learning_rate=…`: the η study of eq 4.2 as one command."""
    assert main(["experiment", "sweep", "learning_rate=0.8,0.1", "--seeds", "0,1", "--out", str(tmp_path), *TINY]) == 0
    out = tmp_path / "sweep" / "learning_rate"
    index = json.loads((out / "summary.json").read_text())
    assert set(index) == {"sqkf learning_rate=0.8", "sqkf learning_rate=0.1"}
    assert all(set(e["seeds"]) == {"0", "1"} for e in index.values())
    saved = json.loads((out / "sqkf_learning_rate_0.1" / "seed0" / "tables.json").read_text())
    assert saved["config"]["learning_rate"] == 0.1
    assert (out / "sweep.png").exists()


@pytest.mark.parametrize("text, field", [("learning_rate", "PARAM=V1"), ("eta=0.1,0.2", "not a learner"),
                                         ("learning_rate=0.1,0.1", "twice")])
def test_a_malformed_sweep_names_what_is_wrong(text, field):
    with pytest.raises(ValueError, match=field):
        parse_sweep(text)


def test_seeds_are_a_list_or_a_range():
    assert parse_seeds("0,1,2") == [0, 1, 2] and parse_seeds("3-5") == [3, 4, 5]
    with pytest.raises(ValueError, match="--seeds"):
        parse_seeds("1,1")


def test_learner_config_file_sets_fields_for_all_and_for_one_learner(tmp_path: Path):
    """The file's plain fields apply to every learner, its {"sqkf": {…}} entry to SQKF alone."""
    path = tmp_path / "lc.json"
    path.write_text(json.dumps({"discount": 0.8, "sqkf": {"learning_rate": 0.3, "kalman_min_var": 0.01}}))
    given = read_learner_config(path)
    sq, iq = learner_config("sqkf", 3, given), learner_config("independent", 3, given)
    assert (sq.discount, sq.learning_rate, sq.kalman_min_var) == (0.8, 0.3, 0.01)
    assert (iq.discount, iq.learning_rate) == (0.8, 0.8)


@pytest.mark.parametrize("content, message", [("{nope", "not JSON"), ("[1, 2]", "JSON object"),
                                              ('{"learning_rat": 0.1}', "learning_rat"),
                                              ('{"sqkf": {"learning_rate": 2}}', "learning_rate")])
def test_a_bad_learner_config_file_is_refused_naming_the_file_and_field(tmp_path: Path, content, message):
    path = tmp_path / "bad.json"
    path.write_text(content)
    with pytest.raises(ValueError, match=message) as err:
        learner_config("sqkf", 3, read_learner_config(path))
    assert str(path) in str(err.value)


def test_train_takes_learner_parameters_from_a_file(tmp_path: Path):
    path = tmp_path / "lc.json"
    path.write_text(json.dumps({"learning_rate": 0.25}))
    out = tmp_path / "t.npz"
    assert main(["train", "--learner", "sqkf", "--learner-config", str(path), "--rounds", "2", "--max-steps", "50",
                 "--out", str(out)]) == 0
    assert json.loads(out.with_suffix(".json").read_text())["config"]["learning_rate"] == 0.25
