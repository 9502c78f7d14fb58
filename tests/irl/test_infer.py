"""``irl.infer_clauses``: the clauses a task leaves out, from the demonstrations.

The MDP is a 3 x 3 grid (4 moves, walls keep the agent in place): start in the
top-left corner, ``goal`` in the bottom-right one, ``bad`` in the centre, the
cell every shortest path may cross. Demonstrations come from the soft expert of
the *true* task ``F goal & G !bad``; the given task is ``F goal``.
"""

from __future__ import annotations

import numpy as np
import pytest
import torch
from hypothesis import assume, given, settings
from hypothesis import strategies as st

import automata
import spec
from automata.mdp import FiniteMDP
from automata.ops import equivalent, equivalent_on, includes
from irl.demos import Demonstrations, DemonstrationsError, sample_demonstrations
from irl.infer import candidate_clauses, infer_clauses, reach_reward
from irl.solvers import soft_value_iteration

torch.set_num_threads(1)

MOVES = ((-1, 0), (1, 0), (0, -1), (0, 1))  # up, down, left, right


def grid(labels: dict[tuple[int, int], str], *, rare: bool = False) -> FiniteMDP:
    """3 x 3 deterministic moves (states 0-8, row by row); ``rare`` adds state 9, labelled
    ``rare``: "up" in the start slips into it with probability 1e-4, and every action
    leads back to the start (reachable, but hardly ever seen)."""
    n = 3
    S = n * n + (1 if rare else 0)
    P = np.zeros((S, 4, S))
    for r in range(n):
        for c in range(n):
            for a, (dr, dc) in enumerate(MOVES):
                rr, cc = min(max(r + dr, 0), n - 1), min(max(c + dc, 0), n - 1)
                P[r * n + c, a, rr * n + cc] = 1.0
    names = [labels.get((s // n, s % n)) for s in range(n * n)]
    if rare:
        P[0, 0, 0], P[0, 0, 9] = 1 - 1e-4, 1e-4
        P[9, :, 0] = 1.0
        names.append("rare")
    rho = np.zeros(S)
    rho[0] = 1.0
    return FiniteMDP.from_dense(P, rho, names, gamma=0.9)


ATOMS = ("goal", "bad", "rare")
LABELS = {(2, 2): "goal", (1, 1): "bad"}


def task(text: str) -> spec.Task:
    return spec.compile(text, atoms=ATOMS, exclusive=True)


def expert(mdp: FiniteMDP, truth: spec.Task, n: int, *, seed: int = 0) -> Demonstrations:
    product = automata.product(mdp, truth)
    reward, terminal = reach_reward(product, 3.0)
    _, _, policy = soft_value_iteration(product, reward, terminal=terminal)
    return sample_demonstrations(product, policy, n, horizon=30, seed=seed)


@pytest.fixture(scope="module")
def mdp() -> FiniteMDP:
    return grid(LABELS)


@pytest.fixture(scope="module")
def demos(mdp: FiniteMDP) -> Demonstrations:
    return expert(mdp, task("F goal & G !bad"), 20)


@pytest.mark.slow
def test_the_left_out_safety_clause_comes_back(mdp: FiniteMDP, demos: Demonstrations) -> None:
    given, truth = task("F goal"), task("F goal & G !bad")
    found = infer_clauses(mdp, given, demos, max_clauses=2)
    assert found, "nothing was proposed"
    top = found[0]
    assert equivalent_on(mdp, top.task, truth) is None
    assert top.score > 0 and top.score == pytest.approx(
        top.evidence.log_likelihood_gain - top.evidence.prior
    )
    assert top.evidence.violated_by == 0
    assert not top.evidence.only_absence and top.evidence.expected_violations > 1
    assert top.task.name == "task_inferred"
    # the formula is text in the task language that compiles to the refinement's DFA
    assert (
        equivalent(spec.compile(top.formula, atoms=ATOMS, exclusive=True).dfa, top.task.dfa) is None
    )
    assert [r.score for r in found] == sorted((r.score for r in found), reverse=True)
    assert not any(r.evidence.only_absence for r in found)


@pytest.mark.slow
def test_plain_state_trajectories_say_the_same(mdp: FiniteMDP, demos: Demonstrations) -> None:
    found = infer_clauses(mdp, task("F goal"), list(demos.mdp_states), max_clauses=1)
    assert found and equivalent_on(mdp, found[0].task, task("F goal & G !bad")) is None


@pytest.mark.slow
def test_a_run_of_one_state_is_scored_like_the_others(
    mdp: FiniteMDP, demos: Demonstrations
) -> None:
    """A demonstration that starts absorbed (one state, no step) has no likelihood term."""
    runs = list(demos.mdp_states)
    with_one = infer_clauses(mdp, task("F goal"), [*runs, np.array([0])], max_clauses=1)
    without = infer_clauses(mdp, task("F goal"), runs, max_clauses=1)
    assert with_one and equivalent_on(mdp, with_one[0].task, task("F goal & G !bad")) is None
    assert with_one[0].evidence.log_likelihood_gain == pytest.approx(
        without[0].evidence.log_likelihood_gain
    )


def test_the_complete_task_gets_nothing_above_the_threshold(
    mdp: FiniteMDP, demos: Demonstrations
) -> None:
    assert infer_clauses(mdp, task("F goal & G !bad"), demos, max_clauses=2) == []


def test_a_clause_the_demonstrations_break_is_dropped(mdp: FiniteMDP) -> None:
    careless = expert(mdp, task("F goal"), 20, seed=1)  # steps on bad now and then
    stepped = sum(any("bad" in mdp.labels[s] for s in traj) for traj in careless.mdp_states)
    assert stepped > 0
    for found in infer_clauses(mdp, task("F goal"), careless, tolerance=0.0, threshold=-np.inf):
        assert "G !bad" not in found.clauses
        assert found.evidence.violated_by == 0


def test_evidence_that_is_only_absence_is_flagged_and_does_not_win() -> None:
    mdp = grid(LABELS, rare=True)
    demos = expert(mdp, task("F goal & G !bad & G !rare"), 20)
    found = infer_clauses(mdp, task("F goal & G !bad"), demos, max_clauses=1, threshold=-np.inf)
    by_clause = {r.clauses: r for r in found}
    rare = by_clause[("G !rare",)]
    assert rare.evidence.only_absence and rare.evidence.expected_violations < 1
    assert rare.score < 0 < rare.evidence.prior
    flags = [r.evidence.only_absence for r in found]
    assert flags == sorted(flags)  # evidence that is only absence is ranked last


def test_the_prior_is_normalised_over_the_candidates() -> None:
    """C = Σ (λ|c| + log Z) + k log 2, Z = Σ_candidates e^(−λ|c|): written out by hand."""
    import math

    from irl.infer import prior_charge

    clauses = {c.text: c for c in candidate_clauses(task("F goal"))}
    safety, precedence = clauses["G !bad"], clauses["!bad U goal"]
    assert (safety.size, precedence.size) == (3, 4)
    two = [safety, precedence]
    z = math.exp(-3 * 1.5) + math.exp(-4 * 1.5)
    assert prior_charge([safety], two, 1.5) == pytest.approx(4.5 + math.log(z) + math.log(2))
    assert prior_charge(two, two, 1.5) == pytest.approx(10.5 + 2 * math.log(z) + 2 * math.log(2))
    # one candidate: the clause is certain once one is added; only the odds of adding it
    assert prior_charge([safety], [safety], 1.5) == pytest.approx(math.log(2))
    # more candidates, a larger charge for the same clause
    every = list(clauses.values())
    assert prior_charge([safety], every, 1.5) > prior_charge([safety], two, 1.5)
    with pytest.raises(ValueError, match="one of the candidates"):
        prior_charge([precedence], [safety], 1.5)


# --------------------------------------------------------------------------- candidates


def test_candidates_drop_what_the_task_implies() -> None:
    given = spec.compile("G !a", atoms=("a", "b"))
    texts = [c.text for c in candidate_clauses(given, {"safety": "G !$a", "existence": "F $a"})]
    assert texts == ["G !b", "F b"]  # G !a is implied, F a contradicts it
    # every built-in clause over 2 free atoms: distinct languages only
    clauses = candidate_clauses(spec.compile("F a", atoms=("a", "b")))
    dfas = [c.dfa for c in clauses]
    assert all(equivalent(x, y) is not None for i, x in enumerate(dfas) for y in dfas[:i])


def test_user_templates_with_atoms_of_the_task() -> None:
    given = spec.compile("F goal", atoms=("goal", "bad", "key"))
    texts = [c.text for c in candidate_clauses(given, ["G ($a -> !bad)"])]
    assert "G (key -> !bad)" in texts and all("bad" in t for t in texts)


@pytest.mark.parametrize(
    ("template", "message", "column"),
    [
        ("G ($a -> F $d)", r"unknown placeholder \$d", 12),
        ("G ($a -> F door)", "unknown name 'door'", 12),
        ("G ($a ->", "expected a formula after '->'", 9),
        ("G !goal", "no placeholder", None),
    ],
    ids=["placeholder", "atom", "syntax", "none"],
)
def test_bad_templates_are_located(template: str, message: str, column: int | None) -> None:
    given = spec.compile("F goal", atoms=("goal", "bad"))
    with pytest.raises(spec.SpecError, match=message) as info:
        candidate_clauses(given, [template])
    assert "template 'user 1'" in str(info.value)
    assert template in str(info.value)  # the caret is drawn under the text as written
    if column is not None:
        assert info.value.column == column


# --------------------------------------------------------------------------- bad input


def test_demonstrations_of_another_mdp_are_refused(mdp: FiniteMDP) -> None:
    given = task("F goal")
    bad_cases = {
        "out of range": [np.array([0, 1, 12])],
        "cannot go from state 0 to 8": [np.array([0, 8])],
        "initial distribution is 0": [np.array([4, 5])],
    }
    for message, trajectories in bad_cases.items():
        with pytest.raises(DemonstrationsError, match=message):
            infer_clauses(mdp, given, trajectories)
    wrong_action = Demonstrations((np.array([0, 1]),), (np.array([0, 0]),), (np.array([1]),))
    with pytest.raises(DemonstrationsError, match="under action 1"):
        infer_clauses(mdp, given, wrong_action)
    many_actions = Demonstrations((np.array([0, 3]),), (np.array([0, 0]),), (np.array([7]),))
    with pytest.raises(DemonstrationsError, match=r"action 7 is out of range \[0, 4\)"):
        infer_clauses(mdp, given, many_actions)
    with pytest.raises(DemonstrationsError, match="no demonstrations"):
        infer_clauses(mdp, given, [])


def test_bad_options_are_refused(mdp: FiniteMDP, demos: Demonstrations) -> None:
    given = task("F goal")
    for options in ({"max_clauses": 0}, {"tolerance": 1.0}, {"beam_width": 0}):
        with pytest.raises(ValueError):
            infer_clauses(mdp, given, demos, **options)


# --------------------------------------------------------------------------- properties


def reference_broken(
    given: spec.Task, refined: spec.Task, mdp: FiniteMDP, demos: Demonstrations
) -> int:
    """Demonstrations that break ``refined``, one trace at a time with ``DFA.run``."""
    broken = 0
    for states in demos.mdp_states:
        trace = [given.letter(mdp.labels[s]) for s in states]
        run = given.dfa.run(trace)[1:]  # the state after each position
        done = next((t for t, q in enumerate(run) if q in given.dfa.accepting), None)
        cut = trace if done is None else trace[: done + 1]
        final = refined.dfa.run(cut)[-1]
        if final in refined.dfa.traps or (done is not None and final not in refined.dfa.accepting):
            broken += 1
    return broken


@pytest.mark.slow
@settings(max_examples=8, deadline=None)
@given(
    cells=st.lists(st.integers(0, 8), min_size=2, max_size=2, unique=True).filter(
        lambda c: 0 not in c
    ),
    seed=st.integers(0, 10_000),
)
def test_every_refinement_is_a_refinement_with_its_evidence_recounted(
    cells: list[int], seed: int
) -> None:
    mdp = grid({divmod(cells[0], 3): "goal", divmod(cells[1], 3): "bad"})
    given_task = task("F goal")
    # a walker that does not know the task: its runs go on after the given task accepts
    product = automata.product(mdp, given_task).memoryless()
    uniform = np.full((product.num_states, product.num_actions), 0.25)
    demos = sample_demonstrations(product, uniform, 12, horizon=12, seed=seed)
    templates = {"safety": "G !$a", "precedence": "!$b U $a"}
    found = infer_clauses(
        mdp, given_task, demos, templates=templates, max_clauses=2, threshold=-np.inf,
        tolerance=0.9, rollouts=20, refit=2,
    )  # fmt: skip
    assume(found)  # (hypothesis fails the test if this rarely holds: no vacuous passes)
    ranks = [(r.evidence.only_absence, -r.score) for r in found]
    assert ranks == sorted(ranks)  # best first, only-absence evidence last
    for ref in found:
        assert includes(given_task.dfa, ref.task.dfa)  # only ever stronger
        assert ref.evidence.violated_by == reference_broken(given_task, ref.task, mdp, demos)
        assert ref.evidence.violated_by <= 0.9 * len(demos)
        assert ref.score == pytest.approx(ref.evidence.log_likelihood_gain - ref.evidence.prior)
        assert ref.evidence.only_absence == (ref.evidence.expected_violations < 1)


# --------------------------------------------------------------------------- the grid-world


@pytest.fixture(scope="module")
def gridworld() -> tuple[object, object, dict[str, spec.Task]]:
    from gridworld.experiments import Setting, World
    from gridworld.tasks import TASK_FILE

    world = World(Setting(progress=False), 0)
    return world, world.product("train").mdp, spec.load(TASK_FILE)


@pytest.mark.slow
def test_gridworld_incomplete_task_gets_never_ob_back(gridworld) -> None:
    world, mdp, tasks = gridworld
    found = infer_clauses(mdp, tasks["incomplete"], world.demos(20, 0))
    assert found[0].clauses == ("G !OB",)
    assert equivalent_on(mdp, found[0].task, tasks["complete_lenient"]) is None
    assert equivalent_on(mdp, found[0].task, tasks["complete"]) is not None  # strict order: no


@pytest.mark.slow
def test_gridworld_complete_task_gets_nothing(gridworld) -> None:
    world, mdp, tasks = gridworld
    assert infer_clauses(mdp, tasks["complete"], world.demos(20, 0)) == []


# --------------------------------------------------------------------------- search


def _toy_search(
    scores: dict[frozenset[str], float], bounds: dict[tuple[str, str], float], **options: int
) -> dict[frozenset[str], float]:
    """The beam search on clauses "a" to "d" whose conjunctions score as ``scores`` says
    (0 if not listed); ``bounds[(parent, clause)]`` ranks a conjunction under a parent
    (default: its score). Returns the score of every conjunction scored."""
    from irl.infer import _beam_search, _Node

    def screen(parent, clause):
        key = frozenset({*parent.clauses, clause})
        name = "".join(sorted(parent.clauses))
        return key, bounds.get((name, clause), scores.get(key, 0.0)), None

    def score(parent, clause, payload):
        key = frozenset({*parent.clauses, clause})
        return _Node(scores.get(key, 0.0), (*parent.clauses, clause), key, None, None)

    root = _Node(0.0, (), frozenset(), None, None)
    nodes = _beam_search(root, ["a", "b", "c", "d"], screen, score, **options)
    return {frozenset(node.clauses): node.score for node in nodes}


def test_a_conjunction_screened_out_under_one_parent_is_screened_under_the_next() -> None:
    """Under parent a, a & c and a & d rank above a & b and only two are refitted; under
    parent b, b & a ranks first. It must be scored there: being passed over under a says
    nothing of its rank under b (the search used to mark it seen and never score it)."""
    f = frozenset
    scores = {f("a"): 10.0, f("b"): 9.0, f("c"): 1.0, f("ab"): 30.0, f("ac"): 11.0}
    bounds = {("a", "c"): 12.0, ("a", "d"): 11.0, ("a", "b"): 5.0}  # a's β misjudges a & b
    found = _toy_search(scores, bounds, rounds=2, beam_width=2, refit=2)
    assert found[f("ab")] == 30.0
    assert max(found, key=found.__getitem__) == f("ab")


def test_a_conjunction_enters_the_beam_under_every_parent_it_beats() -> None:
    """a & b is scored under a (where it does not beat a's 40) and again judged under b
    (where it beats 9): it continues to the next round, where a & b & c is found."""
    f = frozenset
    scores = {f("a"): 40.0, f("b"): 9.0, f("ab"): 20.0, f("abc"): 50.0}
    found = _toy_search(scores, {}, rounds=3, beam_width=2, refit=3)
    assert found[f("abc")] == 50.0
    # each conjunction is scored once, whichever parent reaches it first
    assert len(found) == len(set(found))


@pytest.mark.slow
def test_score_clauses_gives_the_search_s_numbers_and_its_drops(
    mdp: FiniteMDP, demos: Demonstrations
) -> None:
    """A named conjunction is judged exactly as the search judges it: the same score and
    evidence for what the search returns, ``None`` where the search drops it."""
    from irl.infer import score_clauses

    given = task("F goal")
    found = infer_clauses(mdp, given, demos, max_clauses=1, threshold=-np.inf, rollouts=50)
    by_clause = {r.clauses: r for r in found}
    (safety,) = score_clauses(mdp, given, demos, ["G !bad"], rollouts=50)
    assert safety is not None
    assert safety.score == by_clause[("G !bad",)].score
    assert safety.evidence == by_clause[("G !bad",)].evidence
    # every demonstration ends on the goal without "bad" after it: all break the clause,
    # and what follows a dropped prefix is dropped too
    assert score_clauses(mdp, given, demos, ["G (goal -> F bad)", "G !bad"]) == [None, None]
    # a clause implied by the prefix before it adds nothing
    both = score_clauses(mdp, given, demos, ["G !bad", "!bad U goal"])
    assert both[0] is not None and both[1] is None
    with pytest.raises(ValueError, match="not a candidate clause"):
        score_clauses(mdp, given, demos, ["G !nothing"])


def test_screening_ranks_by_score_so_a_costlier_equal_clause_does_not_crowd_out(
    mdp: FiniteMDP, demos: Demonstrations
) -> None:
    """``!bad U goal`` and ``G !bad`` are the same task on this MDP (success absorbs at the
    goal), so they explain the demonstrations equally; ``G !bad`` is one node shorter. With
    one refit, the screen must pass the cheaper one, listed second, to the fit (ranking by
    the likelihood alone kept whichever came first)."""
    from irl.infer import score_clauses

    templates = {"precedence": "!$b U $a", "safety": "G !$a"}
    given = task("F goal")
    found = infer_clauses(
        mdp, given, demos, templates=templates, max_clauses=1, refit=1, rollouts=20
    )
    assert [r.clauses for r in found] == [("G !bad",)]
    costly, cheap = (
        score_clauses(mdp, given, demos, [c], templates=templates, rollouts=20)[0]
        for c in ("!bad U goal", "G !bad")
    )
    assert costly is not None and cheap is not None
    assert costly.evidence.log_likelihood_gain == pytest.approx(cheap.evidence.log_likelihood_gain)
    assert costly.evidence.prior > cheap.evidence.prior


def test_of_two_clauses_that_give_one_conjunction_the_cheaper_stands_for_it(
    mdp: FiniteMDP, demos: Demonstrations
) -> None:
    """Under ``F goal``, ``G !bad | G !goal`` and ``G !bad`` give the same conjunction
    (the task forbids never reaching the goal): the same likelihood, so the shorter clause
    must be the one reported (the search kept whichever template came first)."""
    templates = {"or": "G !$a | G !goal", "safety": "G !$a"}
    given = task("F goal")
    found = infer_clauses(
        mdp, given, demos, templates=templates, max_clauses=1, rollouts=20, threshold=-np.inf
    )
    best = {r.clauses for r in found if "bad" in r.clauses[0]}
    assert best == {("G !bad",)}


# --------------------------------------------------------------------------- progress


def test_the_progress_reward_written_out() -> None:
    """−β((1 − w) + w d) per step, 0 on success, −β((1 − w) + w (1 + max d))/(1 − γ) on
    failure; w = 0 is "reach acceptance" (−β, −β/(1 − γ))."""
    mdp = grid(LABELS)
    product = automata.product(mdp, task("F goal & G !bad"))
    stages = np.arange(product.num_states) % 3.0
    reward, terminal = reach_reward(product, 2.0, stages, 0.5)
    live = ~product.absorbing
    assert np.allclose(reward[live], (-2.0 * (0.5 + 0.5 * stages))[live, None])
    assert np.all(reward[~live] == 0)
    worst = -2.0 * (0.5 + 0.5 * 3.0) / (1 - mdp.gamma)
    assert np.allclose(terminal, np.where(product.failure, worst, 0.0))
    plain, plain_terminal = reach_reward(product, 2.0)
    same, same_terminal = reach_reward(product, 2.0, stages, 0.0)
    assert np.array_equal(plain, same) and np.array_equal(plain_terminal, same_terminal)
    with pytest.raises(ValueError, match="needs the stages"):
        reach_reward(product, 2.0, None, 0.5)
    for weight in (1.5, -0.5, float("nan")):  # a step would pay, or nothing be defined
        with pytest.raises(ValueError, match=r"must lie in \[0, 1\]"):
            reach_reward(product, 2.0, stages, weight)


def test_staged_dfa_keeps_the_language_and_counts_the_given_task_s_stages() -> None:
    from irl.ground_truth import distance_to_acceptance
    from irl.infer import _staged

    given = spec.compile("F(goal & F rare)", atoms=ATOMS, exclusive=True)
    refined = spec.compile("F(goal & F rare) & G !bad", atoms=ATOMS, exclusive=True)
    letters = [given.letter(frozenset(x)) for x in ((), ("goal",), ("bad",), ("rare",))]
    pair, stages = _staged(given.dfa, refined.dfa, letters)
    assert equivalent(pair, refined.dfa) is None
    distance = distance_to_acceptance(given.dfa)
    for trace in ([(), ("goal",), (), ("rare",)], [("rare",), ("goal",)], [("goal",), ("bad",)]):
        r, q = pair.initial, given.dfa.initial
        for label in trace:
            r = pair.step(r, given.letter(frozenset(label)))
            q = given.dfa.step(q, given.letter(frozenset(label)))
            expected = distance[q] if np.isfinite(distance[q]) else 0.0
            assert stages[r] == expected, (trace, label)


def test_with_progress_tasks_equal_on_the_mdp_get_equal_policies(mdp: FiniteMDP) -> None:
    """``G !bad`` and ``!bad U goal`` are the same task on the grid (success absorbs at
    the goal): planned on their staged DFAs they get the same policy on every MDP state
    in each stage, whatever their DFAs look like."""
    from irl.infer import _staged

    given = task("F goal")
    letters = [given.letter(lab) for lab in set(mdp.labels)]
    policies = []
    for text in ("F goal & G !bad", "F goal & !bad U goal"):
        refined = task(text)
        assert equivalent_on(mdp, refined, task("F goal & G !bad")) is None
        pair, by_state = _staged(given.dfa, refined.dfa, letters)
        product = automata.product(mdp, pair)
        reward, terminal = reach_reward(product, 3.0, by_state[product.states[:, 1]], 0.5)
        _, _, policy = soft_value_iteration(product, reward, terminal=terminal)
        live = ~product.absorbing
        # the policy at each live MDP state (one live product state per MDP state here)
        by_mdp = {int(s): policy[x] for x, s in enumerate(product.states[:, 0]) if live[x]}
        policies.append(by_mdp)
    assert policies[0].keys() == policies[1].keys()
    for s in policies[0]:
        assert np.allclose(policies[0][s], policies[1][s], atol=1e-9)
