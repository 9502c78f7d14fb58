"""``irl.infer_clauses`` on MiniGrid DoorKey-8x8, built as the transfer suite builds it.

From the suite's task ``F(carrying_key & F(door_open & F at_goal))`` and 20
demonstrations of the expert of the task with "do not go near the door before you
carry the key", that clause is inferred; the literal "no door open before the key"
is never proposed: the locked door forces it on the MDP (``equivalent_on``).
"""

from __future__ import annotations

import pytest
import torch

import automata
from automata.ops import equivalent_on
from irl.ground_truth import StageCostReward, expert_demonstrations
from irl.infer import infer_clauses

pytest.importorskip("minigrid")

from benchmarks.bench_infer import doorkey_case

torch.set_num_threads(1)


@pytest.mark.slow
def test_not_near_the_door_before_the_key_is_inferred() -> None:
    mdp, tasks = doorkey_case(0)
    truth = automata.product(mdp, tasks["truth"])
    demos = expert_demonstrations(truth, 20, seed=0, reward=StageCostReward(5.0))
    found = infer_clauses(mdp, tasks["given"], demos)
    assert found, "nothing was proposed"
    top = found[0]
    assert top.clauses == ("!next_to_door U carrying_key",)
    assert equivalent_on(mdp, top.task, tasks["truth"]) is None
    assert top.score > 0 and not top.evidence.only_absence
    assert top.evidence.violated_by == 0
    # the literal clause is the suite's task on this MDP: nothing could speak for it
    assert equivalent_on(mdp, tasks["given"], tasks["literal"]) is None
    assert all(equivalent_on(mdp, r.task, tasks["given"]) is not None for r in found)
