"""Memory-based behaviour cloning (the seed's second baseline, §3.5, eq. 3.10).

A CNN policy on (obs(s), q) (:class:`irl.models.BCNet`) trained by cross-entropy
on the demonstrations' (x, a) pairs, Adam (lr 0.003), minibatches of 128,
seeded. The training set is the multiset of demonstrated pairs: pair (x, a)
appears n(x, a) times (``demos.counts(product)``), the same set the seed builds
from its trajectories.
"""

from __future__ import annotations

import functools
import time
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Any, ClassVar, cast

import numpy as np
import torch
from torch import nn

from irl.checkpoint import CheckpointError, build_model, load_checkpoint, save_checkpoint
from irl.models import BCNet, FeatureLayout
from irl.solvers import threads_for
from irl.todirl import (
    MAX_THREADS,
    _check_device,
    _check_int,
    _check_number,
    _progress,
    demo_counts,
)

__all__ = ["BCHistory", "BCOptions", "BehaviourCloning"]

_DTYPES = {"float64": torch.float64, "float32": torch.float32}


@dataclass(frozen=True)
class BCOptions:
    """Options of :class:`BehaviourCloning`.

    Attributes:
        lr: Adam learning rate (the seed: 0.003).
        batch_size: minibatch size (the seed: 128).
        weight_decay: Adam weight decay.
        eval_every: compute L_φ on the training product every k epochs (0: never).
        device: torch device (None: CPU).
        dtype: ``"float32"`` (default) or ``"float64"``.
        progress: show a progress bar.
        threads: torch CPU threads during training (None: 1; minibatches of 128 are too
            small to gain from more).
    """

    lr: float = 0.003
    batch_size: int = 128
    weight_decay: float = 0.0
    eval_every: int = 10
    device: str | None = None
    dtype: str = "float32"
    progress: bool = True
    threads: int | None = None

    def __post_init__(self) -> None:
        if isinstance(self.dtype, torch.dtype):
            names = {v: k for k, v in _DTYPES.items()}
            object.__setattr__(self, "dtype", names.get(self.dtype, str(self.dtype)))
        if self.dtype not in _DTYPES:
            raise ValueError(f"dtype must be 'float32' or 'float64', got {self.dtype!r}")
        set_ = object.__setattr__
        set_(self, "device", _check_device(self.device))
        set_(self, "lr", _check_number("lr", self.lr, positive=True))
        set_(self, "weight_decay", _check_number("weight_decay", self.weight_decay))
        set_(self, "batch_size", _check_int("batch_size", self.batch_size, low=1))
        set_(self, "eval_every", _check_int("eval_every", self.eval_every, low=0))
        if self.threads is not None:
            set_(self, "threads", _check_int("threads", self.threads, low=1, high=MAX_THREADS))


@dataclass
class BCHistory:
    """What :meth:`BehaviourCloning.fit` records, per epoch.

    Attributes:
        loss: mean cross-entropy (3.10) over the epoch's minibatches.
        accuracy: fraction of demonstrated pairs whose action is the argmax, after the epoch.
        l_phi: ``(epoch, L_φ)`` on the training product.
        wall_time: seconds since the start of ``fit``, after each epoch.
    """

    loss: list[float] = field(default_factory=list)
    accuracy: list[float] = field(default_factory=list)
    l_phi: list[tuple[int, float]] = field(default_factory=list)
    wall_time: list[float] = field(default_factory=list)


def _pairs(counts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The multiset of demonstrated (x, a) pairs: each repeated n(x, a) times."""
    rounded = np.rint(counts)
    if not np.allclose(rounded, counts):
        raise ValueError("behaviour cloning needs integer demonstration counts")
    xs, acts = np.nonzero(rounded)
    reps = rounded[xs, acts].astype(np.int64)
    return np.repeat(xs, reps), np.repeat(acts, reps)


class BehaviourCloning:
    """Memory-based BC: a CNN policy on (obs(s), q), cross-entropy on demonstrated pairs.

    ``obs(s)`` is reshaped by ``product.mdp.feature_shape`` (e.g. (5, 3, 3)); without
    one, features are read as (d, 1, 1) and the convolutions are 1×1 (see
    :class:`~irl.models.BCNet`).

    Args:
        seed: seeds the initialisation and the minibatch order.
        **options: see :class:`BCOptions`.
    """

    kind: ClassVar[str] = "BehaviourCloning"

    def __init__(self, seed: int = 0, **options: Any) -> None:
        known = {f.name for f in fields(BCOptions)}
        unknown = sorted(set(options) - known)
        if unknown:
            raise TypeError(f"unknown option(s) {unknown}; valid options: {sorted(known)}")
        self.seed = int(seed)
        self.options = BCOptions(**options)
        self.model: BCNet | None = None
        self.layout: FeatureLayout | None = None

    @property
    def device(self) -> torch.device:
        return torch.device(self.options.device or "cpu")

    @property
    def _dtype(self) -> torch.dtype:
        return _DTYPES[self.options.dtype]

    def _image_shape(self, layout: FeatureLayout) -> tuple[int, int, int]:
        shape = layout.feature_shape
        if shape is None:
            return (max(layout.feature_dim, 1), 1, 1)
        if len(shape) == 2:
            return (1, int(shape[0]), int(shape[1]))
        if len(shape) != 3:
            raise ValueError(f"feature_shape {shape} is not (C, H, W) or (H, W)")
        return (int(shape[0]), int(shape[1]), int(shape[2]))

    def _inputs(self, product: Any) -> tuple[torch.Tensor, torch.Tensor]:
        feats = np.asarray(product.features, dtype=np.float64)
        if feats.shape[1] == 0:
            feats = np.zeros((feats.shape[0], 1))
        obs = torch.from_numpy(np.ascontiguousarray(feats)).to(self.device, self._dtype)
        q = torch.from_numpy(np.asarray(product.dfa_onehot(), dtype=np.float64))
        return obs, q.to(self.device, self._dtype)

    def fit(
        self, product: Any, demos: Any, epochs: int = 100, *, progress: bool | None = None
    ) -> BCHistory:
        """Train by minibatch Adam on the cross-entropy of demonstrated actions (3.10).

        Args:
            product: the task product.
            demos: ``Demonstrations`` or an (N, A) integer count array.
            epochs: passes over the demonstrated pairs.
            progress: override the ``progress`` option.

        Returns:
            The :class:`BCHistory`.

        Raises:
            ValueError: demos that do not fit the product, non-integer counts.
            LayoutError: a product that does not fit an already trained network.
            FloatingPointError: a NaN/inf loss, naming the epoch.
        """
        counts = demo_counts(product, demos)
        layout = FeatureLayout.of(product)
        if self.layout is None:
            self.layout = layout
            with torch.random.fork_rng(devices=[]):
                torch.manual_seed(self.seed)
                self.model = BCNet(
                    self._image_shape(layout), layout.num_dfa_states, layout.num_actions
                )
        else:
            self.layout.check(product, what="this BehaviourCloning")
        model = self.model
        assert model is not None  # set together with self.layout
        model.to(self.device, self._dtype)
        o = self.options
        xs, acts = _pairs(counts * ~np.asarray(product.absorbing, bool)[:, None])
        obs_all, q_all = self._inputs(product)
        x_t = torch.from_numpy(xs).to(self.device)
        a_t = torch.from_numpy(acts).to(self.device)
        optimizer = torch.optim.Adam(model.parameters(), lr=o.lr, weight_decay=o.weight_decay)
        generator = torch.Generator().manual_seed(self.seed)
        loss_fn = nn.CrossEntropyLoss()
        history = BCHistory()
        bar = _progress(int(epochs), o.progress if progress is None else progress, self.kind)
        start = time.perf_counter()
        try:
            for epoch in range(1, int(epochs) + 1):
                with threads_for(0, self.device, o.threads):  # minibatches: small work
                    order = torch.randperm(xs.size, generator=generator).to(self.device)
                    total, batches = 0.0, 0
                    model.train()
                    for lo in range(0, xs.size, o.batch_size):
                        idx = x_t[order[lo : lo + o.batch_size]]
                        target = a_t[order[lo : lo + o.batch_size]]
                        optimizer.zero_grad(set_to_none=True)
                        loss = loss_fn(model(obs_all[idx], q_all[idx]), target)
                        if not bool(torch.isfinite(loss)):
                            raise FloatingPointError(f"epoch {epoch}: the BC loss is {loss.item()}")
                        loss.backward()
                        optimizer.step()
                        total += float(loss.detach())
                        batches += 1
                    with torch.no_grad():
                        pred = model(obs_all[x_t], q_all[x_t]).argmax(dim=1)
                        accuracy = float((pred == a_t).to(torch.float64).mean())
                history.loss.append(total / max(batches, 1))
                history.accuracy.append(accuracy)
                history.wall_time.append(time.perf_counter() - start)
                if o.eval_every and (epoch % o.eval_every == 0 or epoch == epochs):
                    from irl.evaluation import task_performance

                    _, l_phi = task_performance(product, self.policy(product))
                    history.l_phi.append((epoch, float(l_phi)))
                bar.update(1)
        finally:
            bar.close()
        return history

    def policy(self, product: Any) -> np.ndarray:
        """Softmax of the network's action scores on every product state, shape (N, A)
        (uniform on absorbing states), for the training product or any product with
        the same feature layout and DFA.

        Raises:
            LayoutError: the product does not match the network.
        """
        if self.model is None or self.layout is None:
            raise RuntimeError("BehaviourCloning is not fitted: call fit() or load() first")
        self.layout.check(product, what="this BehaviourCloning")
        obs, q = self._inputs(product)
        self.model.eval()
        with torch.no_grad():
            pi = torch.softmax(self.model(obs, q).to(torch.float64), dim=1).cpu().numpy()
        pi[np.asarray(product.absorbing, bool)] = 1.0 / pi.shape[1]
        return pi

    def save(self, path: str | Path, *, overwrite: bool = False) -> Path:
        """Write weights + configuration (network shape, DFA fingerprint, layout), atomically.

        Raises:
            FileExistsError: if ``path`` exists and ``overwrite`` is False.
        """
        if self.model is None or self.layout is None:
            raise RuntimeError("BehaviourCloning is not fitted: nothing to save")
        config = {
            "seed": self.seed,
            "options": asdict(self.options),
            "layout": self.layout.to_json(),
            "task": {"dfa_fingerprint": self.layout.dfa_fingerprint},
            "model": {"class": "BCNet", "feature_shape": list(self.model.feature_shape)},
        }
        return save_checkpoint(
            path,
            kind=self.kind,
            config=config,
            state_dict=self.model.state_dict(),
            overwrite=overwrite,
        )

    @classmethod
    def load(cls, path: str | Path, **options: Any) -> BehaviourCloning:
        """Read a checkpoint written by :meth:`save` (``options`` override saved ones).

        Raises:
            CheckpointError: unreadable, another kind, or weights that do not fit.
        """
        config, state = load_checkpoint(path, kind=cls.kind)
        try:
            saved = {**config["options"], **options}
            engine = cls(seed=config["seed"], **saved)
            layout = FeatureLayout.from_json(config["layout"])
            shape = tuple(int(k) for k in config["model"]["feature_shape"])
            sizes = [*shape, layout.num_dfa_states, layout.num_actions]
        except (KeyError, TypeError, ValueError) as err:
            raise CheckpointError(f"{path}: bad configuration ({err})") from None
        model = cast(
            BCNet,
            build_model(
                path,
                functools.partial(BCNet, shape, layout.num_dfa_states, layout.num_actions),
                state,
                args=sizes,
                where="the BC network",
            ),
        )
        model.to(engine.device, engine._dtype)
        try:
            model.load_state_dict(state)
        except RuntimeError as err:
            raise CheckpointError(f"{path}: weights do not fit the BC network: {err}") from None
        engine.model = model.to(engine.device, engine._dtype)
        engine.layout = layout
        return engine
