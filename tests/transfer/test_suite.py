"""The transfer suite end to end (quick), its bookkeeping, and its families."""

from __future__ import annotations

import json
import re
from dataclasses import replace
from typing import Any

import numpy as np
import pytest
from click.testing import CliRunner

from irl.evaluation import score_policy
from irl.ground_truth import expert_policy
from transfer import FAMILIES, SuiteConfig, families, learner_names, run_transfer


@pytest.mark.slow
def test_quick_suite_from_the_cli(tmp_path) -> None:
    from todirl.cli import main

    runner = CliRunner()
    out = tmp_path / "suite"
    args = ["experiment", "transfer", "--out", str(out), "--quick"]
    args += ["--family", "labelled", "--family", "slippery", "--jobs", "2"]
    args += ["--learner", "todirl", "--learner", "maxent"]
    result = runner.invoke(main, args)
    assert result.exit_code == 0, result.output
    data = json.loads((out / "results.json").read_text())
    assert (out / "results.md").read_text().startswith("### Transfer suite")
    assert (out / "transfer.png").stat().st_size > 0
    assert list(data["families"]) == ["labelled", "slippery"] and data["complete"]
    fam = data["families"]["labelled"]
    assert set(fam["learners"]) == {"todirl", "maxent"}
    # the bookkeeping: summaries are the means of the per-layout scores
    for res in fam["learners"].values():
        (run,) = res["per_run"]
        assert len(run) == data["config"]["test_layouts"]
        mean = np.mean([s["within_horizon"] for s in run])
        assert res["summary"]["mean"]["within_horizon"] == pytest.approx(mean)
        expert = fam["expert"]["within_horizon"]
        assert res["summary"]["ratio_to_expert"]["mean"] == pytest.approx(mean / expert)
    assert data["commit"] is None or re.fullmatch(r"[0-9a-f]{40}(\+dirty)?", data["commit"])
    assert data["command"]


@pytest.mark.slow
def test_workers_give_the_scores_of_one_process(tmp_path) -> None:
    """The units (family, training layout) run in workers in any order; the family they
    make up is the one a single process makes, run for run."""
    config = SuiteConfig.quick_run(
        families=("labelled",), learners=("todirl",), train_layouts=2, progress=False
    )
    one = run_transfer(tmp_path / "one", config).data["families"]["labelled"]
    two = run_transfer(tmp_path / "two", replace(config, jobs=2)).data["families"]["labelled"]
    assert (
        one["runs"]
        == two["runs"]
        == [
            {"train_layout": 0, "repetition": 0},
            {"train_layout": 1, "repetition": 0},
        ]
    )
    assert one["train_states"] == two["train_states"]
    assert one["expert"] == two["expert"]
    assert one["learners"]["todirl"]["per_run"] == two["learners"]["todirl"]["per_run"]


@pytest.mark.slow
def test_families_that_train_alike_are_fitted_once(tmp_path, monkeypatch) -> None:
    """DoorKey and its size transfer train on the same layouts with the same
    demonstrations: one fit per run serves both, and each family scores what it scores
    when it runs alone."""
    pytest.importorskip("minigrid")
    import transfer.suite as suite

    fits = []
    real_fit = suite._fit

    def counted_fit(*args: Any) -> None:
        fits.append(args[1])
        return real_fit(*args)

    monkeypatch.setattr(suite, "_fit", counted_fit)
    config = SuiteConfig.quick_run(
        families=("doorkey", "doorkey-size"), learners=("todirl", "maxent"), progress=False
    )
    both = run_transfer(tmp_path / "both", config).data["families"]
    assert sorted(fits) == ["maxent", "todirl"]  # one training layout, one repetition
    alone = run_transfer(tmp_path / "alone", replace(config, families=("doorkey-size",)))
    size = alone.data["families"]["doorkey-size"]
    for name in ("todirl", "maxent"):
        shared = both["doorkey-size"]["learners"][name]["per_run"]
        assert shared == size["learners"][name]["per_run"]
    assert both["doorkey-size"]["test_states"] != both["doorkey"]["test_states"]


def test_a_score_float64_cannot_give_is_recorded_not_fatal(monkeypatch) -> None:
    """A policy that lingers beyond float64's range makes the exact solve raise; the suite
    keeps success within the horizon (no solve needed), records the reason, and the
    summaries average the scores that exist."""
    import transfer.suite as suite
    from irl.evaluation import success_within

    (family,) = families(["labelled"], quick=True)
    product = family.test(0)
    policy = np.full((product.num_states, product.num_actions), 1 / product.num_actions)

    def lingers(*args):
        raise RuntimeError("below the floating-point range")

    monkeypatch.setattr(suite, "score_policy", lingers)
    scores = suite._scores(product, policy, family.horizon)
    assert scores["within_horizon"] == success_within(product, policy, family.horizon)
    assert scores["l_phi"] is None and scores["expected_steps"] is None
    assert "floating-point" in scores["error"]
    known = {"l_phi": 0.5, "within_horizon": 0.25, "greedy_l_phi": 1.0, "expected_steps": 0.0}
    summary = suite._summary([[scores, {**known, "horizon": family.horizon}]], 0.5)
    assert summary["mean"]["l_phi"] == 0.5  # the one score that exists
    assert summary["mean"]["within_horizon"] == pytest.approx((scores["within_horizon"] + 0.25) / 2)
    assert summary["mean"]["expected_steps"] == np.inf  # median of (∞, 0): ∞
    # a start that is already a success takes 0 steps, not ∞
    assert suite._summary([[known, known]], 0.5)["mean"]["expected_steps"] == 0.0


def test_unknown_names_are_refused(tmp_path) -> None:
    from todirl.cli import main

    result = CliRunner().invoke(
        main, ["experiment", "transfer", "--out", str(tmp_path), "--family", "nope"]
    )
    assert result.exit_code == 2 and "unknown families" in result.output
    with pytest.raises(ValueError, match="unknown transfer families"):
        families(["nope"])
    with pytest.raises(ValueError, match="unknown learner"):
        run_transfer(tmp_path, SuiteConfig.quick_run(families=("labelled",), learners=("x",)))


def test_learner_names_cover_every_reward_model() -> None:
    from irl import TODIRL
    from irl.models import REWARD_MODELS

    names = learner_names()
    assert {"todirl", "maxent", "bc"} <= set(names)
    # the default reward model runs once, as "todirl"; every other one by its name
    others = set(REWARD_MODELS) - {TODIRL.default_model}
    assert {f"todirl[{m}]" for m in others} <= set(names)
    assert f"todirl[{TODIRL.default_model}]" not in names
    assert len(names) == len(set(names)) == len(REWARD_MODELS) + 2


@pytest.mark.parametrize("name", sorted(FAMILIES))
def test_each_quick_family_is_well_posed(name: str) -> None:
    """Training and held-out layouts differ, share one feature layout, and the expert
    finishes within the demonstrations' horizon when it finishes (the family's design
    requirement; on the slippery grid a slip into a hazard can end a run in failure)."""
    (family,) = families([name], quick=True)
    train, tests = family.train(0), [family.test(j) for j in range(3)]
    for p in tests:
        assert p.features.shape[1] == train.features.shape[1]
        assert p.dfa.num_states == train.dfa.num_states
    layouts = [(p.mdp.labels, p.mdp.features.tobytes()) for p in [train, *tests]]
    assert len(set(layouts)) == len(layouts)  # every layout is a different one
    for p in tests:
        expert = expert_policy(p, family.truth, gamma=family.gamma)
        scores = score_policy(p, expert, family.horizon)
        assert scores.l_phi >= 0.8 and scores.within_horizon >= 0.97 * scores.l_phi, scores


def test_held_out_layouts_skip_repeats_and_the_training_layouts() -> None:
    """Draw k gives layout k // 2 (each twice) and draw 0 is the training layout: the
    held-out layouts are draws 2, 4, 6 (layouts 1, 2, 3), each once."""
    import automata
    import spec
    from irl.ground_truth import StageCostReward
    from transfer.family import Family
    from transfer.grids import random_layout

    task = spec.compile("F a", atoms=["a", "h"], exclusive=True)
    made: list[int] = []

    def layout(seed: int):
        grid = random_layout(np.random.default_rng(seed), (4, 4), ("a",), "h", 2)
        return automata.product(grid.to_mdp(), task)

    def draw(k: int):
        made.append(k)
        return layout(k // 2)

    family = Family("toy", "", "F a", layout, draw, StageCostReward(), horizon=10)
    family.train(0)
    tests = [family.test(j) for j in range(3)]
    assert made == [0, 1, 2, 3, 4, 5, 6]
    for j, p in enumerate(tests):
        assert p.mdp.labels == layout(j + 1).mdp.labels
    stuck = Family("stuck", "", "F a", layout, lambda k: layout(0), StageCostReward(), horizon=10)
    stuck.train(0)
    with pytest.raises(ValueError, match="20 draws in a row"):
        stuck.test(0)


def test_the_colours_family_needs_memory() -> None:
    """Some MiniGrid state is met in several stages of the task with different best actions:
    a policy of the MiniGrid state alone cannot be the expert."""
    (family,) = families(["colours"], quick=True)
    product = family.train(0)
    expert = expert_policy(product, family.truth, gamma=family.gamma)
    live = ~np.asarray(product.absorbing)
    s, q = product.states[live, 0], product.states[live, 1]
    best = expert[live].argmax(axis=1)
    disagree = 0
    for state in np.unique(s):
        rows = np.flatnonzero(s == state)
        if len(set(q[rows].tolist())) > 1 and len(set(best[rows].tolist())) > 1:
            disagree += 1
    assert disagree > 10
