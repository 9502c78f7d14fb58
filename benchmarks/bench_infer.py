"""Clause inference on the seed's grid-world: is the right clause found, and how fast.

Checks (issue 13), each on the training grid with the β = 3 soft expert of the
complete task (``gridworld.experiments.World``), ``--reps`` demonstration seeds:

* ``incomplete``: from ``F(O1 & F(O2 & F O3))`` the top refinement is the complete
  task or its lenient reading on this MDP (``automata.ops.equivalent_on``);
* ``unordered``: from ``F O1 & F O2 & F O3 & G !OB`` the ordering comes back (the
  top refinement is the complete task on this MDP);
* ``complete``: with the complete task nothing scores above 0;
* ``slips``: demonstrations with 5 % random actions, the incomplete task, 50 and
  100 demonstrations: the top refinement is still right.

Recovery (``--only recovery``): ``--cases`` random cases (:func:`random_case`): a
random grid (seed 20 000 + i, not a test grid of Figs. 6 and 7), a random strict
order of 2 or 3 objects with "never OB", the safety clause or the ordering
dropped; 20 and 50 demonstrations of the β = 3 stage-cost expert of the true task.
Where the top refinement is not right, the line adds the demonstrations' evidence for
the true task over it under an exact model of the demonstrator (the log-likelihood
ratio of the stage-cost experts of the two tasks, :func:`_expert_log_likelihood`): what
any score could find in them, against the prior's charge for the missing clauses.

DoorKey (``--only doorkey``): ``--layouts`` MiniGrid DoorKey-8x8 layouts built as
the transfer suite builds them; from the suite's task, is "do not go near the door
before you carry the key" inferred (β = 5 stage-cost expert, 20 and 50 demos)?

Fig. 7's evidence (``--only fig7``): on Fig. 7's own demonstrations (``World.demos``,
``--reps`` repetitions of 20, 50, 100 and 200), what is inferred from the incomplete
task, and each ordering clause of the strict reading added to the lenient one
(``G !OB``): its likelihood gain and prior charge (``irl.infer.score_clauses``, the
threshold is 0), against the evidence the demonstrations hold for it, the
log-likelihood ratio under the true demonstrator (the β = 3 stage-cost expert of each
task, :func:`_expert_log_likelihood`) — the Bayes factor an exact model of the
demonstrator would give.

Speed: CPU seconds of one thread (``time.process_time``) of one inference
(incomplete task, 20 demonstrations) against the number of atoms (tasks over 2, 3
and 4 of the grid's atoms, the others ignored) and of candidate clauses (subsets
of the built-in templates over the 4 atoms). Target: ≈ 100 candidates over 4
atoms in ≤ 60 s on one core.

Run: ``python -m benchmarks infer`` or ``python benchmarks/bench_infer.py --reps 3``.
"""

from __future__ import annotations

import argparse
import os
import time
from typing import Any

os.environ.setdefault("OMP_NUM_THREADS", "1")

INCOMPLETE = "F(O1 & F(O2 & F O3))"
UNORDERED = "F O1 & F O2 & F O3 & G !OB"


def _setup() -> tuple[Any, Any, dict[str, Any]]:
    import torch

    import spec
    from gridworld.experiments import Setting, World

    torch.set_num_threads(1)
    world = World(Setting(progress=False), 0)
    mdp = world.product("train").mdp
    header = "exclusive atoms O1 O2 O3 OB\nignore DB\n"
    text = (
        header
        + f"task incomplete = {INCOMPLETE}\ntask unordered = {UNORDERED}\n"
        + "task complete = (!O2 & !O3 & !OB) U (O1 & ((!O3 & !OB) U (O2 & (!OB U O3))))\n"
        + "task lenient = !OB U (O1 & (!OB U (O2 & (!OB U O3))))\n"
    )
    return world, mdp, spec.loads(text)


def _slipped(world: Any, n: int, seed: int, slip: float) -> Any:
    """Demonstrations of the expert taking a uniformly random action with probability slip."""
    from irl.demos import sample_demonstrations
    from irl.ground_truth import expert_policy

    product = world.product("train")
    policy = expert_policy(product, world.setting.reward())
    mixed = (1 - slip) * policy + slip / policy.shape[1]
    return sample_demonstrations(product, mixed, n, horizon=world.setting.horizon, seed=seed)


def _infer(mdp: Any, task: Any, demos: Any, **options: Any) -> tuple[list[Any], float]:
    from irl.infer import infer_clauses

    start = time.process_time()
    found = infer_clauses(mdp, task, demos, **options)
    return found, time.process_time() - start


def _verdict(mdp: Any, found: list[Any], targets: list[Any], lenient: Any | None = None) -> str:
    """RIGHT, BETWEEN, PART, WRONG or "nothing proposed", and the top refinement's numbers.

    ``targets[0]`` is the true task. RIGHT: the top refinement is one of ``targets`` on
    this MDP (``equivalent_on``). Otherwise, comparing the languages with success
    absorbing: BETWEEN: the true task implies it and it implies ``lenient`` (every clause
    of the lenient reading and a part of the rest); PART: the true task implies it;
    WRONG: it claims something the true task does not.
    """
    from automata.ops import equivalent_on, includes
    from gridworld.fig7_inferred import _success_absorbs

    if not found:
        return "nothing proposed"
    top = found[0]
    mine = _success_absorbs(top.task).dfa
    if any(equivalent_on(mdp, top.task, t) is None for t in targets):
        verdict = "RIGHT"
    elif includes(mine, _success_absorbs(targets[0]).dfa):
        weaker = lenient is not None and includes(_success_absorbs(lenient).dfa, mine)
        verdict = "BETWEEN" if weaker else "PART"
    else:
        verdict = "WRONG"
    e = top.evidence
    return (
        f"{verdict}  top: {' & '.join(top.clauses)}  score {top.score:.1f} "
        f"(gain {e.log_likelihood_gain:.1f}, prior {e.prior:.1f}, broken {e.violated_by}, "
        f"expected {e.expected_violations:.1f})"
    )


def checks(reps: int) -> None:
    world, mdp, tasks = _setup()
    targets = [tasks["complete"], tasks["lenient"]]
    print("check        n  rep  s/run  result")
    for n in (20, 50):
        for rep in range(reps):
            demos = world.demos(n, rep)
            found, secs = _infer(mdp, tasks["incomplete"], demos)
            print(f"incomplete {n:>3} {rep:>4} {secs:6.1f}  {_verdict(mdp, found, targets)}")
    for rep in range(reps):
        demos = world.demos(20, rep)
        found, secs = _infer(mdp, tasks["unordered"], demos)
        print(
            f"unordered  {20:>3} {rep:>4} {secs:6.1f}  {_verdict(mdp, found, [tasks['complete']])}"
        )
        found, secs = _infer(mdp, tasks["complete"], demos)
        best = f"{found[0].score:.1f}" if found else "-"
        print(f"complete   {20:>3} {rep:>4} {secs:6.1f}  {len(found)} above 0 (best {best})")
    for n in (50, 100):
        for rep in range(reps):
            demos = _slipped(world, n, 2000 + rep, 0.05)
            found, secs = _infer(mdp, tasks["incomplete"], demos)
            print(f"slips 5%  {n:>4} {rep:>4} {secs:6.1f}  {_verdict(mdp, found, targets)}")


def _expert_log_likelihood(mdp: Any, task: Any, demos: Any, beta: float = 3.0) -> float:
    """log p(D | the β stage-cost soft expert of ``task``): the demonstrations' actions."""
    import numpy as np

    import automata
    from gridworld.evaluation import relabel_demonstrations
    from irl.ground_truth import StageCostReward, expert_policy

    product = automata.product(mdp, task)
    counts = relabel_demonstrations(demos, mdp, task).counts(product)
    policy = expert_policy(product, StageCostReward(beta))
    taken = counts > 0
    return float((counts[taken] * np.log(policy[taken])).sum())


def _chances(mdp: Any, demos: Any, order: tuple[str, ...] = ("O1", "O2", "O3")) -> list[int]:
    """Per object after the first: the demonstration steps, before its turn, taken from a
    cell one move away from it — the chances to reach it early that the expert passed up."""
    transitions = mdp.transitions.tocsr()
    A = mdp.num_actions
    near = [0] * (len(order) - 1)
    for states in demos.mdp_states:
        stage = 0
        for s in states[:-1]:
            if stage < len(order) and order[stage] in mdp.labels[s]:
                stage += 1
            if stage == len(order):
                break
            ahead = transitions[int(s) * A : int(s) * A + A].indices
            for k in range(max(stage, 0) + 1, len(order)):
                if any(order[k] in mdp.labels[t] for t in ahead):
                    near[k - 1] += 1
    return near


def fig7_evidence(reps: int, counts: tuple[int, ...] = (20, 50, 100, 200)) -> None:
    """Why Fig. 7's inferred row learns the lenient reading: the evidence for the strict one."""
    import spec
    from irl.infer import score_clauses

    world, mdp, tasks = _setup()
    lenient = f"{INCOMPLETE} & G !OB"
    header = "exclusive atoms O1 O2 O3 OB\nignore DB\n"
    orders = {"!O2 U O1": "!O2 U O1", "!O3 U O2": "!O3 U O2", "both": "!O2 U O1 & !O3 U O2"}
    truth = spec.loads(
        header
        + f"task lenient = {lenient}\n"
        + "".join(f"task t{i} = {lenient} & {o}\n" for i, o in enumerate(orders.values()))
    )
    print(
        "\nFig. 7 demos  rep  s/run  inferred (score)  |  added to G !OB: gain - charge = score"
        " (exact-model evidence)"
    )
    for n in counts:
        for rep in range(reps):
            demos = world.demos(n, rep)
            found, secs = _infer(mdp, tasks["incomplete"], demos)
            top = f"{' & '.join(found[0].clauses)} ({found[0].score:.1f})" if found else "nothing"
            near = _chances(mdp, demos)
            base = _expert_log_likelihood(mdp, truth["lenient"], demos)
            parts = []
            for i, (name, text) in enumerate(orders.items()):
                clauses = ["G !OB", *text.split(" & ")]
                scored = score_clauses(mdp, tasks["incomplete"], demos, clauses)
                first, last = scored[0], scored[-1]
                exact = _expert_log_likelihood(mdp, truth[f"t{i}"], demos) - base
                if first is None or last is None:
                    parts.append(f"{name}: dropped (exact {exact:.2f})")
                    continue
                gain = last.evidence.log_likelihood_gain - first.evidence.log_likelihood_gain
                charge = last.evidence.prior - first.evidence.prior
                parts.append(
                    f"{name}: {gain:.2f} - {charge:.2f} = {gain - charge:.2f} (exact {exact:.2f})"
                )
            print(
                f"{n:>12} {rep:>4} {secs:6.1f}  {top}  |  "
                + "; ".join(parts)
                + f"  |  steps next to O2 before O1: {near[0]}, to O3 before O2: {near[1]}",
                flush=True,
            )


def random_case(i: int) -> dict[str, Any]:
    """Case i of the recovery rate: a random grid, a random ordering task, a dropped clause.

    Grid ``random_test_grid(20_000 + i)``; the true task visits 2 or 3 of the objects
    in a random strict order and never reaches OB; case i drops the safety clause when
    i is even (the given task is ``F(a & F(b & ...))``) and the ordering when i is odd
    (``F a & F b & ... & G !OB``).
    """
    import numpy as np

    import spec

    rng = np.random.default_rng(30_000 + i)
    order = [str(o) for o in rng.permutation(["O1", "O2", "O3"])[: int(rng.integers(2, 4))]]

    def strict(rest: list[str]) -> str:  # (!b & !c & !OB) U (a & ((!c & !OB) U (b & ...)))
        guard = " & ".join([f"!{o}" for o in rest[1:]] + ["!OB"])
        return f"({guard}) U " + (f"({rest[0]} & ({strict(rest[1:])}))" if rest[1:] else rest[0])

    def lenient(rest: list[str]) -> str:  # !OB U (a & (!OB U (b & ...)))
        return "!OB U " + (f"({rest[0]} & ({lenient(rest[1:])}))" if rest[1:] else rest[0])

    def eventually(rest: list[str]) -> str:  # F(a & F(b & ...))
        return f"F({rest[0]} & {eventually(rest[1:])})" if rest[1:] else f"F {rest[0]}"

    dropped = "safety" if i % 2 == 0 else "ordering"
    given = (
        eventually(order)
        if dropped == "safety"
        else " & ".join(f"F {o}" for o in order) + " & G !OB"
    )
    text = (
        "exclusive atoms O1 O2 O3 OB\nignore DB\n"
        f"task truth = {strict(order)}\ntask given = {given}\ntask lenient = {lenient(order)}\n"
    )
    return {"order": order, "dropped": dropped, "tasks": spec.loads(text)}


def recovery(cases: int, counts: tuple[int, ...] = (20, 50)) -> None:
    """Recovery rate over ``cases`` random grids × tasks × dropped clauses (:func:`random_case`)."""
    import automata
    from gridworld.layouts import random_test_grid
    from irl.ground_truth import StageCostReward, expert_demonstrations

    world, _, _ = _setup()
    print("\ncase  order     dropped   demos  s/run  result")
    tally: dict[tuple[int, str], dict[str, int]] = {}
    invented = 0
    for i in range(cases):
        case = random_case(i)
        tasks = case["tasks"]
        mdp = random_test_grid(20_000 + i).to_mdp(3, gamma=world.setting.gamma)
        product = automata.product(mdp, tasks["truth"])
        lenient = tasks["lenient"] if case["dropped"] == "safety" else None
        targets = [tasks["truth"]] + ([lenient] if lenient is not None else [])
        for n in counts:
            demos = expert_demonstrations(product, n, seed=i, reward=StageCostReward(3.0))
            found, secs = _infer(mdp, tasks["given"], demos)
            verdict = _verdict(mdp, found, targets, lenient)
            key = verdict.split()[0] if found else "NOTHING"
            if key != "RIGHT":  # how much the demonstrations say for the truth over the answer
                answer = found[0].task if found else tasks["given"]
                exact = _expert_log_likelihood(mdp, tasks["truth"], demos) - (
                    _expert_log_likelihood(mdp, answer, demos)
                )
                verdict += f"  exact-model evidence for the truth over it: {exact:.1f}"
            counter = tally.setdefault((n, case["dropped"]), {})
            counter[key] = counter.get(key, 0) + 1
            order = "<".join(case["order"])
            print(f"{i:>4}  {order:<9} {case['dropped']:<9} {n:>5} {secs:6.1f}  {verdict}")
        found, _ = _infer(mdp, tasks["truth"], demos)
        invented += bool(found)
        if found:
            print(f"{i:>4}  the true task itself, {n} demos: {found[0].clauses} above 0")
    for (n, dropped), counter in sorted(tally.items()):
        total = sum(counter.values())
        parts = ", ".join(f"{k} {v}" for k, v in sorted(counter.items()))
        print(f"{n} demos, {dropped} dropped ({total} cases): {parts}")
    print(f"the true task itself ({counts[-1]} demos): something above 0 in {invented}/{cases}")


DOORKEY_GIVEN = "F(carrying_key & F(door_open & F at_goal))"
"""The transfer suite's DoorKey task (``transfer.families.DOORKEY_TASK``)."""
DOORKEY_CLAUSE = "!next_to_door U carrying_key"
"""The dropped clause: do not go near the door before you carry the key."""


def doorkey_case(seed: int, size: int = 8) -> tuple[Any, dict[str, Any]]:
    """A DoorKey layout as the transfer suite builds it, and the DoorKey tasks.

    The MDP: ``DoorKeyEnv(size)`` enumerated with the layout ``seed``, start states
    uniform over the agent's room and directions, actions without "drop"
    (``transfer.families``), atoms ``carrying_key door_open next_to_door at_goal``.
    Tasks: ``given`` (the suite's), ``truth`` (with :data:`DOORKEY_CLAUSE`) and
    ``literal`` (with "no door open before the key", which the locked door already
    forces on every layout).
    """
    import minigrid.envs

    import spec
    from automata.minigrid import enumerate_minigrid

    atoms = ("carrying_key", "door_open", "next_to_door", "at_goal")
    env = minigrid.envs.DoorKeyEnv(size=size)
    mdp = enumerate_minigrid(
        env, labels=atoms, view=7, start="room", seed=seed, gamma=0.95, actions=(0, 1, 2, 3, 5)
    )
    text = (
        f"atoms {' '.join(atoms)}\ntask given = {DOORKEY_GIVEN}\n"
        f"task truth = {DOORKEY_GIVEN} & {DOORKEY_CLAUSE}\n"
        f"task literal = {DOORKEY_GIVEN} & !door_open U carrying_key\n"
    )
    return mdp, spec.loads(text)


def doorkey(layouts: int, counts: tuple[int, ...] = (20, 50)) -> None:
    """DoorKey-8x8: from the suite's task, is ``!next_to_door U carrying_key`` inferred?"""
    import automata
    from automata.ops import equivalent_on
    from irl.ground_truth import StageCostReward, expert_demonstrations

    print("\nDoorKey-8x8 layout  states  demos  s/run  result")
    tally: dict[int, dict[str, int]] = {n: {} for n in counts}
    for seed in range(layouts):
        mdp, tasks = doorkey_case(seed)
        forced = equivalent_on(mdp, tasks["given"], tasks["literal"]) is None
        product = automata.product(mdp, tasks["truth"])
        for n in counts:
            demos = expert_demonstrations(product, n, seed=seed, reward=StageCostReward(5.0))
            found, secs = _infer(mdp, tasks["given"], demos)
            verdict = _verdict(mdp, found, [tasks["truth"]])
            key = verdict.split()[0] if found else "NOTHING"
            if key != "RIGHT":
                exact = _expert_log_likelihood(mdp, tasks["truth"], demos, 5.0) - (
                    _expert_log_likelihood(
                        mdp, found[0].task if found else tasks["given"], demos, 5.0
                    )
                )
                verdict += f"  exact-model evidence for the truth over it: {exact:.1f}"
            tally[n][key] = tally[n].get(key, 0) + 1
            print(
                f"{seed:>18}  {mdp.num_states:>6}  {n:>5} {secs:6.1f}  {verdict}"
                + ("" if forced else "  (the locked door does not force the literal clause!)")
            )
    for n, counter in tally.items():
        parts = ", ".join(f"{k} {v}" for k, v in sorted(counter.items()))
        print(f"DoorKey, {n} demos ({layouts} layouts): {parts}")


def speed() -> None:
    import spec
    from irl.infer import TEMPLATES, candidate_clauses

    world, mdp, tasks = _setup()
    demos = world.demos(20, 0)
    print("\natoms  candidates  CPU s")
    for atoms in (("O1", "OB"), ("O1", "O2", "OB"), ("O1", "O2", "O3", "OB")):
        ignored = " ".join(a for a in ("O1", "O2", "O3", "OB", "DB") if a not in atoms)
        goal = {2: "F O1", 3: "F(O1 & F O2)", 4: INCOMPLETE}[len(atoms)]
        text = f"exclusive atoms {' '.join(atoms)}\nignore {ignored}\ntask t = {goal}\n"
        task = spec.loads(text)["t"]
        count = len(candidate_clauses(task))
        _, secs = _infer(mdp, task, demos)
        print(f"{len(atoms):>5}  {count:>10}  {secs:5.1f}")
    names = list(TEMPLATES)
    extra = {  # more Declare patterns, as user templates
        "chain response": "G($a -> X $b)",
        "not chain succession": "G($a -> X !$b)",
        "chain precedence": "G(X $b -> $a)",
        "succession": "(!$b W $a) & G($a -> F $b)",
    }
    for k in (2, 5, len(names), len(names) + len(extra)):
        chosen = {name: {**TEMPLATES, **extra}[name] for name in [*names, *extra][:k]}
        count = len(candidate_clauses(tasks["incomplete"], chosen))
        _, secs = _infer(mdp, tasks["incomplete"], demos, templates=chosen)
        print(f"{4:>5}  {count:>10}  {secs:5.1f}   ({k} templates)")


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--reps", type=int, default=2, help="demonstration seeds per check")
    parser.add_argument("--cases", type=int, default=20, help="random cases for the recovery rate")
    parser.add_argument("--layouts", type=int, default=10, help="DoorKey layouts")
    parser.add_argument(
        "--only", choices=["checks", "recovery", "doorkey", "fig7", "speed"], default=None
    )
    args, _ = parser.parse_known_args(argv)  # python -m benchmarks infer passes "infer"
    if args.only in (None, "checks"):
        checks(args.reps)
    if args.only in (None, "recovery"):
        recovery(args.cases)
    if args.only in (None, "doorkey"):
        doorkey(args.layouts)
    if args.only in (None, "fig7"):
        fig7_evidence(args.reps)
    if args.only in (None, "speed"):
        speed()


if __name__ == "__main__":
    main()
