"""The task at run time: a Gymnasium wrapper that runs a task's DFA beside an environment.

:class:`TaskWrapper` reads the label of every state the environment visits and
steps the task's DFA on it, with the conventions of ``automata.product``
(docs/semantics.md, Semantics 1 and 5):

* the label of the *reset* state is read too: the first DFA step happens on
  entering the initial state, so after ``reset`` the task state is
  ``delta(q0, L(s0))``;
* after each ``step`` the label of the state entered is read,
  ``q' = delta(q, L(s'))``;
* an accepting task state is *success*, a trap (no accepting state reachable)
  is *failure*; both absorb: the task state no longer moves, and by default
  the episode ends (``terminated``).

The DFA steps by table lookup: :class:`DFATable` holds ``delta`` as a
``Q x letters`` integer array (absorbing rows are self-loops, as in the
product), so a batch of sub-environments steps with one numpy gather
(:meth:`DFATable.step`). Labels are mapped to letters by ``task.letter`` and
cached per distinct label; a name the task does not know gets the error of
``automata.product`` (:func:`automata.product_mdp.letter_of`).

Gymnasium is imported by this module only (``pip install "todirl[gym]"``);
``import automata`` does not load it.
"""

from __future__ import annotations

import functools
import warnings
from collections.abc import Callable, Hashable, Iterable, Sequence
from typing import Any, Literal, SupportsFloat

import numpy as np

try:
    import gymnasium as gym
    from gymnasium import spaces
except ImportError as err:  # pragma: no cover - the gym extra is part of the dev install
    raise ImportError('automata.wrappers needs Gymnasium: pip install "todirl[gym]"') from err

from automata.product_mdp import UnknownLabels, _dfa_of, letter_of

LabelFn = Callable[[Any], Iterable[str] | str | None]
"""Maps the unwrapped environment to the label of its current state (names, one name, None)."""

ObservationMode = Literal["dict", "onehot"]
RewardMode = Literal["task", "env", "sum"]

EAGER_LETTERS = 1024
"""Alphabets up to this many letters get every column of the table at construction;
larger ones (many non-exclusive atoms) get a column the first time a letter is seen."""

__all__ = [
    "EAGER_LETTERS",
    "DFATable",
    "LabelColumns",
    "LabelFn",
    "ObservationMode",
    "RewardMode",
    "TaskVectorEnv",
    "TaskWrapper",
    "counterfactual",
    "task_observation_space",
]


class DFATable:
    """A task's DFA as a ``Q x letters`` table, absorbing states made self-loops.

    Attributes:
        next_q: ``next_q[q, k]`` = the state after ``q`` on letter ``letters[k]``;
            shape ``(Q, L)`` int64. Rows of absorbing states are ``q`` itself
            (docs/semantics.md, Semantics 5).
        letters: the letters of the columns, in column order.
        accepting: ``(Q,)`` bool, q accepting (success).
        failure: ``(Q,)`` bool, q a trap (failure).
        absorbing: ``(Q,)`` bool, ``accepting | failure``.
        initial: the DFA's initial state q0.
        rows: ``next_q`` as Python lists, ``rows[q][k]`` (one environment's step reads
            these: a list lookup is several times cheaper than a numpy scalar index).
        flags: ``flags[q] = (accepting, failure, absorbing)`` as Python bools.
    """

    def __init__(self, task: Any) -> None:
        dfa = _dfa_of(task)
        self.dfa = dfa
        Q = int(dfa.num_states)
        self.accepting = np.zeros(Q, dtype=bool)
        self.accepting[sorted(dfa.accepting)] = True
        self.failure = np.zeros(Q, dtype=bool)
        self.failure[sorted(dfa.traps)] = True
        self.absorbing = self.accepting | self.failure
        self.initial = int(dfa.initial)
        self.flags = list(
            zip(
                self.accepting.tolist(),
                self.failure.tolist(),
                self.absorbing.tolist(),
                strict=True,
            )
        )
        self.rows: list[list[int]] = [[] for _ in range(Q)]
        self.letters: list[frozenset[str]] = []
        self._column: dict[frozenset[str], int] = {}
        self.next_q = np.zeros((Q, 0), dtype=np.int64)
        n_letters = len(dfa.atoms) + 1 if dfa.exclusive else 2 ** len(dfa.atoms)
        if n_letters <= EAGER_LETTERS:
            self._add(dfa.letters())

    @property
    def num_states(self) -> int:
        """Q, the number of DFA states."""
        return int(self.next_q.shape[0])

    def _add(self, letters: list[frozenset[str]]) -> None:
        Q = self.num_states
        cols = np.array(
            [[self.dfa.step(q, letter) for letter in letters] for q in range(Q)], dtype=np.int64
        ).reshape(Q, len(letters))
        stay = np.flatnonzero(self.absorbing)
        cols[stay] = stay[:, None]
        for letter in letters:
            self._column[letter] = len(self.letters)
            self.letters.append(letter)
        self.next_q = np.concatenate([self.next_q, cols], axis=1)
        self.rows[:] = self.next_q.tolist()  # in place: wrappers hold on to this list

    def column(self, letter: frozenset[str]) -> int:
        """The column of a letter (a validated letter of the DFA, e.g. from ``task.letter``)."""
        k = self._column.get(letter)
        if k is None:
            self._add([letter])
            k = self._column[letter]
        return k

    def step(self, q: np.ndarray | int, columns: np.ndarray | int) -> np.ndarray:
        """Vectorised ``delta``: the states after ``q`` on the letters of ``columns``.

        Args:
            q: DFA states, int array of any shape (or one int).
            columns: letter columns (:meth:`column`), the same shape.

        Returns:
            int64 array of that shape; absorbing states stay where they are.
        """
        return self.next_q[q, columns]


def counterfactual(table: DFATable, columns: np.ndarray) -> tuple[np.ndarray, ...]:
    """The same transitions under every DFA state, for off-policy relabelling.

    A transition ``s -> s'`` whose entered state has letter ``columns[b]`` is,
    from task state q, the product transition ``(s, q) -> (s', delta(q, L(s')))``;
    this gives that for all q at once.

    Args:
        table: the task's table.
        columns: ``(B,)`` letter columns of the entered states.

    Returns:
        ``(q, next_q, accepted, failed)``, each ``(B, Q)``: the task state the
        transition is relabelled from (``q[b, j] = j``), where it goes, and
        whether ``next_q`` is success or failure. Rows whose ``q`` already
        absorbs stay put (the product takes no action there; drop them with
        ``table.absorbing[q]`` where a learner should not see them).
    """
    columns = np.asarray(columns, dtype=np.int64).reshape(-1)
    Q = table.num_states
    q = np.broadcast_to(np.arange(Q, dtype=np.int64), (columns.size, Q))
    next_q = table.next_q[:, columns].T
    return q, next_q, table.accepting[next_q], table.failure[next_q]


def _names(key: Hashable) -> frozenset[str]:
    if key is None:
        return frozenset()
    if isinstance(key, str):
        return frozenset((key,))
    return key  # type: ignore[return-value]


def task_observation_space(inner: Any, num_states: int, mode: ObservationMode) -> Any:
    """The observation space with q added: ``Dict`` (``"dict"``) or a longer ``Box`` (``"onehot"``).

    Raises:
        ValueError: an unknown mode, or ``"onehot"`` on a space that is not a ``Box``
            (naming ``observation='dict'``).
    """
    if mode == "dict":
        return spaces.Dict({"observation": inner, "task_state": spaces.Discrete(num_states)})
    if mode != "onehot":
        raise ValueError(f"observation must be 'dict' or 'onehot', got {mode!r}")
    if not isinstance(inner, spaces.Box):
        raise ValueError(
            f"observation='onehot' appends onehot(q) to a Box observation, but the "
            f"environment's observation space is {inner}; use observation='dict' "
            "(the default), or flatten the observation to a Box first"
        )
    Q, dtype = num_states, inner.dtype
    return spaces.Box(
        low=np.concatenate([inner.low.ravel(), np.zeros(Q, dtype=dtype)]),
        high=np.concatenate([inner.high.ravel(), np.ones(Q, dtype=dtype)]),
        dtype=dtype,
    )


class LabelColumns:
    """Maps labels to table columns, cached per distinct label (``task.letter`` once each).

    Args:
        task: the task (its ``letter``).
        table: the task's :class:`DFATable`.
        unknown_labels: the policy of ``automata.product`` for names the task rejects.

    Attributes:
        cache: ``{key: column}``, the key being None, one name, or a frozenset of names.
    """

    def __init__(self, task: Any, table: DFATable, unknown_labels: UnknownLabels) -> None:
        if unknown_labels not in ("error", "warn", "ignore"):
            raise ValueError(
                f"unknown_labels must be 'error', 'warn' or 'ignore', got {unknown_labels!r}"
            )
        self.letter_fn = task.letter
        self.table = table
        self.unknown_labels = unknown_labels
        self.cache: dict[Hashable, int] = {}
        self.ignored: set[str] = set()

    def column(self, label: Any, where: Callable[[], str]) -> int:
        """The column of a label; ``where()`` names the state in an error message.

        The column is cached under the label itself when that is None, a name, a
        tuple or a frozenset (so the wrappers' next lookup is one dict access), and
        under the frozenset of its names otherwise.

        Raises:
            LabelError: a name the task does not know (under ``unknown_labels="error"``),
                or two atoms of an exclusive task.
        """
        key = label if label is None or isinstance(label, str) else frozenset(label)
        k = self.cache.get(key)
        if k is None:
            before = len(self.ignored)
            letter = letter_of(
                self.letter_fn, _names(key), self.unknown_labels, where, self.ignored
            )
            if self.unknown_labels == "warn" and len(self.ignored) > before:
                warnings.warn(
                    f"labels name events the task does not know, ignored: {sorted(self.ignored)}",
                    stacklevel=4,
                )
            k = self.table.column(letter)
            self.cache[key] = k
        if label.__class__ is tuple:
            self.cache[label] = k
        return k

    def columns(self, labels: list[Any], where: Callable[[int], str]) -> np.ndarray:
        """The columns of a batch of labels, ``(len(labels),)`` int64.

        One dict lookup per label when all were seen before (the common case);
        otherwise :meth:`column` for each, ``where(i)`` naming label ``i``'s state.
        """
        try:
            return np.fromiter(map(self.cache.__getitem__, labels), np.int64, len(labels))
        except (KeyError, TypeError):  # a label not seen yet, or an unhashable one (a set)
            return np.array(
                [self.column(x, functools.partial(where, i)) for i, x in enumerate(labels)],
                dtype=np.int64,
            )


class TaskWrapper(gym.Wrapper, gym.utils.RecordConstructorArgs):
    """Runs a task's DFA beside a Gymnasium environment (docs/semantics.md, Semantics 1, 5).

    Args:
        env: the environment.
        task: a compiled task (``.dfa`` and ``.letter``) or a bare DFA.
        labels: called with ``env.unwrapped`` after every reset and step; returns
            the label of the current state — a name, an iterable of names, or None.
        observation: where q goes: ``"dict"`` (default) makes the observation
            ``{"observation": obs, "task_state": q}`` (a ``Dict`` space with a
            ``Discrete(Q)`` entry); ``"onehot"`` flattens a ``Box`` observation and
            appends ``onehot(q)`` (for policies that take one vector).
        terminate: end the episode (``terminated=True``) on success or failure;
            False keeps it running, the task state absorbed.
        reward: ``"task"`` (default) the sparse task reward, ``"env"`` the
            environment's own, ``"sum"`` both added.
        success_reward: the task reward on entering an accepting state.
        failure_reward: the task reward on entering a trap.
        unknown_labels: ``"error"``, ``"warn"`` or ``"ignore"``: what a label name
            the task does not know does, as in ``automata.product``.

    The task reward is paid once, on the step that enters success or failure
    (on the first step when the reset state already absorbs). ``info`` gets
    ``"task_state"`` (q after the step), ``"letter"`` (the letter read),
    ``"accepted"`` and ``"failed"``.

    Raises:
        ValueError: an unknown option, or ``observation="onehot"`` on an
            observation space that is not a ``Box``.
        LabelError: (from reset/step) a label the task rejects, naming the episode
            and step.
    """

    def __init__(
        self,
        env: gym.Env,
        task: Any,
        *,
        labels: LabelFn,
        observation: ObservationMode = "dict",
        terminate: bool = True,
        reward: RewardMode = "task",
        success_reward: float = 1.0,
        failure_reward: float = 0.0,
        unknown_labels: UnknownLabels = "error",
    ) -> None:
        gym.utils.RecordConstructorArgs.__init__(  # the spec can rebuild the wrapper
            self,
            _disable_deepcopy=True,  # the task and the label function are shared, not copied
            task=task,
            labels=labels,
            observation=observation,
            terminate=terminate,
            reward=reward,
            success_reward=success_reward,
            failure_reward=failure_reward,
            unknown_labels=unknown_labels,
        )
        gym.Wrapper.__init__(self, env)
        if reward not in ("task", "env", "sum"):
            raise ValueError(f"reward must be 'task', 'env' or 'sum', got {reward!r}")
        if not callable(labels):
            raise TypeError(f"labels must be a function of the unwrapped env, got {labels!r}")
        self.task = task
        self.table = DFATable(task)
        self.labels = labels
        self.terminate = bool(terminate)
        self.reward_mode = reward
        self.success_reward = float(success_reward)
        self.failure_reward = float(failure_reward)
        self.unknown_labels = unknown_labels
        self._label_columns = LabelColumns(task, self.table, unknown_labels)
        # looked up with the label as it comes: an unhashable one (a set) raises TypeError
        self._columns: dict[Any, int] = self._label_columns.cache
        Q = self.table.num_states
        self.observation_mode = observation
        self.observation_space = task_observation_space(env.observation_space, Q, observation)
        if observation == "onehot":
            inner = env.observation_space
            shape = tuple(inner.shape or ())
            size = int(np.prod(shape))
            self._flat = len(shape) == 1
            self._size = size
            # one template per q: zeros where the observation goes, then onehot(q)
            templates = np.zeros((Q, size + Q), dtype=inner.dtype)
            templates[np.arange(Q), size + np.arange(Q)] = 1
            self._templates = list(templates)  # a list of rows: no numpy index per step
        self._base = env.unwrapped
        self._q_obs = [np.int64(q) for q in range(Q)]
        self._dict_obs = observation == "dict"
        self._rows, self._flags, self._letters = (
            self.table.rows,
            self.table.flags,
            self.table.letters,
        )
        self.task_state = self.table.initial
        self.column = 0
        self.episode = -1
        self.steps = 0
        self._paid = False

    # ---------------------------------------------------------------- state

    @property
    def letter(self) -> frozenset[str]:
        """The letter of the current state."""
        return self.table.letters[self.column]

    @property
    def accepted(self) -> bool:
        """Whether the task state is accepting (success)."""
        return bool(self.table.accepting[self.task_state])

    @property
    def failed(self) -> bool:
        """Whether the task state is a trap (failure)."""
        return bool(self.table.failure[self.task_state])

    def column_of(self, label: Any) -> int:
        """The table column of a label (cached per distinct label).

        Raises:
            LabelError: a name the task does not know (under ``unknown_labels="error"``),
                or two atoms of an exclusive task, naming the episode and step.
        """
        return self._label_columns.column(label, self._where)

    def _where(self) -> str:
        if self.steps == 0:
            return f"the reset state of episode {self.episode}"
        return f"the state entered by step {self.steps} of episode {self.episode}"

    def _observe(self, obs: Any, q: int) -> Any:
        if self._dict_obs:
            return {"observation": obs, "task_state": self._q_obs[q]}
        out = self._templates[q].copy()
        out[: self._size] = obs if self._flat else np.asarray(obs).reshape(-1)
        return out

    def _info(self, info: dict[str, Any], q: int, k: int) -> dict[str, Any]:
        info["task_state"] = q
        info["letter"] = self._letters[k]
        info["accepted"], info["failed"], _ = self._flags[q]
        return info

    # ------------------------------------------------------------ gym API

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Any, dict[str, Any]]:
        obs, info = self.env.reset(seed=seed, options=options)
        self.episode += 1
        self.steps = 0
        self._paid = False
        k = self.column = self.column_of(self.labels(self._base))
        q = self.task_state = self.table.rows[self.table.initial][k]
        return self._observe(obs, q), self._info(info, q, k)

    def step(self, action: Any) -> tuple[Any, SupportsFloat, bool, bool, dict[str, Any]]:
        obs, env_reward, terminated, truncated, info = self.env.step(action)
        self.steps += 1
        label = self.labels(self._base)
        try:
            k = self._columns[label]
        except (KeyError, TypeError):  # a label not seen yet, or an unhashable one (a set)
            k = self.column_of(label)
        self.column = k
        q = self.task_state = self._rows[self.task_state][k]
        accepted, failed, absorbing = self._flags[q]
        task_reward = 0.0
        if absorbing:
            if not self._paid:
                self._paid = True
                task_reward = self.success_reward if accepted else self.failure_reward
            terminated = terminated or self.terminate
        if self.reward_mode == "task":
            reward: SupportsFloat = task_reward
        elif self.reward_mode == "env":
            reward = env_reward
        else:
            reward = float(env_reward) + task_reward
        info["task_state"] = q
        info["letter"] = self._letters[k]
        info["accepted"] = accepted
        info["failed"] = failed
        if self._dict_obs:
            obs = {"observation": obs, "task_state": self._q_obs[q]}
        else:
            obs = self._observe(obs, q)
        return obs, reward, bool(terminated), bool(truncated), info


class TaskVectorEnv(gym.vector.SyncVectorEnv):
    """A ``SyncVectorEnv`` that runs one task DFA per sub-environment, stepped as a batch.

    The same semantics, options, observations, rewards and ``info`` keys as a
    :class:`TaskWrapper` around each sub-environment (a test checks they agree
    step by step), but the per-sub-environment work is only the label and its
    cached column: the DFA step, the task reward, the end of episodes and the
    observations are numpy operations on the whole batch (:meth:`DFATable.step`).
    An episode that the task ends is autoreset like one the environment ends
    (the next-step mode of Gymnasium's vector envs).

    Args:
        env_fns: functions that make the sub-environments.
        task: as :class:`TaskWrapper`.
        labels: as :class:`TaskWrapper`, called with each sub-environment's
            ``unwrapped`` env.
        observation: as :class:`TaskWrapper`.
        terminate: as :class:`TaskWrapper`.
        reward: as :class:`TaskWrapper`.
        success_reward: as :class:`TaskWrapper`.
        failure_reward: as :class:`TaskWrapper`.
        unknown_labels: as :class:`TaskWrapper`.
        **kwargs: passed to ``SyncVectorEnv`` (``copy``, ...; the autoreset mode
            must stay next-step).

    Raises:
        ValueError: as :class:`TaskWrapper`, or another autoreset mode.
    """

    def __init__(
        self,
        env_fns: Sequence[Callable[[], gym.Env]],
        task: Any,
        *,
        labels: LabelFn,
        observation: ObservationMode = "dict",
        terminate: bool = True,
        reward: RewardMode = "task",
        success_reward: float = 1.0,
        failure_reward: float = 0.0,
        unknown_labels: UnknownLabels = "error",
        **kwargs: Any,
    ) -> None:
        mode = kwargs.get("autoreset_mode", gym.vector.AutoresetMode.NEXT_STEP)
        if mode != gym.vector.AutoresetMode.NEXT_STEP:
            raise ValueError(f"TaskVectorEnv autoresets in the next-step mode, got {mode}")
        super().__init__(env_fns, **kwargs)
        if reward not in ("task", "env", "sum"):
            raise ValueError(f"reward must be 'task', 'env' or 'sum', got {reward!r}")
        self.table = DFATable(task)
        self._label_columns = LabelColumns(task, self.table, unknown_labels)
        self.labels = labels
        self.terminate = bool(terminate)
        self.reward_mode = reward
        table = self.table
        self._task_reward = np.where(
            table.accepting, float(success_reward), np.where(table.failure, failure_reward, 0.0)
        )
        self._pay = np.zeros((table.num_states, 0))  # _pay[q, k]: the task reward of that step
        self._bases = [e.unwrapped for e in self.envs]
        Q, n = table.num_states, self.num_envs
        self.observation_mode = observation
        inner = self._inner_space = self.single_observation_space
        self.single_observation_space = task_observation_space(inner, Q, observation)
        if observation == "onehot":
            self._eye = np.eye(Q, dtype=inner.dtype)
        self._task_space = self.single_observation_space
        self.observation_space = gym.vector.utils.batch_space(self.single_observation_space, n)
        self.task_state = np.full(n, table.initial, dtype=np.int64)
        self.columns = np.zeros(n, dtype=np.int64)
        # an absorbing reset state pays on the episode's first step (as TaskWrapper does)
        self._owed = np.zeros(n, dtype=bool)
        self._owing = False
        self._episodes = np.full(n, -1, dtype=np.int64)
        self._clock = 0  # steps of the vector env; sub-env i is _clock - _start[i] into its episode
        self._start = np.zeros(n, dtype=np.int64)
        self._everyone = np.ones(n, dtype=bool)  # the "_key" masks of the infos: all set
        self._everyone.flags.writeable = False
        self._letter_objects = np.empty(0, dtype=object)

    def _read_columns(self, bases: list[Any], which: list[int] | None = None) -> np.ndarray:
        """The table columns of the labels of ``bases`` (sub-environments ``which``, or all)."""

        def where(j: int) -> str:
            return self._where(j if which is None else which[j])

        return self._label_columns.columns(list(map(self.labels, bases)), where)

    def _where(self, i: int) -> str:
        episode, steps = int(self._episodes[i]), self._clock - int(self._start[i])
        if steps == 0:
            return f"the reset state of episode {episode} of sub-environment {i}"
        return f"the state entered by step {steps} of episode {episode} of sub-environment {i}"

    def _refresh(self) -> None:
        """Follows the table's columns (a large alphabet adds them as letters are first seen)."""
        table = self.table
        if self._pay.shape[1] != len(table.letters):
            enters = ~table.absorbing[:, None] & table.absorbing[table.next_q]
            self._pay = np.where(enters, self._task_reward[table.next_q], 0.0)
            self._letter_objects = np.empty(len(table.letters), dtype=object)
            self._letter_objects[:] = table.letters

    def _observe(self, obs: Any) -> Any:
        if self.observation_mode == "dict":
            return {"observation": obs, "task_state": self.task_state.copy()}
        flat = np.asarray(obs).reshape(self.num_envs, -1)
        return np.concatenate([flat, self._eye[self.task_state]], axis=1)

    def _info(self, infos: dict[str, Any]) -> dict[str, Any]:
        q, table, everyone = self.task_state, self.table, self._everyone
        infos["task_state"], infos["_task_state"] = q.copy(), everyone
        infos["letter"], infos["_letter"] = self._letter_objects[self.columns], everyone
        infos["accepted"], infos["_accepted"] = table.accepting[q], everyone
        infos["failed"], infos["_failed"] = table.failure[q], everyone
        return infos

    def reset(
        self,
        *,
        seed: int | list[int | None] | None = None,
        options: dict[str, Any] | None = None,
    ) -> tuple[Any, dict[str, Any]]:
        mask = None if options is None else options.get("reset_mask")
        self.single_observation_space = self._inner_space  # SyncVectorEnv batches by it
        try:
            obs, infos = super().reset(seed=seed, options=options)
        finally:
            self.single_observation_space = self._task_space
        which = np.arange(self.num_envs) if mask is None else np.flatnonzero(mask)
        self._episodes[which] += 1
        self._start[which] = self._clock
        columns = self._read_columns([self._bases[i] for i in which], which.tolist())
        self._refresh()
        q = self.table.step(self.table.initial, columns)
        self.columns, self.task_state = self.columns.copy(), self.task_state.copy()
        self.columns[which], self.task_state[which] = columns, q
        self._owed[which] = self.table.absorbing[q]
        self._owing = bool(self._owed.any())
        return self._observe(obs), self._info(infos)

    def step(self, actions: Any) -> tuple[Any, Any, Any, Any, dict[str, Any]]:
        resets = self._autoreset_envs  # these sub-envs are reset by this step (super rebinds it)
        self.single_observation_space = self._inner_space  # SyncVectorEnv batches by it
        try:
            obs, env_rewards, terminated, truncated, infos = super().step(actions)
        finally:
            self.single_observation_space = self._task_space
        table = self.table
        self._clock += 1
        columns = self.columns = self._read_columns(self._bases)
        self._refresh()
        q_from = self.task_state
        any_reset = resets.any()
        if any_reset:
            self._episodes += resets
            self._start[resets] = self._clock
            q_from = np.where(resets, table.initial, q_from)
        q = self.task_state = table.next_q[q_from, columns]
        task_rewards = self._pay[q_from, columns]
        if self._owing:  # absorbing reset states: their first step pays
            owed = self._owed & ~resets
            task_rewards = np.where(owed, self._task_reward[q], task_rewards)
            self._owed &= resets
        if any_reset:
            task_rewards[resets] = 0.0
            self._owed |= resets & table.absorbing[q]
        if any_reset or self._owing:
            self._owing = bool(self._owed.any())
        if self.terminate:
            absorbing = table.absorbing[q]
            if any_reset:
                absorbing &= ~resets
            terminated = terminated | absorbing
            self._autoreset_envs = terminated | truncated
        if self.reward_mode == "task":
            rewards = task_rewards
        elif self.reward_mode == "env":
            rewards = env_rewards
        else:
            rewards = env_rewards + task_rewards
        return self._observe(obs), rewards, terminated, truncated, self._info(infos)
