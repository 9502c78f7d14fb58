"""The transfer suite: train on one layout, score on held-out layouts, for every learner.

For each family, each training layout ``i`` and each repetition ``r``, the expert's
demonstrations on layout ``i`` train every learner; each learned policy is then
scored on every held-out layout by :func:`irl.evaluation.score_policy` — exact L_φ,
success within the demonstrations' horizon, L_φ of the greedy policy, and the
expected steps to success. The expert is scored on the same layouts. A learner
*transfers* on a family when its mean success within the horizon is at least 0.9 ×
the expert's and no single (training layout, repetition) falls below 0.7 × the
expert's (:data:`MEAN_TARGET`, :data:`MIN_TARGET`).

Outputs (written atomically): ``results.json`` (every score, the configuration,
the commit and the command), ``results.md`` (one table per family) and
``transfer.png`` (success within the horizon per learner and family).
"""

from __future__ import annotations

import contextlib
import json
import sys
import time
from collections.abc import Callable, Iterator
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from automata.provenance import command_line, source_commit
from irl.evaluation import score_policy, success_within
from irl.ground_truth import expert_demonstrations, expert_policy
from transfer.families import families as build_families
from transfer.family import Family

__all__ = ["MEAN_TARGET", "MIN_TARGET", "SuiteConfig", "learner_names", "run_transfer"]

MEAN_TARGET = 0.9
"""A transferring learner's mean success within the horizon, as a fraction of the expert's."""
MIN_TARGET = 0.7
"""…and the least any single (training layout, repetition) may reach, as that fraction."""

EXPERT = "expert"
SCORES = ("within_horizon", "l_phi", "greedy_l_phi", "expected_steps")


def learner_names() -> list[str]:
    """Every learner the suite can run: TODIRL with its default reward, TODIRL with each
    other named reward model of :data:`irl.models.REWARD_MODELS`, memoryless MaxEnt IRL
    and memory-based behaviour cloning."""
    from irl import TODIRL
    from irl.models import REWARD_MODELS

    others = [f"todirl[{name}]" for name in REWARD_MODELS if name != TODIRL.default_model]
    return ["todirl", *others, "maxent", "bc"]


@dataclass(frozen=True)
class SuiteConfig:
    """What the suite runs.

    Attributes:
        families: family names (default all of :data:`transfer.families.FAMILIES`).
        learners: learner names (default :func:`learner_names`).
        train_layouts: how many training layouts each family trains on, in turn.
        repetitions: demonstration draws and learner seeds per training layout.
        test_layouts: held-out layouts per family.
        iterations: IRL gradient steps (None: the learners' defaults).
        bc_epochs: behaviour-cloning epochs.
        quick: the families' small versions (for the tests).
        progress: progress lines on stderr.
        jobs: families run side by side in this many worker processes (each on one
            thread); 1 runs them in this process.
    """

    families: tuple[str, ...] | None = None
    learners: tuple[str, ...] | None = None
    train_layouts: int = 3
    repetitions: int = 5
    test_layouts: int = 20
    iterations: int | None = None
    bc_epochs: int = 100
    quick: bool = False
    progress: bool = True
    jobs: int = 1

    @classmethod
    def quick_run(cls, **overrides: Any) -> SuiteConfig:
        """The ``--quick`` configuration: small families, one run each, few steps."""
        values: dict[str, Any] = {
            "train_layouts": 1,
            "repetitions": 1,
            "test_layouts": 3,
            "iterations": 20,
            "bc_epochs": 5,
            "quick": True,
        }
        values.update(overrides)
        return cls(**values)


def _make_learner(name: str, family: Family, seed: int) -> Any:
    """A fresh learner ``name`` (one of :func:`learner_names`, checked by the caller)."""
    import irl

    common: dict[str, Any] = {
        "gamma": family.gamma,
        "seed": seed,
        "progress": False,
        "eval_every": 0,
    }
    if name == "todirl":
        return irl.TODIRL(**common)
    if name.startswith("todirl[") and name.endswith("]"):
        return irl.TODIRL(name[len("todirl[") : -1], **common)
    if name == "maxent":
        return irl.MaxEntIRL(**common)
    return irl.BehaviourCloning(seed=seed, eval_every=0, progress=False)  # "bc": names are checked


def _fit(model: Any, name: str, product: Any, demos: Any, config: SuiteConfig) -> None:
    if name == "bc":
        model.fit(product, demos, epochs=config.bc_epochs)
    elif config.iterations is None:
        model.fit(product, demos)
    else:
        model.fit(product, demos, iterations=config.iterations)


def _summary(runs: list[list[dict[str, Any]]], expert_within: float) -> dict[str, Any]:
    """Means over the runs of the per-run means over the test layouts, and the verdict."""
    per_run: dict[str, list[float]] = {}
    for key in SCORES:
        values = []
        for run in runs:
            if key == "expected_steps":  # None: never (or not computable: lingers > 1e308)
                values.append(float(np.median([np.inf if s[key] is None else s[key] for s in run])))
            else:  # None: not computable (see _scores); the mean of the others
                known = [s[key] for s in run if s[key] is not None]
                values.append(float(np.mean(known)) if known else float("nan"))
        per_run[key] = values
    within = np.array(per_run["within_horizon"])
    ratio = within / expert_within if expert_within > 0 else np.full(within.size, np.nan)
    return {
        "mean": {k: float(np.mean(v)) for k, v in per_run.items()},
        "min": {k: float(np.min(v)) for k, v in per_run.items()},
        "per_run": per_run,
        "ratio_to_expert": {"mean": float(np.mean(ratio)), "min": float(np.min(ratio))},
        "transfers": bool(np.mean(ratio) >= MEAN_TARGET and np.min(ratio) >= MIN_TARGET),
    }


def _held_out(family: Family, config: SuiteConfig) -> tuple[list[Any], list[Any]]:
    """The training layouts and the held-out ones (the training layouts first: held-out
    draws that repeat one are skipped, so every unit of a family sees the same tests)."""
    trains = [family.train(i) for i in range(config.train_layouts)]
    return trains, [family.test(j) for j in range(config.test_layouts)]


def _scores(product: Any, policy: Any, horizon: int) -> dict[str, Any]:
    """:func:`irl.evaluation.score_policy` as JSON; where the exact solve cannot be done in
    float64 (a policy that lingers for more than 1e308 steps), success within the horizon
    (which needs no solve) with the other scores None and the reason under ``"error"``."""
    try:
        return score_policy(product, policy, horizon).to_json()
    except RuntimeError as err:
        return {
            "l_phi": None,
            "within_horizon": success_within(product, policy, horizon),
            "greedy_l_phi": None,
            "expected_steps": None,
            "horizon": int(horizon),
            "error": str(err),
        }


def _expert_scores(family: Family, tests: list[Any]) -> list[dict[str, Any]]:
    truth, horizon = family.truth, family.score_horizon
    return [
        score_policy(p, expert_policy(p, truth, gamma=family.gamma), horizon).to_json()
        for p in tests
    ]


@contextlib.contextmanager
def _charged(clock: list[float]) -> Iterator[None]:
    """Adds the block's wall and CPU seconds to ``clock`` (a [wall, cpu] pair)."""
    t0, cpu0 = time.perf_counter(), time.process_time()
    try:
        yield
    finally:
        clock[0] += time.perf_counter() - t0
        clock[1] += time.process_time() - cpu0


def _run_layout(
    group: list[Family],
    i: int,
    config: SuiteConfig,
    learners: list[str],
    say: Callable[[str], None],
) -> dict[str, dict[str, Any]]:
    """Every repetition of training layout ``i`` of a group of families that train alike
    (:attr:`Family.training`): demonstrations, every learner's fit (once for the group)
    and its scores on each family's held-out layouts (and the expert's, with layout 0).

    Returns one part per family, by name. Each part's CPU and wall times are its own
    scoring, layouts and expert; the fits count in the first family's."""
    first = group[0]
    held_out = {family.name: _held_out(family, config) for family in group}
    train = held_out[first.name][0][i]
    clock: dict[str, list[float]] = {family.name: [0.0, 0.0] for family in group}
    parts: dict[str, dict[str, Any]] = {}
    for family in group:
        tests = held_out[family.name][1]
        with _charged(clock[family.name]):
            expert = _expert_scores(family, tests) if i == 0 else None
        parts[family.name] = {
            "layout": i,
            "train_states": int(train.num_states),
            "test_states": [int(p.num_states) for p in tests],
            "expert": expert,
            "scores": {name: [] for name in learners},
            "fit_time": {name: [] for name in learners},
        }
    for r in range(config.repetitions):
        demos = expert_demonstrations(
            train,
            first.demos,
            seed=1000 * i + r,
            reward=first.truth,
            horizon=first.horizon,
            gamma=first.gamma,
        )
        for name in learners:
            start = time.perf_counter()
            with _charged(clock[first.name]):
                model = _make_learner(name, first, r)
                _fit(model, name, train, demos, config)
            seconds = time.perf_counter() - start
            for family in group:
                tests, horizon = held_out[family.name][1], family.score_horizon
                with _charged(clock[family.name]):
                    run = [_scores(p, model.policy(p), horizon) for p in tests]
                parts[family.name]["scores"][name].append(run)
                parts[family.name]["fit_time"][name].append(seconds)
                within = np.mean([s["within_horizon"] for s in run])
                say(
                    f"{family.name}: layout {i}, repetition {r}, {name}: "
                    f"success within {horizon} = {within:.3f}"
                )
    for family in group:
        parts[family.name]["time_s"], parts[family.name]["cpu_s"] = clock[family.name]
    return parts


def _family_result(
    family: Family, config: SuiteConfig, learners: list[str], parts: list[dict[str, Any]]
) -> dict[str, Any]:
    """One family's entry of ``results.json`` from its training layouts' parts."""
    parts = sorted(parts, key=lambda part: part["layout"])
    (expert_scores,) = [part["expert"] for part in parts if part["expert"] is not None]
    expert_within = float(np.mean([s["within_horizon"] for s in expert_scores]))
    runs = [
        {"train_layout": part["layout"], "repetition": r}
        for part in parts
        for r in range(config.repetitions)
    ]
    scores = {name: [run for part in parts for run in part["scores"][name]] for name in learners}
    fit_time = {name: [t for part in parts for t in part["fit_time"][name]] for name in learners}
    return {
        "description": family.description,
        "task": family.task_text,
        "horizon": family.horizon,
        "test_horizon": family.score_horizon,
        "demos": family.demos,
        "gamma": family.gamma,
        "beta": family.truth.beta,
        "size_transfer": family.size_transfer,
        "train_states": [part["train_states"] for part in parts],
        "test_states": parts[0]["test_states"],
        "runs": runs,
        "expert": {"per_test": expert_scores, "within_horizon": expert_within},
        "learners": {
            name: {
                "per_run": scores[name],
                "summary": _summary(scores[name], expert_within),
                "fit_time_s": float(np.mean(fit_time[name])),
            }
            for name in learners
        },
        # the units' own times (wall and CPU, layouts built included); the CPU time
        # does not depend on what else the machine runs
        "time_s": float(sum(part["time_s"] for part in parts)),
        "cpu_time_s": float(sum(part["cpu_s"] for part in parts)),
    }


def _layout_job(
    names: list[str], i: int, config: SuiteConfig, learners: list[str]
) -> dict[str, dict[str, Any]]:
    """One unit (a group of families that train alike, training layout ``i``) in a worker
    process, on one thread."""
    import torch

    torch.set_num_threads(1)
    group = build_families(names, quick=config.quick)
    return _run_layout(group, i, config, learners, _say(config))


def _say(config: SuiteConfig) -> Callable[[str], None]:
    def say(line: str) -> None:
        if config.progress:
            print(line, file=sys.stderr, flush=True)

    return say


def _write_partial(out: Path, data: dict[str, Any], names: list[str], start: float) -> None:
    """results.json after each family, so that a long run that stops keeps what it finished."""
    from gridworld.experiments import write_text

    data["wall_time_s"] = time.perf_counter() - start
    ordered = {**data, "families": {n: data["families"][n] for n in names if n in data["families"]}}
    write_text(out / "results.json", json.dumps(ordered, indent=1) + "\n")


@dataclass
class SuiteResult:
    """What :func:`run_transfer` wrote and found."""

    data: dict[str, Any]
    markdown: str
    files: list[Path] = field(default_factory=list)


def run_transfer(out: Path | str, config: SuiteConfig | None = None) -> SuiteResult:
    """Runs the suite and writes ``results.json``, ``results.md`` and ``transfer.png`` to ``out``.

    Args:
        out: the output folder (created; existing result files are replaced atomically).
        config: what to run (default :class:`SuiteConfig`: every family and learner).
    """
    from gridworld.experiments import write_text

    config = config or SuiteConfig()
    learners = list(config.learners) if config.learners else learner_names()
    unknown = [name for name in learners if name not in learner_names()]
    if unknown:
        raise ValueError(f"unknown learners {unknown}; expected some of {learner_names()}")
    fams = build_families(list(config.families) if config.families else None, quick=config.quick)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    data: dict[str, Any] = {
        "experiment": "transfer",
        "config": asdict(config),
        "learners": learners,
        "commit": source_commit(),
        "command": command_line(),
        "families": {},
        "targets": {"mean": MEAN_TARGET, "min": MIN_TARGET},
        "complete": False,
    }
    names = [family.name for family in fams]
    by_name = {family.name: family for family in fams}
    # families that train alike are fitted once (Family.training); the units are (such a
    # group, training layout), the size transfer (the largest products) first, so that
    # the workers stay busy to the end; a family is written when its last unit is in
    groups: dict[str, list[str]] = {}
    for family in sorted(fams, key=lambda f: not f.size_transfer):
        groups.setdefault(family.training or family.name, []).append(family.name)
    units = [(group, i) for group in groups.values() for i in range(config.train_layouts)]
    parts: dict[str, list[dict[str, Any]]] = {n: [] for n in names}

    def collect(found: dict[str, dict[str, Any]]) -> None:
        for n, part in found.items():
            parts[n].append(part)
            if len(parts[n]) == config.train_layouts:
                data["families"][n] = _family_result(by_name[n], config, learners, parts[n])
                _write_partial(out, data, names, start)

    if config.jobs > 1 and len(units) > 1:
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor, as_completed

        context = multiprocessing.get_context("spawn")  # no forked torch or BLAS state
        with ProcessPoolExecutor(min(config.jobs, len(units)), mp_context=context) as pool:
            futures = [pool.submit(_layout_job, group, i, config, learners) for group, i in units]
            try:
                for future in as_completed(futures):
                    collect(future.result())
            except BaseException:  # fail now, not after every queued unit has run
                pool.shutdown(wait=False, cancel_futures=True)
                raise
    else:  # in this process: each family's layouts are built once, for all its units
        for group, i in units:
            collect(_run_layout([by_name[n] for n in group], i, config, learners, _say(config)))
    data["families"] = {n: data["families"][n] for n in names}
    data["complete"] = True
    data["wall_time_s"] = time.perf_counter() - start
    data["cpu_time_s"] = sum(fam["cpu_time_s"] for fam in data["families"].values())
    from transfer.report import markdown, plot

    text = markdown(data)
    files = [
        write_text(out / "results.json", json.dumps(data, indent=1) + "\n"),
        write_text(out / "results.md", text + "\n"),
        plot(data, out / "transfer.png"),
    ]
    return SuiteResult(data=data, markdown=text, files=files)
