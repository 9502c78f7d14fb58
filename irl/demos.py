"""Demonstrations on a product MDP: vectorised rollouts, counts, and ``.npz`` files.

A trajectory is ``x_0, a_0, x_1, ..., a_{T-1}, x_T`` over product states
``x_t = (s_t, q_t)``. It ends when it *enters* an absorbing state (success or
failure, docs/semantics.md, Semantics 5) — absorbing states take no action, so a
trajectory that starts in one has ``T = 0`` — or when it has taken
``horizon`` actions.

Only numpy is used here (and :mod:`irl.evaluation` for a reachability check).
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import scipy.sparse as sp

from automata.atomic import atomic_writer
from automata.errors import TodirlError
from automata.npz import read_npz
from irl.evaluation import can_reach, check_policy, policy_chain

FORMAT_VERSION = 1
"""Version number written into saved demonstration files."""


class DemonstrationsError(TodirlError, ValueError):
    """Demonstrations that are inconsistent, or a file that does not hold valid ones."""


def _int_array(values: Any, what: str) -> np.ndarray:
    try:
        arr = np.asarray(values)
    except (TypeError, ValueError) as err:  # ragged nesting, for one
        raise DemonstrationsError(f"{what} is not a 1-D array of integers ({err})") from None
    if arr.ndim != 1:
        raise DemonstrationsError(f"{what} must be 1-D, got shape {arr.shape}")
    if arr.size and not np.issubdtype(arr.dtype, np.integer):
        raise DemonstrationsError(f"{what} must be integers, got dtype {arr.dtype}")
    if arr.size and arr.dtype.kind == "u" and arr.max() > np.iinfo(np.int64).max:
        raise DemonstrationsError(f"{what} has an entry {arr.max()} beyond int64")
    arr = arr.astype(np.int64)
    if arr.size and arr.min() < 0:
        raise DemonstrationsError(f"{what} has a negative entry {arr.min()}")
    arr.flags.writeable = False
    return arr


@dataclass(frozen=True, slots=True, eq=False)
class Demonstrations:
    """A set of trajectories on a product MDP (frozen; arrays read-only).

    Attributes:
        mdp_states: ``mdp_states[i]`` has shape ``(T_i + 1,)``: s_0 .. s_T of trajectory i.
        dfa_states: ``dfa_states[i]`` has shape ``(T_i + 1,)``: q_0 .. q_T.
        actions: ``actions[i]`` has shape ``(T_i,)``: a_0 .. a_{T-1}.

    Raises:
        DemonstrationsError: on lists of different lengths, arrays that are not
            1-D non-negative integers, or a trajectory whose lengths disagree.
    """

    mdp_states: tuple[np.ndarray, ...]
    dfa_states: tuple[np.ndarray, ...]
    actions: tuple[np.ndarray, ...]

    def __post_init__(self) -> None:
        for name in ("mdp_states", "dfa_states", "actions"):
            value = getattr(self, name)
            if isinstance(value, str | bytes) or not isinstance(value, Iterable):
                raise DemonstrationsError(
                    f"{name} must be a sequence of per-trajectory arrays, got {value!r:.60}"
                )
            object.__setattr__(self, name, tuple(value))
        counts = (len(self.mdp_states), len(self.dfa_states), len(self.actions))
        if len(set(counts)) != 1:
            raise DemonstrationsError(
                f"mdp_states, dfa_states and actions hold {counts} trajectories; they must agree"
            )
        fields: dict[str, list[np.ndarray]] = {"mdp_states": [], "dfa_states": [], "actions": []}
        for i in range(counts[0]):
            s = _int_array(self.mdp_states[i], f"mdp_states[{i}]")
            q = _int_array(self.dfa_states[i], f"dfa_states[{i}]")
            a = _int_array(self.actions[i], f"actions[{i}]")
            if s.size == 0 or s.size != q.size or a.size != s.size - 1:
                raise DemonstrationsError(
                    f"trajectory {i} has {s.size} MDP states, {q.size} DFA states and "
                    f"{a.size} actions; need T+1, T+1 and T with T >= 0"
                )
            fields["mdp_states"].append(s)
            fields["dfa_states"].append(q)
            fields["actions"].append(a)
        for name, arrays in fields.items():
            object.__setattr__(self, name, tuple(arrays))

    def __len__(self) -> int:
        return len(self.actions)

    @property
    def lengths(self) -> np.ndarray:
        """``(n,)`` the number of actions T_i of each trajectory."""
        return np.array([a.size for a in self.actions], dtype=np.int64)

    # ------------------------------------------------------ on the product

    def product_states(self, product: Any) -> list[np.ndarray]:
        """Product indices of every visited pair: a list of ``(T_i + 1,)`` int64 arrays.

        Raises:
            DemonstrationsError: if a pair ``(s, q)`` is not a state of ``product``
                (the demonstrations belong to another product or task).
        """
        if not len(self):
            return []
        lengths = self.lengths + 1
        x = product.indices_of(np.concatenate(self.mdp_states), np.concatenate(self.dfa_states))
        bad = np.flatnonzero(x < 0)
        if bad.size:
            ends = np.cumsum(lengths)
            i = int(np.searchsorted(ends, bad[0], side="right"))
            t = int(bad[0] - (ends[i] - lengths[i]))
            s, q = self.mdp_states[i][t], self.dfa_states[i][t]
            raise DemonstrationsError(
                f"trajectory {i}, step {t}: (s={s}, q={q}) is not a state of the product"
            )
        return np.split(x, np.cumsum(lengths)[:-1])

    def counts(self, product: Any) -> np.ndarray:
        """Visit counts ``n(x, a)``: how often action a was taken in product state x.

        Returns:
            ``(N, A)`` float64 array (exact integers); ``n(x) = counts.sum(1)``.

        Raises:
            DemonstrationsError: on a pair not in the product or an action out of range.
        """
        N, A = product.num_states, product.num_actions
        xs = self.product_states(product)
        if not xs:
            return np.zeros((N, A))
        x_taken = np.concatenate([x[:-1] for x in xs])
        a_taken = np.concatenate(self.actions)
        if a_taken.size and a_taken.max() >= A:
            raise DemonstrationsError(f"action {a_taken.max()} is out of range [0, {A})")
        return np.bincount(x_taken * A + a_taken, minlength=N * A).reshape(N, A).astype(np.float64)

    # --------------------------------------------------------------- files

    def save(self, path: str | os.PathLike[str], *, overwrite: bool = False) -> Path:
        """Writes the demonstrations to an ``.npz`` file, atomically.

        The file is written to a temporary file beside ``path`` and moved into
        place with :func:`os.replace`, so a crash never leaves half a file, and the
        temporaries that killed saves of ``path`` left are removed
        (:func:`automata.atomic.atomic_writer`). An existing file is never replaced
        silently: pass ``overwrite=True``.

        Args:
            path: the file to write (written exactly there; no suffix is added).
            overwrite: allow replacing an existing file.

        Returns:
            The path written.

        Raises:
            FileExistsError: if ``path`` exists and ``overwrite`` is False.
        """
        path = Path(path)
        if path.exists() and not overwrite:
            raise FileExistsError(f"{path} exists; pass overwrite=True to replace it")
        lengths = self.lengths
        offsets = np.zeros(len(self) + 1, dtype=np.int64)
        np.cumsum(lengths + 1, out=offsets[1:])
        empty = np.zeros(0, dtype=np.int64)
        payload: dict[str, Any] = {
            "format_version": np.int64(FORMAT_VERSION),
            "offsets": offsets,
            "mdp_states": np.concatenate(self.mdp_states) if len(self) else empty,
            "dfa_states": np.concatenate(self.dfa_states) if len(self) else empty,
            "actions": np.concatenate(self.actions) if len(self) else empty,
        }
        with atomic_writer(path) as handle:
            np.savez_compressed(handle, **payload)
        return path

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> Demonstrations:
        """Reads demonstrations written by :meth:`save`, validating the file.

        Every array is checked before it is used (:func:`automata.npz.read_npz`:
        a damaged or truncated archive, a header that does not match its data,
        no pickle), then its shape and type, then the offsets against the arrays.

        Raises:
            FileNotFoundError: if there is no such file.
            DemonstrationsError: naming the file and what is wrong: not an npz,
                damaged, missing arrays, a ``format_version`` that is not this
                code's, arrays that are not 1-D integers, inconsistent offsets.
        """
        path = Path(path)
        arrays = read_npz(
            path, DemonstrationsError, what="a demonstrations .npz file", required=_FILE_ARRAYS
        )
        version = arrays["format_version"]
        if version.shape != () or not np.issubdtype(version.dtype, np.integer):
            raise DemonstrationsError(
                f"{path}: format_version must be one integer, "
                f"got shape {version.shape} of {version.dtype}"
            )
        if int(version) != FORMAT_VERSION:
            raise DemonstrationsError(
                f"{path}: format version {int(version)}, this code reads {FORMAT_VERSION}"
            )
        for name in _FILE_ARRAYS[1:]:
            arr = arrays[name]
            if arr.ndim != 1 or not np.issubdtype(arr.dtype, np.integer):
                raise DemonstrationsError(
                    f"{path}: {name} must be a 1-D integer array, "
                    f"got shape {arr.shape} of {arr.dtype}"
                )
        offsets = arrays["offsets"].astype(np.int64)
        flat_s, flat_q, flat_a = arrays["mdp_states"], arrays["dfa_states"], arrays["actions"]
        n = offsets.size - 1
        if (
            n < 0
            or offsets[0] != 0
            or np.any(np.diff(offsets) < 1)
            or offsets[-1] != flat_s.size
            or flat_q.size != flat_s.size
            or flat_a.size != flat_s.size - n
        ):
            raise DemonstrationsError(
                f"{path}: offsets {offsets.size} entries do not fit {flat_s.size} MDP states, "
                f"{flat_q.size} DFA states and {flat_a.size} actions"
            )
        if n == 0:
            return cls((), (), ())
        a_offsets = offsets - np.arange(n + 1)
        try:
            return cls(
                tuple(np.split(flat_s, offsets[1:-1])),
                tuple(np.split(flat_q, offsets[1:-1])),
                tuple(np.split(flat_a, a_offsets[1:-1])),
            )
        except DemonstrationsError as err:
            raise DemonstrationsError(f"{path}: {err}") from None


_FILE_ARRAYS = ("format_version", "offsets", "mdp_states", "dfa_states", "actions")
"""The arrays of a demonstrations file (``format_version`` first)."""


# ------------------------------------------------------------------ sampling


def _row_cumsum(matrix: sp.csr_matrix) -> np.ndarray:
    """Cumulative sums within each CSR row, exact per row (no global running sum)."""
    lengths = np.diff(matrix.indptr)
    out = np.array(matrix.data, dtype=np.float64)
    starts = matrix.indptr[:-1]
    for k in range(1, int(lengths.max(initial=0))):
        rows = np.flatnonzero(lengths > k)
        pos = starts[rows] + k
        out[pos] += out[pos - 1]
    return out


def _sample_rows(
    cdf: np.ndarray, indptr: np.ndarray, rows: np.ndarray, u: np.ndarray
) -> np.ndarray:
    """Inverse-CDF sampling: for each row, the first entry k with ``cdf[k] > u * total``.

    Vectorised binary search within each row's segment of a CSR matrix.
    Returns positions into the CSR data array.
    """
    lo = indptr[rows].astype(np.int64)
    hi = indptr[rows + 1].astype(np.int64) - 1  # the last entry: always a valid answer
    target = u * cdf[hi]
    while True:
        open_ = lo < hi
        if not open_.any():
            return lo
        mid = (lo + hi) // 2
        right = open_ & (cdf[mid] <= target)
        left = open_ & ~right
        lo = np.where(right, mid + 1, lo)
        hi = np.where(left, mid, hi)


def sample_demonstrations(
    product: Any,
    policy: Any,
    n: int,
    horizon: int | None = None,
    seed: int | np.random.Generator = 0,
) -> Demonstrations:
    """Samples ``n`` trajectories of ``policy`` on ``product``, all advancing together.

    Start states are drawn from ``product.initial``; at each step every running
    trajectory draws an action from ``policy[x]`` and a successor from the
    product's CSR row ``x*A + a``, both by inverse CDF. A trajectory stops on
    entering an absorbing state or after ``horizon`` actions.

    Args:
        product: a :class:`~automata.product_mdp.ProductMDP`.
        policy: ``(N, A)`` action probabilities (absorbing rows ignored).
        n: the number of trajectories (``>= 0``).
        horizon: the most actions per trajectory. ``None`` runs every trajectory
            until it is absorbed, which needs a chain that absorbs with
            probability 1: it raises if some state the chain can visit cannot
            reach an absorbing state (pass a horizon then).
        seed: an integer seed or a ``numpy.random.Generator``.

    Returns:
        The :class:`Demonstrations`, in order of their index ``0..n-1``.

    Raises:
        MDPError: on a bad policy (see :func:`irl.evaluation.check_policy`).
        ValueError: on a negative ``n`` or ``horizon``, or ``horizon=None`` on a
            chain that may never be absorbed.
    """
    if n < 0:
        raise ValueError(f"n must be >= 0, got {n}")
    if horizon is not None and horizon < 0:
        raise ValueError(f"horizon must be >= 0 or None, got {horizon}")
    pi = check_policy(product, policy)
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    absorbing = np.asarray(product.absorbing, dtype=bool)
    A = product.num_actions
    T = product.transitions
    if horizon is None:
        _check_absorbs(product, pi, absorbing)

    if n == 0:
        return Demonstrations((), (), ())
    initial = np.asarray(product.initial, dtype=np.float64)
    init_cdf = np.cumsum(initial)
    x = np.searchsorted(init_cdf, rng.random(n) * init_cdf[-1], side="right")
    x = np.minimum(x, product.num_states - 1)
    # pick only states with positive mass (guards against round-off at the ends)
    x = np.where(initial[x] > 0, x, np.flatnonzero(initial > 0)[0])
    pi_cdf = np.cumsum(pi, axis=1)
    t_cdf = _row_cumsum(T)

    steps_id = [np.arange(n)]  # per step: trajectory ids and the states they entered
    steps_x = [x]
    steps_a: list[np.ndarray] = []
    alive = np.arange(n)[~absorbing[x]]
    cur = x[~absorbing[x]]
    t = 0
    while alive.size and (horizon is None or t < horizon):
        u = rng.random(alive.size) * pi_cdf[cur, -1]
        a = (pi_cdf[cur] <= u[:, None]).sum(axis=1)
        a = np.minimum(a, A - 1)
        # never pick an action of zero probability (round-off at the top of the CDF)
        zero = pi[cur, a] <= 0
        if zero.any():
            a[zero] = np.argmax(pi[cur[zero]] > 0, axis=1)
        pos = _sample_rows(t_cdf, T.indptr, cur * A + a, rng.random(alive.size))
        nxt = T.indices[pos].astype(np.int64)
        steps_a.append(a)
        steps_id.append(alive)
        steps_x.append(nxt)
        keep = ~absorbing[nxt]
        alive, cur = alive[keep], nxt[keep]
        t += 1

    ids = np.concatenate(steps_id)
    xs = np.concatenate(steps_x)
    acts = np.concatenate(steps_a) if steps_a else np.zeros(0, dtype=np.int64)
    act_ids = np.concatenate(steps_id[1:]) if steps_a else np.zeros(0, dtype=np.int64)
    order = np.argsort(ids, kind="stable")  # stable: time order within a trajectory
    a_order = np.argsort(act_ids, kind="stable")
    x_split = np.cumsum(np.bincount(ids, minlength=n))[:-1]
    a_split = np.cumsum(np.bincount(act_ids, minlength=n))[:-1]
    pairs = np.asarray(product.states)[xs[order]]
    return Demonstrations(
        tuple(np.split(pairs[:, 0], x_split)),
        tuple(np.split(pairs[:, 1], x_split)),
        tuple(np.split(acts[a_order], a_split)),
    )


def _check_absorbs(product: Any, pi: np.ndarray, absorbing: np.ndarray) -> None:
    """Raises when the chain, from rho's support, can get stuck away from absorption."""
    chain = policy_chain(product, pi)
    fine = can_reach(chain, absorbing)
    visited = can_reach(chain.T.tocsr(), np.asarray(product.initial) > 0)
    stuck = np.flatnonzero(visited & ~fine)
    if stuck.size:
        s, q = product.states[stuck[0]]
        raise ValueError(
            f"horizon=None, but from product state x={stuck[0]} (s={s}, q={q}) the policy "
            "never reaches an absorbing state; pass a horizon"
        )


def from_product_states(
    product: Any, states: Sequence[Any], actions: Sequence[Any]
) -> Demonstrations:
    """Builds demonstrations from trajectories of product indices.

    Args:
        product: the product the indices refer to.
        states: per trajectory, ``(T_i + 1,)`` product indices.
        actions: per trajectory, ``(T_i,)`` actions.

    Raises:
        DemonstrationsError: on an index out of range or inconsistent lengths.
    """
    pairs = []
    for i, xs in enumerate(states):
        xs = np.asarray(xs, dtype=np.int64)
        if xs.size and (xs.min() < 0 or xs.max() >= product.num_states):
            raise DemonstrationsError(f"trajectory {i} has a product index out of range")
        pairs.append(np.asarray(product.states)[xs])
    return Demonstrations(
        tuple(p[:, 0] for p in pairs), tuple(p[:, 1] for p in pairs), tuple(actions)
    )


__all__ = [
    "FORMAT_VERSION",
    "Demonstrations",
    "DemonstrationsError",
    "from_product_states",
    "sample_demonstrations",
]
