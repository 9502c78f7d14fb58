"""Environment adapters: finite MDPs read from Gymnasium environments.

These functions sit beside :class:`automata.mdp.FiniteMDP` rather than inside it:
the dataclass knows nothing of Gymnasium, and Gymnasium is imported by no one
here (an environment is passed in; ``pip install "todirl[gym]"`` provides it).

* :func:`from_gymnasium` reads a toy-text environment's transition table ``P``
  (FrozenLake, CliffWalking, Taxi).
* :func:`enumerate_env` runs any environment with a ``Discrete`` action space
  whose dynamics are deterministic: a breadth-first search over the states
  reachable from the reset state, driven by the environment's own ``step``.
  :func:`state_index` maps the environment's current state back to an MDP state.
  :mod:`automata.minigrid` builds on it.

An ended episode becomes an absorbing state — a self-loop under every action —
which is what the product with a task expects (docs/semantics.md, "Products
absorb"; docs/CONTRACTS.md).
"""

from __future__ import annotations

import copy
import numbers
from collections.abc import Callable, Hashable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from typing import Any, Literal

import numpy as np
import scipy.sparse as sp

from automata.errors import MDPError
from automata.mdp import DEFAULT_GAMMA, FiniteMDP, LabelLike, normalize_label

ToyTextP = Mapping[int, Mapping[int, Sequence[tuple[float, int, float, bool]]]]
"""A toy-text table: ``P[s][a]`` lists ``(probability, next_state, reward, terminated)``."""

_ENTRY = "(probability, next_state, reward, terminated)"


def _is_int(value: Any) -> bool:
    """True for Python and numpy integers, but not for ``bool`` (``True`` is not state 1)."""
    return isinstance(value, numbers.Integral) and not isinstance(value, bool | np.bool_)


def _is_real(value: Any) -> bool:
    """True for real numbers other than ``bool`` (rejects complex and strings)."""
    return isinstance(value, numbers.Real) and not isinstance(value, bool | np.bool_)


def _read_entry(entry: Any, s: int, a: int, num_states: int) -> tuple[float, int, bool]:
    """Checks one entry of ``P[s][a]``; returns ``(probability, next_state, terminated)``."""
    where = f"P[{s}][{a}]"
    if not isinstance(entry, tuple | list) or len(entry) != 4:
        raise MDPError(f"{where} entries must be {_ENTRY} 4-tuples, got {entry!r}")
    p, nxt, _reward, done = entry
    if not _is_real(p):
        raise MDPError(f"{where} has probability {p!r}; expected a real number")
    if not _is_int(nxt):
        raise MDPError(
            f"{where} names next state {nxt!r}; expected an integer in [0, {num_states})"
        )
    if not 0 <= nxt < num_states:
        raise MDPError(f"{where} names next state {nxt}, not in [0, {num_states})")
    if not isinstance(done, bool | np.bool_):
        raise MDPError(f"{where} has terminated={done!r}; expected True or False")
    return float(p), int(nxt), bool(done)


def _table_of(env_or_P: Any) -> tuple[Mapping[Any, Any], Any]:
    """The ``P`` table and the unwrapped env (None when ``P`` was passed itself)."""
    if isinstance(env_or_P, Mapping):
        return env_or_P, None
    if isinstance(env_or_P, Sequence):
        raise MDPError(
            f"P must be a dict {{state: {{action: [{_ENTRY}, ...]}}}}, "
            f"got a {type(env_or_P).__name__}"
        )
    unwrapped = getattr(env_or_P, "unwrapped", env_or_P)
    found = getattr(unwrapped, "P", None)
    if not isinstance(found, Mapping):
        raise MDPError(
            f"{type(env_or_P).__name__} has no toy-text transition dictionary "
            "env.unwrapped.P; pass P itself or a toy-text env (FrozenLake, Taxi, ...)"
        )
    return found, unwrapped


def from_gymnasium(
    env_or_P: Any,
    *,
    labels: Sequence[LabelLike] | Callable[[int], LabelLike] | None = None,
    initial: Any = None,
    gamma: float = DEFAULT_GAMMA,
    terminal: Literal["absorb", "keep"] = "absorb",
    features: Any = None,
    **kwargs: Any,
) -> FiniteMDP:
    """Builds an MDP from a Gymnasium toy-text environment or its ``P`` dictionary.

    ``P[s][a]`` is a list of ``(probability, next_state, reward, terminated)``
    (FrozenLake, CliffWalking, Taxi). The same next state may be listed
    more than once (FrozenLake's slippery corners): the probabilities are
    summed. Rewards are dropped — a task supplies the objective.

    Terminal states: every state ``s'`` that some entry enters with
    ``terminated=True`` ends the episode in Gymnasium, but ``P[s']`` may
    still list ordinary moves (CliffWalking's goal, Taxi's delivered
    states). With ``terminal="absorb"`` (the default) those states become
    self-loops under every action, which is what an ended episode means;
    ``terminal="keep"`` uses ``P`` exactly as given.

    Args:
        env_or_P: a Gymnasium env (``env.unwrapped.P`` is read, and
            ``initial_state_distrib`` when ``initial`` is None), or the
            ``P`` dictionary itself: ``{state: {action: [entry, ...]}}`` with
            the states ``0..S-1`` and, in every state, the actions ``0..A-1``.
        labels: S labels, or a function ``s -> label``; default: every label empty.
        initial: the initial distribution; required when a bare ``P`` is passed.
        gamma: the discount factor.
        terminal: ``"absorb"`` or ``"keep"`` (see above).
        features: optional ``(S, d)`` features.
        **kwargs: ``feature_shape``, ``state_names``, ``action_names``.

    Returns:
        The validated :class:`FiniteMDP`.

    Raises:
        MDPError: if ``P`` is malformed — not a dict of dicts (a list for
            ``P[s]``), missing states or actions, entries that are not
            4-tuples, a probability that is not a real number (complex, a
            string), a next state that is not an integer in range (``1.7``,
            ``True``), ``terminated`` not a bool (``"False"``) — naming the
            state and action; if ``initial`` is missing, or any check of
            :class:`FiniteMDP` fails.

    Example:
        >>> P = {0: {0: [(1.0, 1, 0.0, True)]}, 1: {0: [(1.0, 0, 0.0, False)]}}
        >>> from_gymnasium(P, initial=[1, 0]).to_dense()[:, 0]  # state 1 absorbs
        array([[0., 1.],
               [0., 1.]])
    """
    if terminal not in ("absorb", "keep"):
        raise MDPError(f"terminal must be 'absorb' or 'keep', got {terminal!r}")
    P, unwrapped = _table_of(env_or_P)
    S = len(P)
    if S == 0 or set(P) != set(range(S)):
        raise MDPError(f"P must have the states 0..{S - 1} as keys")
    expected = f"a dict {{action: [{_ENTRY}, ...]}}"
    if not isinstance(P[0], Mapping):
        raise MDPError(f"P[0] must be {expected}, got a {type(P[0]).__name__}")
    A = len(P[0])
    rows: list[int] = []
    cols: list[int] = []
    probs: list[float] = []
    terminal_states: set[int] = set()
    for s in range(S):
        row = P[s]
        if not isinstance(row, Mapping):
            raise MDPError(f"P[{s}] must be {expected}, got a {type(row).__name__}")
        if len(row) != A or set(row) != set(range(A)):
            raise MDPError(f"P[{s}] must have the actions 0..{A - 1} as keys, like P[0]")
        for a in range(A):
            entries = row[a]
            if not isinstance(entries, Sequence) or isinstance(entries, str):
                raise MDPError(f"P[{s}][{a}] must be a list of {_ENTRY}, got {entries!r}")
            for entry in entries:
                p, nxt, done = _read_entry(entry, s, a, S)
                rows.append(s * A + a)
                cols.append(nxt)
                probs.append(p)
                if done:
                    terminal_states.add(nxt)
    rows_a = np.asarray(rows, dtype=np.int64)
    cols_a = np.asarray(cols, dtype=np.int64)
    probs_a = np.asarray(probs, dtype=np.float64)
    if terminal == "absorb" and terminal_states:
        term = np.fromiter(sorted(terminal_states), dtype=np.int64)
        keep = ~np.isin(rows_a // A, term)
        loop_rows = (term[:, None] * A + np.arange(A)).ravel()
        rows_a = np.concatenate([rows_a[keep], loop_rows])
        cols_a = np.concatenate([cols_a[keep], np.repeat(term, A)])
        probs_a = np.concatenate([probs_a[keep], np.ones(loop_rows.size)])
    matrix = sp.coo_matrix((probs_a, (rows_a, cols_a)), shape=(S * A, S)).tocsr()

    if initial is None:
        initial = getattr(unwrapped, "initial_state_distrib", None)
        if initial is None:
            raise MDPError("initial is required when the env has no initial_state_distrib")
    if labels is None:
        label_list: list[LabelLike] = [None] * S
    elif callable(labels):
        label_list = [labels(s) for s in range(S)]
    else:
        label_list = list(labels)
    normalized = tuple(normalize_label(lab, state=s) for s, lab in enumerate(label_list))
    return FiniteMDP(S, A, matrix, initial, normalized, gamma, features, **kwargs)


# ------------------------------------------------------------- enumeration

Key = Callable[[Any], Hashable]
"""``key(env) -> snapshot``: a hashable snapshot of the unwrapped env's current state."""

Restore = Callable[[Any, Any], None]
"""``restore(env, snapshot)``: puts the unwrapped env back into the state of a snapshot."""

Progress = Callable[[int, int], None]
"""``progress(expanded, discovered)``: called as the search goes (states expanded, found)."""

_NO_RESET = object()  # start_in's seed when the env is not to be reset

PROGRESS_EVERY = 1024
"""How many expanded states between two progress reports."""

_SHARED = ("_np_random", "window", "clock", "screen", "observation_space", "action_space", "spec")
"""Attributes a deep-copy snapshot shares instead of copying (generator, windows, spaces)."""


def _deepcopy_snapshot(env: Any) -> dict[str, Any]:
    """A deep copy of the env's attributes, sharing those in :data:`_SHARED`."""
    attrs = env.__dict__
    memo = {id(attrs[name]): attrs[name] for name in _SHARED if name in attrs}
    return copy.deepcopy(attrs, memo)


def _deepcopy_restore(env: Any, snapshot: dict[str, Any]) -> None:
    """Restores a :func:`_deepcopy_snapshot`, keeping the env's live random generator."""
    attrs = env.__dict__
    memo = {id(value): value for name, value in snapshot.items() if name in _SHARED}
    rng = attrs.get("_np_random")
    attrs.update(copy.deepcopy(snapshot, memo))
    if rng is not None:
        attrs["_np_random"] = rng


def _rng_state(env: Any) -> Any:
    """The state of the env's Gymnasium random generator, or None when it has none yet."""
    rng = env.__dict__.get("_np_random")
    return None if rng is None else rng.bit_generator.state


@contextmanager
def _quiet(env: Any) -> Iterator[None]:
    """Switches rendering off (``render_mode = None``) for the duration of a search."""
    mode = getattr(env, "render_mode", None)
    if mode is not None:
        env.render_mode = None
    try:
        yield
    finally:
        if mode is not None:
            env.render_mode = mode


def _progress_callback(progress: bool | Progress) -> tuple[Progress | None, Callable[[], None]]:
    """A callback for ``progress`` (True: a tqdm bar) and the function that closes it."""
    if progress is False or progress is None:
        return None, lambda: None
    if callable(progress):
        return progress, lambda: None
    from tqdm.auto import tqdm

    bar = tqdm(desc="enumerating", unit=" states")

    def report(expanded: int, discovered: int) -> None:
        bar.total = discovered
        bar.update(expanded - bar.n)

    return report, bar.close


def _num_actions(env: Any) -> int:
    space = getattr(env, "action_space", None)
    n = getattr(space, "n", None)
    if n is None or getattr(space, "start", 0) != 0:
        raise MDPError(
            f"enumerate_env needs a Discrete action space starting at 0, "
            f"got {space!r}; pass actions=[...] explicitly"
        )
    return int(n)


def enumerate_env(
    env: Any,
    *,
    key: Key,
    restore: Restore | None,
    labels: Callable[[Any], LabelLike],
    features: Callable[[Any], Any] | None = None,
    feature_shape: Sequence[int] | None = None,
    actions: Sequence[int] | None = None,
    action_names: Sequence[str] | None = None,
    state_name: Callable[[Any], str] | None = repr,
    initial: Mapping[Any, float] | None = None,
    seed: int | None = None,
    reset: bool = True,
    gamma: float = DEFAULT_GAMMA,
    max_states: int = 1_000_000,
    stochastic: Literal["error", "sample"] = "error",
    samples: int = 1,
    progress: bool | Progress = False,
) -> FiniteMDP:
    """Enumerates the states of a Gymnasium env reachable from its start into a :class:`FiniteMDP`.

    A breadth-first search: every discovered state ``s`` is put back into the env
    (``restore``), each action is taken with the env's own ``step``, and the
    snapshot after the step (``key``) names the successor. MDP state 0 is the
    (first) start state; states are numbered in the order the search finds them.

    What the search does to the env:

    * it runs on ``env.unwrapped``: wrappers are bypassed, so a ``TimeLimit``
      cannot cut the search short, and ``truncated`` is ignored — a time limit
      is no part of the dynamics;
    * ``terminated`` ends the episode: the state entered becomes absorbing (a
      self-loop under every action, as docs/semantics.md, "Products absorb",
      expects) and is not expanded. A key entered once with
      ``terminated=True`` and once with False is an error: the key must tell
      such states apart;
    * rendering is off (``render_mode = None``) during the search, restored after;
    * afterwards the env is in whatever state the search ended in: reset it before use.

    Deterministic dynamics are assumed. A ``step`` that draws from the env's
    Gymnasium generator (``env.np_random``) is detected: with
    ``stochastic="error"`` (the default) it raises; with ``stochastic="sample"``
    each ``(s, a)`` is stepped ``samples`` times and ``P(s' | s, a)`` is the
    observed frequency — an estimate, not the true kernel. Randomness from
    elsewhere (Python's ``random``, a generator of one's own) goes unseen
    unless ``samples > 1`` makes two draws disagree.

    Snapshots: ``key(env)`` must return a hashable value that determines the
    dynamics from there on (agent pose, objects, ...: whatever ``step`` reads).
    The fast path is a ``restore(env, key)`` that sets those fields back.
    With ``restore=None`` each discovered state is also deep-copied (the env's
    attributes, sharing its random generator, windows and spaces) and restored
    from that copy: generic, but much slower — useful to check a ``restore``.

    Args:
        env: a Gymnasium env (wrapped or not) with a ``Discrete`` action space.
        key: ``key(env) -> Hashable``, called on the unwrapped env.
        restore: ``restore(env, snapshot)`` for snapshots made by ``key``, or None
            for the deep-copy path.
        labels: ``labels(env) -> label``, called once per state, with the env in it,
            in the order of the MDP's states (so a caller can collect per-state data).
        features: optional ``features(env) -> array``, called once per state; the
            arrays are flattened into the rows of ``features`` (all of one size).
        feature_shape: how one feature row reshapes (e.g. ``(channels, k, k)``).
        actions: the action numbers to enumerate (default: all of ``action_space``);
            MDP action ``i`` is env action ``actions[i]``.
        action_names: names of the MDP actions.
        state_name: ``state_name(snapshot) -> str`` for ``state_names`` (unique);
            None for no names.
        initial: start states as ``{snapshot: probability}``, restored after the
            reset (needs ``restore``); default: the state after the reset, with
            probability 1.
        seed: the search begins with ``env.reset(seed=seed)``.
        reset: False to begin in the env's current state instead (no reset; for
            adapters that reset the env themselves, as :mod:`automata.minigrid`).
        gamma: the discount factor.
        max_states: the search stops with an error beyond this many states.
        stochastic: ``"error"`` or ``"sample"`` (see above).
        samples: steps per ``(s, a)``; ``> 1`` also checks determinism.
        progress: True for a tqdm bar, or a :data:`Progress` callback.

    Returns:
        The MDP, with ``labels``, ``state_names`` (when ``state_name`` is given),
        ``action_names`` and ``features``.

    Raises:
        MDPError: when ``max_states`` is reached (naming how many states were
            found and still waiting), a step draws random numbers or two steps of
            one ``(s, a)`` disagree under ``stochastic="error"``, a key is both
            terminal and not, ``initial`` is given without ``restore``, features
            differ in size, or the action space is not ``Discrete``.

    Example:
        A corridor of 3 cells, ``0 -> 1 -> 2`` (the episode ends in 2):

        >>> import gymnasium as gym
        >>> class Corridor(gym.Env):
        ...     action_space = gym.spaces.Discrete(2)  # 0 left, 1 right
        ...     observation_space = gym.spaces.Discrete(3)
        ...     def reset(self, *, seed=None, options=None):
        ...         self.pos = 0
        ...         return self.pos, {}
        ...     def step(self, action):
        ...         self.pos = max(0, min(2, self.pos + (1 if action else -1)))
        ...         return self.pos, 0.0, self.pos == 2, False, {}
        >>> mdp = enumerate_env(Corridor(), key=lambda env: env.pos,
        ...                     restore=lambda env, pos: setattr(env, "pos", pos),
        ...                     labels=lambda env: "end" if env.pos == 2 else None)
        >>> mdp.num_states, mdp.state_names, mdp.labels[2]
        (3, ('0', '1', '2'), frozenset({'end'}))
        >>> mdp.to_dense()[:, 1].argmax(axis=1)  # "right": 0 -> 1 -> 2, 2 absorbs
        array([1, 2, 2])
    """
    if stochastic not in ("error", "sample"):
        raise MDPError(f"stochastic must be 'error' or 'sample', got {stochastic!r}")
    if isinstance(samples, bool) or not isinstance(samples, int) or samples < 1:
        raise MDPError(f"samples must be a positive integer, got {samples!r}")
    if isinstance(max_states, bool) or not isinstance(max_states, int) or max_states < 1:
        raise MDPError(f"max_states must be a positive integer, got {max_states!r}")
    base = getattr(env, "unwrapped", env)
    moves = list(range(_num_actions(base))) if actions is None else [int(a) for a in actions]
    if not moves:
        raise MDPError("actions must name at least one action")
    report, close = _progress_callback(progress)
    try:
        with _quiet(base):
            search = _Search(base, key, restore, labels, features, moves, max_states)
            search.start_in(initial, seed if reset else _NO_RESET)
            search.run(stochastic, samples, report)
    finally:
        close()
    return search.mdp(gamma, feature_shape, action_names, state_name)


class _Search:
    """One breadth-first enumeration (see :func:`enumerate_env`); states are found in order."""

    def __init__(
        self,
        env: Any,
        key: Key,
        restore: Restore | None,
        labels: Callable[[Any], LabelLike],
        features: Callable[[Any], Any] | None,
        moves: list[int],
        max_states: int,
    ) -> None:
        self.env, self.key, self.restore = env, key, restore
        self.label_of, self.feature_of = labels, features
        self.moves, self.max_states = moves, max_states
        self.index: dict[Hashable, int] = {}  # snapshot -> MDP state
        self.keys: list[Hashable] = []  # MDP state -> snapshot
        self.copies: list[dict[str, Any]] = []  # MDP state -> deep copy (restore=None only)
        self.terminal: list[bool] = []
        self.labels: list[LabelLike] = []
        self.features: list[np.ndarray] = []
        self.rows: list[int] = []  # COO entries of the (S*A, S) transition matrix
        self.cols: list[int] = []
        self.probs: list[float] = []
        self.start: dict[int, float] = {}  # MDP state -> initial probability
        self.expanded = 0  # states whose actions have all been taken
        self.current: int | None = None  # the MDP state the env is in, when known

    def add(self, k: Hashable, terminal: bool) -> int:
        """Records a newly found state, with the env in it; returns its index."""
        j = len(self.keys)
        if j >= self.max_states:
            raise MDPError(
                f"enumeration reached max_states={self.max_states} states with "
                f"{j - self.expanded} of them still to expand; raise max_states, or give a "
                "key that merges states which behave the same"
            )
        self.index[k] = j
        self.keys.append(k)
        self.terminal.append(terminal)
        self.labels.append(self.label_of(self.env))
        if self.feature_of is not None:
            row = np.asarray(self.feature_of(self.env), dtype=np.float64).ravel()
            if self.features and row.size != self.features[0].size:
                raise MDPError(
                    f"features of state {j} ({k!r}) have {row.size} entries, "
                    f"state 0 has {self.features[0].size}"
                )
            self.features.append(row)
        if self.restore is None:
            self.copies.append(_deepcopy_snapshot(self.env))
        return j

    def start_in(self, initial: Mapping[Any, float] | None, seed: Any) -> None:
        """Resets the env (unless ``seed`` is ``_NO_RESET``), then records the start states."""
        if seed is not _NO_RESET:
            self.env.reset(seed=seed)
        if initial is None:
            self.current = self.add(self.key(self.env), False)
            self.start[self.current] = 1.0
            return
        if self.restore is None:
            raise MDPError("initial snapshots need restore=...; the deep-copy path cannot set them")
        for k, p in initial.items():
            if not _is_real(p) or not p >= 0:
                raise MDPError(f"initial probability of {k!r} is {p!r}; expected a number >= 0")
            self.restore(self.env, k)
            found = self.key(self.env)
            if found != k:
                raise MDPError(
                    f"restore(env, {k!r}) left the env in {found!r}: an initial snapshot must "
                    "be a key that restore reproduces"
                )
            j = self.index.get(k)
            self.current = self.add(k, False) if j is None else j
            self.start[self.current] = self.start.get(self.current, 0.0) + float(p)

    def go_to(self, s: int) -> None:
        """Puts the env into MDP state ``s`` (nothing to do when it is there already)."""
        if self.current == s:
            return
        if self.restore is None:
            _deepcopy_restore(self.env, self.copies[s])
        else:
            self.restore(self.env, self.keys[s])
        self.current = s

    def take(self, s: int, action: int) -> int:
        """Steps from state ``s`` with an env action; returns the successor (found if new)."""
        self.go_to(s)
        terminated = self.env.step(action)[2]
        k = self.key(self.env)
        j = self.index.get(k)
        if j is None:
            j = self.add(k, bool(terminated))
        elif self.terminal[j] != bool(terminated):
            raise MDPError(
                f"state {j} ({k!r}) was entered with terminated={bool(terminated)} from state "
                f"{s} under action {action}, and before with terminated={self.terminal[j]}: "
                "the key must tell these states apart"
            )
        self.current = j
        return j

    def run(self, stochastic: str, samples: int, report: Progress | None) -> None:
        """Expands the states in the order they are found, until none is left."""
        A = len(self.moves)
        s = 0
        while s < len(self.keys):
            if self.terminal[s]:
                self.rows.extend(range(s * A, s * A + A))
                self.cols.extend([s] * A)
                self.probs.extend([1.0] * A)
            else:
                rng_before = _rng_state(self.env)
                try:
                    for i, action in enumerate(self.moves):
                        outcomes = [self.take(s, action) for _ in range(samples)]
                        self.record(s * A + i, outcomes, s, action, stochastic)
                except MDPError:  # randomness explains it better, when there was some
                    if stochastic == "error" and _rng_state(self.env) != rng_before:
                        self.blame_randomness(s)
                    raise
                if stochastic == "error" and _rng_state(self.env) != rng_before:
                    self.blame_randomness(s)
            s += 1
            self.expanded = s
            if report is not None and (s % PROGRESS_EVERY == 0 or s == len(self.keys)):
                report(s, len(self.keys))

    def record(self, row: int, outcomes: list[int], s: int, action: int, mode: str) -> None:
        """Adds the transition row ``s*A + i`` from the successors seen."""
        first = outcomes[0]
        if all(o == first for o in outcomes):
            self.rows.append(row)
            self.cols.append(first)
            self.probs.append(1.0)
            return
        if mode == "error":
            other = next(o for o in outcomes if o != first)
            raise MDPError(
                f"the env is stochastic: action {action} in state {s} ({self.keys[s]!r}) led "
                f"to {self.keys[first]!r} and to {self.keys[other]!r}; enumerate_env needs "
                "deterministic dynamics (or stochastic='sample' for an estimate)"
            )
        counts: dict[int, int] = {}
        for o in outcomes:
            counts[o] = counts.get(o, 0) + 1
        for o, c in counts.items():
            self.rows.append(row)
            self.cols.append(o)
            self.probs.append(c / len(outcomes))

    def blame_randomness(self, s: int) -> None:
        """Raises for the first action of state ``s`` whose step draws random numbers."""
        for action in self.moves:
            self.go_to(s)
            before = _rng_state(self.env)
            self.env.step(action)
            self.current = None  # wherever the step went
            if _rng_state(self.env) != before:
                raise MDPError(
                    f"the env is stochastic: step({action}) in state {s} "
                    f"({self.keys[s]!r}) draws from env.np_random; enumerate_env needs "
                    "deterministic dynamics (or stochastic='sample', samples=N for an estimate)"
                )

    def mdp(
        self,
        gamma: float,
        feature_shape: Sequence[int] | None,
        action_names: Sequence[str] | None,
        state_name: Callable[[Any], str] | None,
    ) -> FiniteMDP:
        """The enumerated :class:`FiniteMDP`."""
        S, A = len(self.keys), len(self.moves)
        matrix = sp.csr_matrix(
            (
                np.asarray(self.probs, dtype=np.float64),
                (np.asarray(self.rows, dtype=np.int64), np.asarray(self.cols, dtype=np.int64)),
            ),
            shape=(S * A, S),
        )
        rho = np.zeros(S)
        for j, p in self.start.items():
            rho[j] = p
        feats = np.stack(self.features) if self.features else None
        names = None if state_name is None else [state_name(k) for k in self.keys]
        return FiniteMDP(
            S,
            A,
            matrix,
            rho,
            tuple(normalize_label(lab, state=s) for s, lab in enumerate(self.labels)),
            gamma,
            feats,
            feature_shape=None if feats is None or feature_shape is None else tuple(feature_shape),
            state_names=None if names is None else tuple(names),
            action_names=None if action_names is None else tuple(action_names),
        )


def state_index(
    mdp: FiniteMDP, env: Any, *, key: Key, state_name: Callable[[Any], str] = repr
) -> int:
    """The MDP state of the env's current state, for an MDP made by :func:`enumerate_env`.

    The state is found by name (``state_name(key(env.unwrapped))`` among
    ``mdp.state_names``), so ``key`` and ``state_name`` must be those of the
    enumeration. The name table is cached per MDP (a lookup is a dict access).

    Raises:
        MDPError: if the MDP has no state names, or the env's state is not among them
            (a state the enumeration did not reach, or another layout).
    """
    if mdp.state_names is None:
        raise MDPError("state_index needs an MDP with state_names (enumerate_env's default)")
    name = state_name(key(getattr(env, "unwrapped", env)))
    s = _name_table(mdp).get(name)
    if s is None:
        raise MDPError(f"the env's state {name!r} is not a state of this MDP")
    return s


_NAME_TABLES: dict[int, tuple[FiniteMDP, dict[str, int]]] = {}
_NAME_TABLES_KEPT = 8  # MDPs whose name tables are cached (the oldest is dropped)


def _name_table(mdp: FiniteMDP) -> dict[str, int]:
    """``{state name: state}`` of an MDP, cached for the last few MDPs asked about."""
    found = _NAME_TABLES.get(id(mdp))
    if found is not None and found[0] is mdp:
        return found[1]
    assert mdp.state_names is not None
    table = {name: s for s, name in enumerate(mdp.state_names)}
    if len(_NAME_TABLES) >= _NAME_TABLES_KEPT:
        del _NAME_TABLES[next(iter(_NAME_TABLES))]
    _NAME_TABLES[id(mdp)] = (mdp, table)
    return table


__all__ = [
    "PROGRESS_EVERY",
    "Key",
    "Progress",
    "Restore",
    "ToyTextP",
    "enumerate_env",
    "from_gymnasium",
    "state_index",
]
