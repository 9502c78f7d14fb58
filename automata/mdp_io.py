"""``FiniteMDP`` files: every array of the MDP in one ``.npz``, checked on the way back in.

A file holds plain numeric arrays only (no pickle; strings as UTF-8 bytes)::

    format_version ()      int64    MDP_FORMAT_VERSION
    shape          (2,)    int64    [S, A]
    indptr         (S*A+1,) int64   the CSR transition matrix (S*A, S)
    indices, data  (nnz,)  int64, float64
    initial        (S,)    float64  rho
    gamma          ()      float64
    label_names, label_name_ends     the distinct event names, packed (see _pack)
    label_sets     (k,)    int64    name ids of every state's label, state after state
    label_ends     (S,)    int64    where each state's ids end in label_sets
    present        (4,)    int64    1 where features, feature_shape, state_names,
                                    action_names are set (0: None, stored empty)
    features (S, d) float64, feature_shape (r,) int64
    state_names, state_name_ends, action_names, action_name_ends   packed

:meth:`FiniteMDP.load <automata.mdp.FiniteMDP.load>` reads it through
:func:`automata.npz.read_npz` (damaged archives and lying headers refused), checks
each array's type and shape and the CSR structure, naming the array and what was
expected, then rebuilds the MDP through its validating constructor.
"""

from __future__ import annotations

import itertools
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import scipy.sparse as sp

from automata.atomic import atomic_writer
from automata.errors import MDPError
from automata.mdp import FiniteMDP
from automata.npz import read_npz

__all__ = ["MDP_FORMAT_VERSION", "load_mdp", "save_mdp"]

MDP_FORMAT_VERSION = 1
"""Version number written into saved MDP files."""

_OPTIONAL_FIELDS = ("features", "feature_shape", "state_names", "action_names")
_ARRAYS = (
    "format_version",
    "shape",
    "indptr",
    "indices",
    "data",
    "initial",
    "gamma",
    "label_names",
    "label_name_ends",
    "label_sets",
    "label_ends",
    "present",
    "features",
    "feature_shape",
    "state_names",
    "state_name_ends",
    "action_names",
    "action_name_ends",
)
"""Every file holds all of these (a field that is None is written empty and marked absent
in ``present``), so an archive whose directory lost an entry is refused, not read short."""


def _pack(names: Sequence[str]) -> tuple[np.ndarray, np.ndarray]:
    """Strings as one uint8 array of their UTF-8 bytes and an int64 array of end offsets."""
    encoded = [name.encode("utf-8", "surrogatepass") for name in names]
    ends = np.cumsum([len(b) for b in encoded], dtype=np.int64)
    return np.frombuffer(b"".join(encoded), dtype=np.uint8).copy(), ends


def save_mdp(mdp: FiniteMDP, path: str | os.PathLike[str], *, overwrite: bool = False) -> Path:
    """Writes ``mdp`` to an ``.npz`` file, atomically (see :meth:`FiniteMDP.save`); the
    temporaries that killed saves of ``path`` left are removed (``atomic_writer``)."""
    path = Path(path)
    if path.exists() and not overwrite:
        raise FileExistsError(f"{path} exists; pass overwrite=True to replace it")
    T = mdp.transitions
    vocabulary = sorted(set().union(*mdp.labels))
    ids = {name: k for k, name in enumerate(vocabulary)}
    sets = [sorted(ids[n] for n in label) for label in mdp.labels]
    label_names, label_name_ends = _pack(vocabulary)
    payload: dict[str, Any] = {
        "format_version": np.int64(MDP_FORMAT_VERSION),
        "shape": np.array([mdp.num_states, mdp.num_actions], dtype=np.int64),
        "indptr": T.indptr.astype(np.int64),
        "indices": T.indices.astype(np.int64),
        "data": T.data.astype(np.float64),
        "initial": mdp.initial,
        "gamma": np.float64(mdp.gamma),
        "label_names": label_names,
        "label_name_ends": label_name_ends,
        "label_sets": np.array([k for ks in sets for k in ks], dtype=np.int64),
        "label_ends": np.cumsum([len(ks) for ks in sets], dtype=np.int64),
    }
    present = [getattr(mdp, name) is not None for name in _OPTIONAL_FIELDS]
    payload["present"] = np.array(present, dtype=np.int64)
    payload["features"] = mdp.features if mdp.features is not None else np.zeros((0, 0))
    payload["feature_shape"] = np.array(mdp.feature_shape or (), dtype=np.int64)
    for what, names in (("state", mdp.state_names), ("action", mdp.action_names)):
        payload[f"{what}_names"], payload[f"{what}_name_ends"] = _pack(names or ())
    with atomic_writer(path) as handle:
        np.savez_compressed(handle, **payload)
    return path


class _Reader:
    """Typed access to a loaded file's arrays; every error names the file and the array."""

    def __init__(self, path: Path, arrays: dict[str, np.ndarray]) -> None:
        self.path = path
        self.arrays = arrays

    def fail(self, message: str) -> MDPError:
        return MDPError(f"{self.path}: {message}")

    def get(self, name: str, kind: str, shape: tuple[int | None, ...]) -> np.ndarray:
        """Array ``name``: dtype kind ``"i"`` (integers) or ``"f"`` (floats; integers
        accepted) or ``"u1"`` (bytes), and ``shape`` (None: any length on that axis)."""
        arr = self.arrays[name]
        kinds = {"i": "iu", "f": "fiu", "u1": "u"}[kind]
        fits = len(shape) == arr.ndim and all(
            want is None or want == got for want, got in zip(shape, arr.shape, strict=True)
        )
        if arr.dtype.kind not in kinds or (kind == "u1" and arr.dtype.itemsize != 1) or not fits:
            what = {"i": "an integer", "f": "a float", "u1": "a uint8"}[kind]
            dims = ", ".join("n" if n is None else str(n) for n in shape)
            dims = f"({dims},)" if len(shape) == 1 else f"({dims})"
            raise self.fail(
                f"array {name!r} must be {what} array of shape {dims}, "
                f"got shape {arr.shape} of {arr.dtype}"
            )
        if kind == "u1":
            return arr
        return arr.astype(np.float64 if kind == "f" else np.int64)

    def ends(self, name: str, count: int | None, total: int) -> np.ndarray:
        """End offsets: non-decreasing, from >= 0 to ``total`` (``count`` entries)."""
        ends = self.get(name, "i", (count,))
        if ends.size and (ends[0] < 0 or np.any(np.diff(ends) < 0) or ends[-1] != total):
            raise self.fail(
                f"array {name!r} must rise from >= 0 to {total} (the entries it splits), "
                f"got {ends[:3].tolist()}...{ends[-1:].tolist()}"
            )
        if not ends.size and total:
            raise self.fail(f"array {name!r} is empty but {total} entries are to be split")
        return ends

    def strings(self, prefix: str) -> list[str]:
        """The strings packed in ``{prefix}s`` / ``{prefix}_ends``."""
        data = self.get(f"{prefix}s", "u1", (None,))
        ends = self.ends(f"{prefix}_ends", None, data.size)
        raw = data.tobytes()
        bounds = [0, *ends.tolist()]
        try:
            return [
                raw[a:b].decode("utf-8", "surrogatepass") for a, b in itertools.pairwise(bounds)
            ]
        except UnicodeDecodeError as err:
            raise self.fail(f"array '{prefix}s' is not UTF-8 text ({err})") from None


def load_mdp(path: str | os.PathLike[str]) -> FiniteMDP:
    """Reads an MDP written by :func:`save_mdp` (see :meth:`FiniteMDP.load`)."""
    path = Path(path)
    arrays = read_npz(path, MDPError, what="an MDP .npz file", required=_ARRAYS)
    r = _Reader(path, arrays)
    version = r.get("format_version", "i", ())
    if int(version) != MDP_FORMAT_VERSION:
        raise r.fail(f"format version {int(version)}, this code reads {MDP_FORMAT_VERSION}")
    S, A = (int(n) for n in r.get("shape", "i", (2,)))
    if S < 1 or A < 1:
        raise r.fail(f"array 'shape' must hold S >= 1 and A >= 1, got {[S, A]}")
    data = r.get("data", "f", (None,))
    indices = r.get("indices", "i", data.shape)
    indptr = r.ends("indptr", S * A + 1, data.size)
    if indptr[0] != 0:
        raise r.fail(f"array 'indptr' must start at 0, got {indptr[0]}")
    if indices.size and (indices.min() < 0 or indices.max() >= S):
        raise r.fail(f"array 'indices' must hold states in [0, {S})")
    vocabulary = r.strings("label_name")
    sets = r.get("label_sets", "i", (None,))
    if sets.size and (sets.min() < 0 or sets.max() >= len(vocabulary)):
        raise r.fail(f"array 'label_sets' must hold name ids in [0, {len(vocabulary)})")
    label_ends = r.ends("label_ends", S, sets.size)
    names = [vocabulary[k] for k in sets.tolist()]
    bounds = [0, *label_ends.tolist()]
    labels = [frozenset(names[a:b]) for a, b in itertools.pairwise(bounds)]
    flags = r.get("present", "i", (len(_OPTIONAL_FIELDS),))
    if not np.isin(flags, (0, 1)).all():
        raise r.fail(f"array 'present' must hold 0 or 1 per field, got {flags.tolist()}")
    present = {name for name, flag in zip(_OPTIONAL_FIELDS, flags, strict=True) if flag}
    features = r.get("features", "f", (S, None)) if "features" in present else None
    extra: dict[str, Any] = {}
    if "feature_shape" in present:
        extra["feature_shape"] = tuple(r.get("feature_shape", "i", (None,)).tolist())
    for what in ("state", "action"):
        if f"{what}_names" in present:
            extra[f"{what}_names"] = r.strings(f"{what}_name")
    matrix = sp.csr_matrix((data, indices, indptr), shape=(S * A, S))
    try:
        return FiniteMDP(
            S,
            A,
            matrix,
            r.get("initial", "f", (S,)),
            tuple(labels),
            float(r.get("gamma", "f", ())),
            features,
            **extra,
        )
    except MDPError as err:
        raise r.fail(str(err)) from None
