"""Infer the clauses a task leaves out, from the demonstrations (docs/inference.md).

A user's task is often incomplete in the way the seed's Fig. 7b shows: the
constraint that "goes without saying" (never step on an obstacle) is the one
nobody writes. The demonstrations often say it. :func:`infer_clauses` proposes
clauses over the task's atoms from templates (safety, precedence, response,
existence, absence after, Declare patterns, or the user's own), keeps those no
demonstration contradicts and that change the task on this MDP, and ranks the
refined tasks ``task & clause & ...`` by

    score = max_β,ε,w log p(D | refined, β, ε, w) − max_β,ε,w log p(D | task, β, ε, w) − C,

the demonstrations' log-likelihood under the maximum-entropy policy of the
reward "reach acceptance", paid also by the given task's stages with weight w
(:func:`reach_reward`), of each task, its temperature β, the progress weight w
and the demonstrators' slip rate ε fitted by maximum likelihood,
less the prior log odds of the added clauses against none (:func:`prior_charge`:
a description-length prior normalised over the candidate clauses, and log 2 per
added clause). A score above 0 says the posterior odds favour the refinement. A
beam search adds one clause per round, up to ``max_clauses``.
"""

from __future__ import annotations

import dataclasses
import math
import re
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from itertools import permutations
from typing import Any

import numpy as np

from automata.errors import SpecError
from automata.ops import equivalent_on, includes, intersection, is_empty
from irl.demos import Demonstrations, DemonstrationsError, sample_demonstrations
from irl.solvers import soft_value_iteration

__all__ = [
    "TEMPLATES",
    "Clause",
    "Evidence",
    "Refinement",
    "candidate_clauses",
    "infer_clauses",
    "prior_charge",
    "reach_reward",
    "score_clauses",
]

TEMPLATES: Mapping[str, str] = {
    "safety": "G !$a",
    "exclusion": "G($a -> !$b)",
    "precedence": "!$b U $a",
    "weak precedence": "!$b W $a",
    "response": "G($a -> F $b)",
    "existence": "F $a",
    "absence after": "G($a -> X G !$b)",
    "responded existence": "F $a -> F $b",
    "not coexistence": "!(F $a & F $b)",
}
"""The built-in templates: name -> text in the task language with placeholders ``$a``, ``$b``."""

PLACEHOLDERS: tuple[str, ...] = ("a", "b", "c")
"""The placeholder names a template may use (written ``$a``, ``$b``, ``$c``); each is
filled with a distinct atom of the task."""

OPERATORS = 12
"""Symbols besides the atoms a clause is written with: ! & | -> <-> X WX F G U R W."""

BETAS: tuple[float, ...] = (0.3, 1.0, 3.0, 10.0, 30.0, 100.0, 300.0)
"""The coarse grid of inverse temperatures the β fit starts from (then golden section)."""

SLIPS: tuple[float, ...] = (1e-4, 1e-3, 0.01, 0.03, 0.1, 0.3)
"""The slip rates ε tried: π_ε = (1 − ε)·π + ε/A (a demonstrator's random actions)."""

PROGRESS: tuple[float, ...] = (0.0, 0.5, 0.9)
"""The progress weights w tried (:func:`reach_reward`): 0 plans for acceptance only; w > 0
is also paid by the given task's stages still to go, a demonstrator who works stage by
stage (docs/inference.md, "The score")."""

_PLACEHOLDER = re.compile(r"\$([A-Za-z_][A-Za-z0-9_]*)")


# --------------------------------------------------------------------------- results


@dataclass(frozen=True, slots=True)
class Clause:
    """One candidate clause: a template filled with atoms.

    Attributes:
        text: the clause in the task language, e.g. ``"G !OB"``.
        template: the template's name (``"safety"``, or ``"user 1"`` for the first
            user template).
        formula: its syntax tree (``spec.ast``).
        dfa: its minimal DFA over the task's alphabet.
        size: the number of nodes of its syntax tree (what the prior charges).
    """

    text: str
    template: str
    formula: Any
    dfa: Any
    size: int


@dataclass(frozen=True, slots=True)
class Evidence:
    """Why a refinement is proposed.

    Attributes:
        log_likelihood_gain: ``log p(D | refined) − log p(D | task)``, both maximised over β, ε.
        prior: the prior's charge for the added clauses, :func:`prior_charge` (nats).
        violated_by: demonstrations that break the refinement (allowed up to ``tolerance``).
        expected_violations: how many of the ``len(D)`` demonstrations the given task's fitted
            policy would have made break it (estimated from ``rollouts`` of that policy).
        only_absence: fewer than one such violation was to be expected — the demonstrations
            never breaking the clause is no surprise (e.g. an atom they could hardly reach),
            so it is not evidence for it.
        beta: the refined task's fitted inverse temperature.
        slip: the refined task's fitted slip rate ε.
        progress: the refined task's fitted progress weight (:data:`PROGRESS`).
    """

    log_likelihood_gain: float
    prior: float
    violated_by: int
    expected_violations: float
    only_absence: bool
    beta: float
    slip: float
    progress: float = 0.0


@dataclass(frozen=True, slots=True)
class Refinement:
    """A refined task: the given task and the added clauses.

    Attributes:
        task: the compiled ``spec.Task`` of ``formula`` (same atoms, alphabet, labeling).
        formula: its text in the task language.
        clauses: the added clauses' texts, in the order they were added.
        score: ``evidence.log_likelihood_gain − evidence.prior`` (nats; > 0 favours it).
        evidence: the numbers behind the score.
    """

    task: Any
    formula: str
    clauses: tuple[str, ...]
    score: float
    evidence: Evidence


# --------------------------------------------------------------------------- candidates


def _rename(node: Any, names: Mapping[str, str]) -> Any:
    """The syntax tree with its atoms renamed by ``names`` (others kept)."""
    from spec import ast

    if isinstance(node, ast.Atom):
        return ast.Atom(names.get(node.name, node.name))
    if not dataclasses.is_dataclass(node) or isinstance(node, type):
        return node
    changes = {}
    for f in dataclasses.fields(node):
        value = getattr(node, f.name)
        if dataclasses.is_dataclass(value):
            changes[f.name] = _rename(value, names)
        elif isinstance(value, tuple):
            changes[f.name] = tuple(_rename(v, names) for v in value)
    return dataclasses.replace(node, **changes)


def _parse_template(text: str, atoms: tuple[str, ...], where: str) -> tuple[Any, tuple[str, ...]]:
    """Parse a template; its placeholders stand as atoms ``_a``, ``_b`` (same columns).

    Returns:
        ``(syntax tree, placeholder atoms used, in order of appearance)``.

    Raises:
        SpecError: an unknown placeholder, an unknown atom or a syntax error, located in
            the template's text.
    """
    from spec.parse import parse

    if not isinstance(text, str):
        raise SpecError(f"{where}: a template is text, not {type(text).__name__}")
    lines = text.splitlines() or [""]
    for match in _PLACEHOLDER.finditer(text):
        if match.group(1) not in PLACEHOLDERS:
            line = text.count("\n", 0, match.start()) + 1
            column = match.start() - (text.rfind("\n", 0, match.start()) + 1) + 1
            raise SpecError(
                f"unknown placeholder ${match.group(1)}; a template uses "
                + ", ".join(f"${p}" for p in PLACEHOLDERS),
                file=where,
                line=line,
                column=column,
                source_line=lines[line - 1],
            )
    slots = tuple(dict.fromkeys("_" + m.group(1) for m in _PLACEHOLDER.finditer(text)))
    if not slots:
        raise SpecError(f"{where}: the template {text!r} has no placeholder ($a, $b, $c)")
    clash = [s for s in slots if s in atoms]
    if clash:
        raise SpecError(f"{where}: the task has an atom {clash[0]!r}, which a placeholder needs")
    try:
        tree = parse(_PLACEHOLDER.sub(r"_\1", text), atoms=atoms + slots)
    except SpecError as err:
        shown = lines[err.line - 1] if err.line and err.line <= len(lines) else err.source_line
        raise SpecError(
            err.message, file=where, line=err.line, column=err.column, source_line=shown
        ) from None
    return tree, slots


def candidate_clauses(
    task: Any, templates: Mapping[str, str] | Iterable[str] | None = None
) -> list[Clause]:
    """Every template filled with distinct atoms of the task, one clause per distinct language.

    Args:
        task: a ``spec.Task``.
        templates: name -> template text, or a list of texts (named ``user 1``, ``user 2``,
            ...); ``None`` takes :data:`TEMPLATES`. Placeholders are ``$a``, ``$b``, ``$c``;
            a template may name the task's atoms too (``G($a -> !OB)``).

    Returns:
        The clauses, in template order, without those the task already implies
        (``automata.ops.includes``), those that contradict it, and repeats of a language.

    Raises:
        SpecError: an unknown placeholder or atom, or a syntax error, located in the template.
    """
    from spec import ast
    from spec.compile import compile_formula

    if templates is None:
        templates = TEMPLATES
    if not isinstance(templates, Mapping):
        templates = {f"user {i}": t for i, t in enumerate(templates, start=1)}
    atoms = tuple(task.atoms)
    seen: set[tuple[Any, Any]] = set()
    clauses = []
    for name, text in templates.items():
        tree, slots = _parse_template(text, atoms, f"template {name!r}")
        for chosen in permutations(atoms, len(slots)):
            formula = _rename(tree, dict(zip(slots, chosen, strict=True)))
            dfa = compile_formula(formula, atoms, task.exclusive, describe=False)
            key = (dfa.edges, dfa.accepting)
            if key in seen or includes(dfa, task.dfa) or is_empty(intersection(dfa, task.dfa)):
                continue
            seen.add(key)
            size = ast.tree_size(formula)
            clauses.append(Clause(ast.to_string(formula), name, formula, dfa, size))
    return clauses


def prior_charge(added: Sequence[Clause], candidates: Sequence[Clause], weight: float) -> float:
    """Minus the prior log odds of ``task ∧ added`` against the given task (nats).

    The prior over refinements (docs/inference.md, "The prior"): the number k of
    added clauses is geometric, P(k) = 2^−(k+1), so each added clause halves the
    odds; each clause is drawn from the candidate set C with probability
    q(c) = e^(−weight·|c|) / Z, Z = Σ_{c' ∈ C} e^(−weight·|c'|) — a description-length
    prior (``weight`` nats per syntax-tree node) normalised over the clauses that
    were actually compared, so that the odds are those of a proper prior.

    Returns:
        ``Σ_i (weight·|c_i| + log Z) + k·log 2`` (at least ``k·log 2``).

    Raises:
        ValueError: an added clause that is not a candidate.
    """
    sizes = np.array([c.size for c in candidates], dtype=np.float64)
    if any(c not in candidates for c in added):
        raise ValueError("every added clause must be one of the candidates")
    log_z = float(np.logaddexp.reduce(-weight * sizes))
    return sum(weight * c.size + log_z + math.log(2) for c in added)


# --------------------------------------------------------------------------- demonstrations


@dataclass(frozen=True, slots=True)
class _Trajectories:
    """MDP state trajectories, padded: what every candidate is scored on.

    Attributes:
        states: (n, T+1) int64 MDP states, padded with the last state.
        lengths: (n,) number of states of each trajectory.
        weights: per trajectory, (T_i, A) float64: ``w[t, a]`` is 1 for the action taken
            (or, for state-only trajectories, ``P(s_t+1 | s_t, a)``); the likelihood of
            step t is ``Σ_a π(a | x_t) w[t, a]``.
    """

    states: np.ndarray
    lengths: np.ndarray
    weights: tuple[np.ndarray, ...]


def _trajectories(mdp: Any, demos: Any) -> _Trajectories:
    """Validate demonstrations against the MDP and pad them.

    Raises:
        DemonstrationsError: a state or action out of range, lengths that disagree, or a
            step the MDP cannot take (the demonstrations belong to another MDP).
    """
    S, A = mdp.num_states, mdp.num_actions
    runs: list[tuple[np.ndarray, np.ndarray | None]]
    if isinstance(demos, Demonstrations):
        runs = [
            (np.asarray(s), np.asarray(a))
            for s, a in zip(demos.mdp_states, demos.actions, strict=True)
        ]
    else:
        runs = [(np.asarray(s), None) for s in demos]
    if not runs:
        raise DemonstrationsError("no demonstrations to infer from")
    matrix = mdp.transitions.tocsr()
    weights = []
    for i, (s, a) in enumerate(runs):
        if s.ndim != 1 or s.size == 0 or not np.issubdtype(s.dtype, np.integer):
            raise DemonstrationsError(
                f"trajectory {i}: MDP states must be a non-empty 1-D integer array, got "
                f"shape {s.shape} and dtype {s.dtype}"
            )
        bad = np.flatnonzero((s < 0) | (s >= S))
        if bad.size:
            raise DemonstrationsError(
                f"trajectory {i}, step {bad[0]}: state {s[bad[0]]} is out of range [0, {S}) "
                "of this MDP (demonstrations of another MDP?)"
            )
        # P(s_t+1 | s_t, a) for every action, indexed as nxt[t, a]
        T = s.size - 1
        rows = (s[:-1, None] * A + np.arange(A)).ravel()
        cols = np.repeat(s[1:], A)
        nxt = (  # a one-state run (it starts absorbed) has no step; scipy returns no array
            np.asarray(matrix[rows, cols], dtype=np.float64).reshape(T, A)
            if T
            else np.zeros((0, A))
        )
        if a is not None:
            if a.size != s.size - 1:
                raise DemonstrationsError(
                    f"trajectory {i} has {s.size} states and {a.size} actions; need T+1 and T"
                )
            if a.size and (a.min() < 0 or a.max() >= A):
                raise DemonstrationsError(
                    f"trajectory {i}: action {a.max()} is out of range [0, {A}) of this MDP"
                )
            taken = nxt[np.arange(a.size), a]
            w = np.zeros((a.size, A))
            w[np.arange(a.size), a] = 1.0
        else:
            taken = nxt.max(axis=1) if nxt.size else nxt.reshape(0)
            w = nxt
        impossible = np.flatnonzero(taken <= 0)
        if impossible.size:
            t = int(impossible[0])
            how = f"under action {a[t]}" if a is not None else "under any action"
            raise DemonstrationsError(
                f"trajectory {i}, step {t}: the MDP cannot go from state {s[t]} to {s[t + 1]} "
                f"{how} (demonstrations of another MDP?)"
            )
        if mdp.initial[s[0]] <= 0:
            raise DemonstrationsError(
                f"trajectory {i} starts in state {s[0]}, where this MDP's initial "
                "distribution is 0 (demonstrations of another MDP?)"
            )
        weights.append(w)
    lengths = np.array([s.size for s, _ in runs], dtype=np.int64)
    padded = np.zeros((len(runs), int(lengths.max())), dtype=np.int64)
    for i, (s, _) in enumerate(runs):
        padded[i, : s.size] = s
        padded[i, s.size :] = s[-1]
    return _Trajectories(padded, lengths, tuple(weights))


# --------------------------------------------------------------------------- scoring


@dataclass(frozen=True, slots=True)
class _Fit:
    """The maximum-likelihood fit of one task: log-likelihood, β, ε and the policy."""

    log_likelihood: float
    beta: float
    slip: float
    policy: np.ndarray  # (N, A), indexed as policy[x, a]; the fitted β, before the slip
    progress: float = 0.0


def reach_reward(
    product: Any, beta: float, stages: np.ndarray | None = None, progress: float = 0.0
) -> tuple[np.ndarray, np.ndarray]:
    """The reward of "reach acceptance", paid by the stage with weight ``progress``.

    Per step ``−β·((1 − w) + w·d(x))``, ``w = progress``, where ``d(x)`` are ``stages``:
    the *given* task's stages still to go (docs/inference.md, "The score"); 0 on
    success; on failure what paying the most forever costs, ``−β·((1 − w) + w·D)/(1 − γ)``
    with ``D = 1 + max d``, so that failing never pays. With ``w = 0`` this is −β per
    step and −β/(1 − γ) on failure. The stages are a function of the trace (the given
    task's DFA state), the same for every refinement, so the reward depends on a
    refinement only through which runs of the MDP succeed or fail: two tasks that are
    the same on this MDP (``automata.ops.equivalent_on``) get the same policy on the
    MDP's states, whatever their DFAs look like.

    Args:
        product: the product MDP.
        beta: the inverse temperature β.
        stages: (N,) stages still to go per product state; needed when ``progress > 0``.
        progress: the weight w in [0, 1].

    Returns:
        ``(reward, terminal)``: (N, A) indexed as ``reward[x, a]`` (0 on absorbing rows)
        and (N,), the terminal rewards of (3.4).

    Raises:
        ValueError: ``progress`` outside [0, 1], or ``progress > 0`` without ``stages``.
    """
    gamma = product.gamma
    if not 0 <= progress <= 1:  # else a step pays: w > 1 where d = 0, w < 0 where d is large
        raise ValueError(f"the progress weight must lie in [0, 1], got {progress!r}")
    if progress and stages is None:
        raise ValueError("a progress weight needs the stages")
    d = np.zeros(product.num_states) if stages is None else np.asarray(stages, dtype=np.float64)
    cost = beta * ((1 - progress) + progress * d)
    reward = np.where(product.absorbing, 0.0, -cost)
    reward = np.repeat(reward[:, None], product.num_actions, axis=1)
    worst = beta * ((1 - progress) + progress * (1 + (d.max() if d.size else 0.0)))
    terminal = np.where(product.failure, -worst / (1 - gamma), 0.0)
    return reward, terminal


class _Scorer:
    """Runs DFAs over the trajectories and fits each task's β and ε (one per product)."""

    def __init__(self, mdp: Any, task: Any, runs: _Trajectories) -> None:
        distinct: dict[frozenset[str], int] = {}
        self.label_id = np.array([distinct.setdefault(lab, len(distinct)) for lab in mdp.labels])
        self.letters = [task.letter(lab) for lab in distinct]
        self.task, self.runs = task, runs
        q = self.run(task.dfa, runs.states)
        self.cut = self._cut(task.dfa, q, runs.lengths)
        self.steps = np.concatenate(self.runs.weights)  # (total steps, A)

    def run(self, dfa: Any, states: np.ndarray) -> np.ndarray:
        """The DFA states after each position of padded trajectories: (n, T+1) int64."""
        table = np.array([[dfa.step(q, x) for x in self.letters] for q in range(dfa.num_states)])
        labels = self.label_id[states]
        q = np.empty_like(states)
        q[:, 0] = table[dfa.initial, labels[:, 0]]
        for t in range(1, states.shape[1]):
            q[:, t] = table[q[:, t - 1], labels[:, t]]
        return q

    @staticmethod
    def _cut(dfa: Any, q: np.ndarray, lengths: np.ndarray) -> np.ndarray:
        """Trajectory lengths cut at the given task's first acceptance (its product stops there)."""
        accepting = np.zeros(dfa.num_states, dtype=bool)
        accepting[list(dfa.accepting)] = True
        hit = accepting[q] & (np.arange(q.shape[1]) < lengths[:, None])
        first = np.where(hit.any(axis=1), hit.argmax(axis=1) + 1, lengths)
        return first

    def violations(self, dfa: Any, states: np.ndarray, cut: np.ndarray) -> np.ndarray:
        """(n,) bool: the trajectory, cut where the given task accepts, breaks the refinement.

        It breaks it when the refined DFA ends in a trap, or when the given task accepts the
        cut trajectory and the refinement does not (the demonstrator stopped there).
        """
        q = self.run(dfa, states)
        final = q[np.arange(q.shape[0]), cut - 1]
        given = self.run(self.task.dfa, states)[np.arange(q.shape[0]), cut - 1]
        traps = np.isin(final, list(dfa.traps))
        done = np.isin(given, list(self.task.dfa.accepting))
        return traps | (done & ~np.isin(final, list(dfa.accepting)))

    def rows(self, product: Any, dfa: Any) -> np.ndarray:
        """Product index of every step's state, ``N`` (a uniform row) once absorbed."""
        runs = self.runs
        q = self.run(dfa, runs.states)
        absorbing_q = np.zeros(dfa.num_states, dtype=bool)
        absorbing_q[list(dfa.accepting | dfa.traps)] = True
        absorbed = np.maximum.accumulate(absorbing_q[q], axis=1)
        x = product.indices_of(runs.states.ravel(), q.ravel()).reshape(q.shape)
        x = np.where(absorbed | (x < 0), product.num_states, x)  # absorbing: uniform (3.5)
        return np.concatenate([x[i, : n - 1] for i, n in enumerate(runs.lengths)])

    def likelihoods(self, policy: np.ndarray, rows: np.ndarray) -> np.ndarray:
        """log p(D | π_ε) for every ε of :data:`SLIPS`, steps past the given task's end left out."""
        A = policy.shape[1]
        padded = np.vstack([policy, np.full((1, A), 1.0 / A)])
        keep = np.concatenate(
            [np.arange(n - 1) < c - 1 for n, c in zip(self.runs.lengths, self.cut, strict=True)]
        )
        w = self.steps[keep]
        on_policy = (padded[rows[keep]] * w).sum(axis=1)
        uniform = w.sum(axis=1) / A
        slips = np.asarray(SLIPS)[:, None]
        return np.log((1 - slips) * on_policy + slips * uniform).sum(axis=1)

    def fit(
        self,
        product: Any,
        dfa: Any,
        *,
        beta: float | None = None,
        stages: np.ndarray | None = None,
        progress: Sequence[float] = (0.0,),
    ) -> _Fit:
        """Maximise the log-likelihood over ε, the progress weight and, unless ``beta``
        is given, over β.

        β: the best of :data:`BETAS`, then golden-section search on log β between its
        neighbours, for each weight of ``progress`` (:func:`reach_reward`, ``stages``
        per product state); ε: the best of :data:`SLIPS` at each β.
        """
        fits = [self._fit_beta(product, dfa, beta, stages, w) for w in progress]
        return max(fits, key=lambda f: f.log_likelihood)

    def _fit_beta(
        self, product: Any, dfa: Any, beta: float | None, stages: np.ndarray | None, w: float
    ) -> _Fit:
        """:meth:`fit` at one progress weight ``w``."""
        rows = self.rows(product, dfa)
        cache: dict[float, tuple[float, float, np.ndarray]] = {}
        warm: list[np.ndarray | None] = [None]

        def at(b: float) -> float:
            if b not in cache:
                reward, terminal = reach_reward(product, b, stages, w)
                Q, _, policy = soft_value_iteration(
                    product, reward, terminal=terminal, q_init=warm[0]
                )
                warm[0] = Q
                ll = self.likelihoods(policy, rows)
                k = int(np.argmax(ll))
                cache[b] = (float(ll[k]), SLIPS[k], policy)
            return cache[b][0]

        if beta is not None:
            at(beta)
        else:
            values = [at(b) for b in BETAS]
            k = int(np.argmax(values))
            lo = math.log(BETAS[max(k - 1, 0)])
            hi = math.log(BETAS[min(k + 1, len(BETAS) - 1)])
            ratio = (math.sqrt(5) - 1) / 2
            c, d = hi - ratio * (hi - lo), lo + ratio * (hi - lo)
            for _ in range(8):
                if at(math.exp(c)) >= at(math.exp(d)):
                    hi, d = d, c
                    c = hi - ratio * (hi - lo)
                else:
                    lo, c = c, d
                    d = lo + ratio * (hi - lo)
        best = max(cache, key=lambda b: cache[b][0])
        ll, slip, policy = cache[best]
        return _Fit(ll, best, slip, policy, w)


# --------------------------------------------------------------------------- search


@dataclass(frozen=True, slots=True)
class _Node:
    """A refinement in the beam search: its score, added clauses, DFA, fit and evidence
    (``None`` for the given task, the root)."""

    score: float
    clauses: tuple[Any, ...]
    dfa: Any
    fit: Any
    evidence: Evidence | None


def _beam_search(
    root: _Node,
    clauses: Sequence[Any],
    screen: Callable[[_Node, Any], tuple[Any, float, Any] | None],
    score: Callable[[_Node, Any, Any], _Node | None],
    *,
    rounds: int,
    beam_width: int,
    refit: int,
) -> list[_Node]:
    """Every refinement the beam search scores, in the order first scored.

    Each round extends every node of the beam by every clause it does not hold yet:
    ``screen(parent, clause)`` gives ``(key, bound, payload)`` — ``key`` names the
    conjunction's language, ``bound`` ranks it under this parent — or ``None`` when the
    conjunction is dropped (of two clauses that give one conjunction, the one of the higher
    ``bound`` stands for it); the ``refit`` best of the parent's are scored,
    ``score(parent, clause, payload)`` (``None``: not a refinement worth keeping). A
    conjunction is scored once whichever parent reaches it first, but it is screened
    and judged under every parent that reaches it: it enters the next beam (the
    ``beam_width`` best) when its score beats that parent's, a clause paying for itself.

    A key screened under one parent is not thereby closed to another: whether it is
    among a parent's ``refit`` best depends on that parent's other extensions.
    """
    scored: dict[Any, _Node | None] = {}
    beam = [root]
    for _ in range(rounds):
        grown: dict[Any, _Node] = {}
        for parent in beam:
            screened: dict[Any, tuple[float, Any, Any]] = {}
            for clause in clauses:
                if clause in parent.clauses:
                    continue
                result = screen(parent, clause)
                if result is None:
                    continue
                key, bound, payload = result
                # two clauses may give the same conjunction: the one it ranks higher
                # (the same likelihood, the cheaper clause) stands for it
                if key not in screened or bound > screened[key][0]:
                    screened[key] = (bound, clause, payload)
            best = sorted(screened.items(), key=lambda item: -item[1][0])[:refit]
            for key, (_, clause, payload) in best:
                if key not in scored:
                    scored[key] = score(parent, clause, payload)
                node = scored[key]
                if node is not None and node.score > parent.score:
                    grown[key] = node  # one node per key, whichever parent it beats
        if not grown:
            break
        beam = sorted(grown.values(), key=lambda node: -node.score)[:beam_width]
    return [node for node in scored.values() if node is not None]


def _refined_task(task: Any, clauses: Sequence[Clause], dfa: Any | None = None) -> Any:
    """The given task and the clauses as a ``spec.Task``: compiled, or with ``dfa`` as given."""
    from spec import ast
    from spec.compile import compile_formula

    tree = task.formula
    for clause in clauses:
        tree = ast.And(tree, clause.formula)
    if dfa is None:
        dfa = compile_formula(tree, tuple(task.atoms), task.exclusive, simplify_descriptions=True)
    return dataclasses.replace(
        task, name=f"{task.name}_inferred", source=ast.to_string(tree), dfa=dfa, formula=tree
    )


def infer_clauses(
    mdp: Any,
    task: Any,
    demos: Demonstrations | Sequence[Sequence[int] | np.ndarray],
    *,
    templates: Mapping[str, str] | Iterable[str] | None = None,
    max_clauses: int = 3,
    threshold: float = 0.0,
    tolerance: float = 0.2,
    prior_weight: float | None = None,
    beam_width: int = 3,
    refit: int = 6,
    rollouts: int = 200,
    seed: int = 0,
    progress: Sequence[float] = PROGRESS,
) -> list[Refinement]:
    """Propose the clauses the demonstrations suggest the task leaves out (docs/inference.md).

    Candidates are :func:`candidate_clauses`. Each round of a beam search tries every
    unused clause on each refinement of the beam: it drops those the refinement already
    implies, those broken by more than ``tolerance`` of the demonstrations, and those that
    do not change the task on this MDP (``automata.ops.equivalent_on``); it ranks the
    rest by their log-likelihood at the refinement's β (a lower bound of the fitted
    one), fits β and ε for the best ``refit``, and keeps the best ``beam_width`` of
    those whose score beats their parent's as the next round's beam.

    Args:
        mdp: the ``automata.FiniteMDP`` the demonstrations were recorded on.
        task: the given ``spec.Task`` (with its syntax tree, as ``spec.load`` makes it).
        demos: ``irl.Demonstrations`` on any product of ``mdp`` (their MDP states and
            actions are used), or plain MDP state trajectories (scored by
            ``Σ_a π(a|x) P(s'|s, a)``).
        templates: as :func:`candidate_clauses` (``None``: :data:`TEMPLATES`).
        max_clauses: the most clauses added to the task.
        threshold: return only refinements scoring above it (nats; ``-inf``: all scored).
        tolerance: the largest fraction of demonstrations that may break a refinement
            (a slip of the demonstrator); more and it is dropped.
        prior_weight: λ, nats per syntax-tree node of a clause in the description-length
            prior (:func:`prior_charge`); ``None`` takes log(number of atoms +
            :data:`OPERATORS`), the cost of writing one symbol.
        beam_width: how many refinements each round of the beam search extends.
        refit: how many clauses per extended refinement get their own β and ε fitted.
        rollouts: trajectories of the given task's fitted policy from which the
            expected violations are estimated.
        seed: the rollouts' random seed.
        progress: the progress weights fitted over (:data:`PROGRESS`; each in [0, 1]): a
            demonstrator model paid by the given task's stages as well as for acceptance.

    Returns:
        The refinements scoring above ``threshold``, best first (those whose evidence is
        only absence after all the others), none the same task on this MDP as one
        before it.

    Raises:
        DemonstrationsError: demonstrations that do not belong to ``mdp``.
        SpecError: a bad template, or a task without its syntax tree.
        ValueError: a bad option.
    """
    if getattr(task, "formula", None) is None:
        raise SpecError(f"task {getattr(task, 'name', task)!r} kept no syntax tree to refine")
    if not (isinstance(max_clauses, int) and max_clauses >= 1):
        raise ValueError(f"max_clauses must be a positive integer, got {max_clauses!r}")
    for name, value in (("beam_width", beam_width), ("refit", refit)):
        if not (isinstance(value, int) and value >= 1):
            raise ValueError(f"{name} must be a positive integer, got {value!r}")
    judge = _Judge(mdp, task, demos, templates, tolerance, prior_weight, rollouts, seed, progress)
    nodes = _beam_search(
        judge.root,
        judge.clauses,
        judge.screen,
        judge.score,
        rounds=max_clauses,
        beam_width=beam_width,
        refit=refit,
    )
    found = [judge.refinement(node) for node in nodes]
    return _report(mdp, task, found, threshold, {c.text: c for c in judge.clauses})


def score_clauses(
    mdp: Any,
    task: Any,
    demos: Demonstrations | Sequence[Sequence[int] | np.ndarray],
    clauses: Sequence[str],
    *,
    templates: Mapping[str, str] | Iterable[str] | None = None,
    tolerance: float = 0.2,
    prior_weight: float | None = None,
    rollouts: int = 200,
    seed: int = 0,
    progress: Sequence[float] = PROGRESS,
) -> list[Refinement | None]:
    """Score ``task & c_1``, ``task & c_1 & c_2``, ... as :func:`infer_clauses` scores them.

    The evidence for (or against) a refinement the search did not return: why a clause
    the user expected is not proposed. The prior is the search's, normalised over the
    same candidates, so each clause must be one of them.

    The other arguments are those of :func:`infer_clauses`.

    Args:
        clauses: candidate clauses' texts, as :func:`candidate_clauses` writes them
            (``"!O2 U O1"``), added in this order.

    Returns:
        One entry per prefix of ``clauses``: its :class:`Refinement` (score, evidence; any
        score, no threshold), or ``None`` when the search would drop it there (broken by
        more than ``tolerance`` of the demonstrations, implied by the prefix before it,
        or the same task on this MDP as that prefix). Once a prefix is dropped every
        longer one is ``None`` too, as the search never extends it; to score a later
        clause without an earlier one, leave the earlier one out of ``clauses``.

    Raises:
        ValueError: a text that is not a candidate clause of the task.
        DemonstrationsError, SpecError: as :func:`infer_clauses`.
    """
    if getattr(task, "formula", None) is None:
        raise SpecError(f"task {getattr(task, 'name', task)!r} kept no syntax tree to refine")
    judge = _Judge(mdp, task, demos, templates, tolerance, prior_weight, rollouts, seed, progress)
    by_text = {c.text: c for c in judge.clauses}
    unknown = [text for text in clauses if text not in by_text]
    if unknown:
        raise ValueError(
            f"{unknown[0]!r} is not a candidate clause of task {task.name!r} (candidates: "
            + ", ".join(sorted(by_text))
            + ")"
        )
    out: list[Refinement | None] = []
    node: _Node | None = judge.root
    for text in clauses:
        screened = None if node is None else judge.screen(node, by_text[text])
        node = (
            None
            if screened is None or node is None
            else judge.score(node, by_text[text], screened[2])
        )
        out.append(None if node is None else judge.refinement(node))
    return out


def _staged(given: Any, dfa: Any, letters: Sequence[Any]) -> tuple[Any, np.ndarray]:
    """``dfa`` with states that also know the given task's state, and its stages.

    Returns:
        ``(pair, stages)``: the product of the given task's DFA and ``dfa``, not
        minimised, accepting where ``dfa`` accepts (the same language as ``dfa``), and per
        state of it the given task's stages still to go (``irl.ground_truth.
        distance_to_acceptance``; 0 where the given task can no longer accept, states
        that are absorbing anyway). States reached by no letter of ``letters`` get the
        initial state's stages (no product state has them).
    """
    from automata.ops import synchronous_product
    from irl.ground_truth import distance_to_acceptance

    pair = synchronous_product(given, dfa, lambda _, accepted: accepted, minimal=False)
    distance = distance_to_acceptance(given)
    distance = np.where(np.isfinite(distance), distance, 0.0)
    state = {pair.initial: given.initial}
    stack = [pair.initial]
    while stack:
        r = stack.pop()
        for x in letters:
            t = pair.step(r, x)
            if t not in state:
                state[t] = given.step(state[r], x)
                stack.append(t)
    stages = np.array([distance[state.get(r, given.initial)] for r in range(pair.num_states)])
    return pair, stages


class _Judge:
    """What every refinement of one task is judged by: the demonstrations, the candidates,
    the prior, the given task's fit and its rollouts (for the expected violations).

    :meth:`screen` and :meth:`score` are the two steps of :func:`_beam_search`.
    """

    def __init__(
        self,
        mdp: Any,
        task: Any,
        demos: Any,
        templates: Mapping[str, str] | Iterable[str] | None,
        tolerance: float,
        prior_weight: float | None,
        rollouts: int,
        seed: int,
        progress: Sequence[float] = PROGRESS,
    ) -> None:
        import automata

        if not 0 <= tolerance < 1:
            raise ValueError(f"tolerance must lie in [0, 1), got {tolerance}")
        if not (isinstance(rollouts, int) and rollouts >= 1):
            raise ValueError(f"rollouts must be a positive integer, got {rollouts!r}")
        self.progress = tuple(float(w) for w in progress)
        if not self.progress or not all(0 <= w <= 1 for w in self.progress):
            raise ValueError(f"progress weights must lie in [0, 1], got {progress!r}")
        self.mdp, self.task, self.tolerance = mdp, task, tolerance
        self.runs = _trajectories(mdp, demos)
        self.n = len(self.runs.lengths)
        self.scorer = _Scorer(mdp, task, self.runs)
        self.clauses = candidate_clauses(task, templates)
        self.weight = (
            math.log(len(task.atoms) + OPERATORS) if prior_weight is None else float(prior_weight)
        )
        product = automata.product(mdp, task)
        self.staged = max(self.progress) > 0
        stages = None
        if self.staged:  # the given task's own states are those its stages count
            from irl.ground_truth import distance_to_acceptance

            distance = distance_to_acceptance(task.dfa)
            stages = np.where(np.isfinite(distance), distance, 0.0)[product.states[:, 1]]
        self.base = self.scorer.fit(product, task.dfa, stages=stages, progress=self.progress)
        policy = (1 - self.base.slip) * self.base.policy + self.base.slip / product.num_actions
        sampled = sample_demonstrations(
            product, policy, rollouts, horizon=int(self.runs.lengths.max()), seed=seed
        )
        self.sim = _trajectories(mdp, sampled).states
        sim_lengths = np.array([s.size for s in sampled.mdp_states])
        self.sim_cut = self.scorer._cut(task.dfa, self.scorer.run(task.dfa, self.sim), sim_lengths)
        self.root = _Node(0.0, (), task.dfa, self.base, None)

    def screen(self, parent: _Node, clause: Clause) -> tuple[Any, float, Any] | None:
        """``(key, bound, payload)`` of ``parent & clause``, or ``None`` when it is dropped.

        Dropped: the parent implies the clause, or more than ``tolerance`` of the
        demonstrations break the conjunction. ``bound``: a lower bound of its score, the
        log-likelihood at the parent's β and the best progress weight (a lower bound of
        the fitted one; a clause may make another weight the best) less the prior's
        charge. Ranking by the likelihood alone would let clauses that explain
        the demonstrations as well as a shorter one, at a higher charge, crowd it out.
        """
        import automata

        if includes(clause.dfa, parent.dfa):
            return None
        dfa = intersection(parent.dfa, clause.dfa)
        broken = int(self.scorer.violations(dfa, self.runs.states, self.scorer.cut).sum())
        if broken > self.tolerance * self.n:
            return None
        reading = dataclasses.replace(self.task, dfa=dfa)
        planned, stages = dfa, None  # the DFA the model plans on, and its stages
        if self.staged:
            planned, by_state = _staged(self.task.dfa, dfa, self.scorer.letters)
        product = automata.product(self.mdp, dataclasses.replace(self.task, dfa=planned))
        if self.staged:
            stages = by_state[product.states[:, 1]]
        fit = self.scorer.fit(
            product, planned, beta=parent.fit.beta, stages=stages, progress=self.progress
        )
        charge = prior_charge((*parent.clauses, clause), self.clauses, self.weight)
        bound = fit.log_likelihood - self.base.log_likelihood - charge
        payload = (dfa, reading, product, broken, planned, stages)
        return (dfa.edges, dfa.accepting), bound, payload

    def score(self, parent: _Node, clause: Clause, payload: Any) -> _Node | None:
        """``parent & clause`` with β and ε fitted, or ``None``: the same task on this MDP."""
        dfa, reading, product, broken, planned, stages = payload
        before = dataclasses.replace(self.task, dfa=parent.dfa)
        if equivalent_on(self.mdp, before, reading) is None:
            return None  # nothing in any demonstration can speak for or against it
        fit = self.scorer.fit(product, planned, stages=stages, progress=self.progress)
        added = (*parent.clauses, clause)
        prior = prior_charge(added, self.clauses, self.weight)
        gain = fit.log_likelihood - self.base.log_likelihood
        expected = self.n * float(self.scorer.violations(dfa, self.sim, self.sim_cut).mean())
        evidence = Evidence(
            gain, prior, broken, expected, expected < 1.0, fit.beta, fit.slip, fit.progress
        )
        return _Node(gain - prior, added, dfa, fit, evidence)

    def refinement(self, node: _Node) -> Refinement:
        """The node as a :class:`Refinement` (its DFA as scored; compiled by :func:`_report`)."""
        assert node.evidence is not None, "the root is not a refinement"
        return Refinement(
            _refined_task(self.task, node.clauses, node.dfa),
            "",
            tuple(c.text for c in node.clauses),
            node.score,
            node.evidence,
        )


def _report(
    mdp: Any,
    task: Any,
    found: list[Refinement],
    threshold: float,
    chosen_clauses: Mapping[str, Clause],
) -> list[Refinement]:
    """The refinements above the threshold, compiled, one per task on this MDP.

    Best first, except that refinements whose evidence is only absence come after all
    the others: a clause the demonstrations could hardly have broken must not win.
    """
    kept: list[Refinement] = []
    for ref in sorted(found, key=lambda r: (r.evidence.only_absence, -r.score)):
        if ref.score <= threshold:
            continue
        if any(equivalent_on(mdp, ref.task, other.task) is None for other in kept):
            continue
        compiled = _refined_task(task, [chosen_clauses[c] for c in ref.clauses])
        kept.append(dataclasses.replace(ref, task=compiled, formula=compiled.source))
    return kept
