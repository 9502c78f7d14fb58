"""The experiments end to end in tiny settings: files, repeatability, the saved model, CLI."""

from __future__ import annotations

import json
import shlex
import sys
from dataclasses import replace

import numpy as np
import pytest
from click.testing import CliRunner

import irl
from automata import product
from gridworld.experiments import (
    BC,
    MEMORYLESS,
    TODIRL,
    Fig6Config,
    Fig7Config,
    World,
    run_fig6,
    run_fig7,
)
from gridworld.layouts import random_test_grid
from gridworld.tasks import load_tasks
from irl.evaluation import success_within
from irl.ground_truth import expert_policy
from irl.models import StagewiseRewardMLP, StateOnlyRewardMLP


def tiny_fig6() -> Fig6Config:
    config = Fig6Config.make(
        seeds=2, demos=8, test_grids=1, iterations=4, quick=True, progress=False
    )
    return replace(config, setting=replace(config.setting, bc_epochs=2, eval_every=2))


def strip_times(data: dict) -> dict:
    data = json.loads(json.dumps(data, default=float))
    data.pop("wall_time_s")
    for method in data.get("methods", {}).values():
        method.pop("fit_time_s")
    return data


# run_fig6 runs the whole experiment (tiny): the tests that read it are marked slow
@pytest.fixture(scope="module")
def fig6_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("fig6")
    return out, run_fig6(out, tiny_fig6())


@pytest.mark.slow
def test_fig6_writes_everything(fig6_run) -> None:
    out, _ = fig6_run
    for name in (
        "results.json",
        "results.md",
        "fig6a.png",
        "fig6b.png",
        "fig6c.png",
        "demos/seed0.npz",
        "demos/seed1.npz",
        "models/todirl.pt",
        "models/todirl_seed_input.pt",
        "models/todirl_one_mlp.pt",
        "models/memoryless.pt",
        "models/bc.pt",
    ):
        assert (out / name).is_file(), name
    data = json.loads((out / "results.json").read_text())
    for name in (TODIRL, MEMORYLESS, BC):
        m = data["methods"][name]
        assert len(m["test"]["values"]) == 2  # one per repetition
        per_grid = m["test_per_grid"]  # [repetition][test grid]
        assert m["test"]["values"] == [pytest.approx(np.mean(row)) for row in per_grid]
        assert len(m["train_curve"]["values"]) == 2
    assert data["methods"][TODIRL]["train_curve"]["steps"] == [2, 4]
    assert data["methods"][BC]["train_curve"]["steps"] == [1, 2]
    assert data["expert"]["train"] > 0.999
    assert "| TODIRL |" in (out / "results.md").read_text()


@pytest.mark.slow
def test_fig6_repeats_exactly(fig6_run, tmp_path) -> None:
    _, first = fig6_run
    second = run_fig6(tmp_path, tiny_fig6())
    assert strip_times(first.data) == strip_times(second.data)


@pytest.mark.slow
def test_saved_models_reproduce_the_recorded_test_scores(fig6_run) -> None:
    """Repetition 0's saved models, loaded, score the test grid exactly as results.json says."""
    out, result = fig6_run
    test0 = World(tiny_fig6().setting, 1).product("test0")
    saved: list[tuple[str, type[irl.TODIRL | irl.MaxEntIRL | irl.BehaviourCloning], str]] = [
        (TODIRL, irl.TODIRL, "todirl.pt"),
        (MEMORYLESS, irl.MaxEntIRL, "memoryless.pt"),
        (BC, irl.BehaviourCloning, "bc.pt"),
    ]
    for name, cls, file in saved:
        loaded = cls.load(out / "models" / file)
        recorded = result.data["methods"][name]["test_per_grid"][0][0]
        lphi = irl.task_performance(test0, loaded.policy(test0))[1]
        assert lphi == pytest.approx(recorded, abs=1e-9), name


@pytest.mark.slow
def test_saved_todirl_applies_to_a_new_grid(fig6_run) -> None:
    out, _ = fig6_run
    tasks = load_tasks()
    new = product(random_test_grid(5).to_mdp(), tasks["complete"])
    model = irl.TODIRL.load(out / "models" / "todirl.pt")  # rebuilds the stage-wise network
    policy = model.policy(new)
    assert policy.shape == (new.num_states, 4)
    np.testing.assert_allclose(policy[~new.absorbing].sum(axis=1), 1.0)
    assert isinstance(model.model, StagewiseRewardMLP)
    one_mlp = irl.TODIRL.load(out / "models" / "todirl_one_mlp.pt").model
    assert isinstance(one_mlp, StateOnlyRewardMLP)
    seed_input = irl.TODIRL.load(out / "models" / "todirl_seed_input.pt")
    assert seed_input.policy(new).shape == (new.num_states, 4)


@pytest.mark.slow
def test_fig7_tiny(tmp_path, monkeypatch) -> None:
    import gridworld.experiments

    monkeypatch.setattr(gridworld.experiments, "source_commit", lambda: "0123abc+dirty")
    config = Fig7Config.make(
        seeds=1, demo_counts=(4, 8), test_grids=1, iterations=3, progress=False, inferred=False
    )  # the inferred row: tests/gridworld/test_fig7_inferred.py
    result = run_fig7(tmp_path, config)
    for name in ("results.json", "results.md", "fig7.png"):
        assert (tmp_path / name).is_file()
    results = result.data["results"]
    assert set(results) == {"complete DFA", "incomplete DFA", "complete DFA, 5×5 input"}
    for by_n in results.values():
        assert set(by_n) == {"4", "8"}
        for stat in by_n.values():  # one value per repetition, and their mean
            assert len(stat["values"]) == 1
            assert stat["mean"] == pytest.approx(np.mean(stat["values"]))
    assert set(result.data["results_within_horizon"]) == set(results)
    # the run records where it came from (automata.provenance, tested on its own), in both
    # files: the commit looked up when it started, and the command line
    saved = json.loads((tmp_path / "results.json").read_text())
    assert saved["commit"] == result.data["commit"] == "0123abc+dirty"
    assert saved["command"] == result.data["command"] == shlex.join(sys.argv)
    assert "Commit `0123abc+dirty`, command `" in (tmp_path / "results.md").read_text()


def test_cli_fig7_no_inferred_leaves_the_inferred_row_out(tmp_path, monkeypatch) -> None:
    import gridworld.experiments
    from todirl.commands.experiment import experiment

    given: list[Fig7Config] = []
    monkeypatch.setattr(gridworld.experiments, "run_fig7", lambda out, config: given.append(config))
    args = ["fig7", "--out", str(tmp_path), "--demos", "4"]
    CliRunner().invoke(experiment, [*args, "--no-inferred"])
    CliRunner().invoke(experiment, args)
    assert [config.inferred for config in given] == [False, True]


def test_cli_experiment_rejects_bad_counts(tmp_path) -> None:
    from todirl.commands.experiment import experiment

    result = CliRunner().invoke(experiment, ["fig7", "--out", str(tmp_path), "--demos", "a,b"])
    assert result.exit_code == 2 and "comma-separated integers" in result.output


@pytest.mark.slow
def test_demo_tiny(tmp_path) -> None:
    from gridworld.demo import run_demo

    lines: list[str] = []
    report = run_demo(tmp_path, demos=5, test_grids=1, iterations=3, echo=lines.append)
    assert "mean test L_φ" in report
    assert any("compiled temporal_gridworld.task" in line for line in lines)
    for name in (
        "dfa_complete.dot",
        "dfa_incomplete.dot",
        "grid_train.png",
        "grid_test.png",
        "training.png",
        "report.md",
        "summary.json",
        "models/todirl.pt",
        "demos/train.npz",
    ):
        assert (tmp_path / name).is_file(), name
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["iterations"] == 3 and len(summary["test"]) == 1
    assert summary["test"][0]["expert"] > 0.999


def test_success_within_a_time_limit() -> None:
    tasks = load_tasks()
    p = product(random_test_grid(3).to_mdp(), tasks["complete"])
    expert = expert_policy(p)
    exact = irl.task_performance(p, expert)[1]
    assert success_within(p, expert, 0) == 0.0  # no start state is a success
    # the nearest start needs at least 3 object visits: nothing succeeds within 2 steps
    assert success_within(p, expert, 2) == 0.0
    assert 0 < success_within(p, expert, 25) < success_within(p, expert, 60) <= exact + 1e-12
    assert success_within(p, expert, 400) == pytest.approx(exact, abs=1e-6)
