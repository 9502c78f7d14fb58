"""The small networks the reward wrappers run once a step, as numpy functions.

A torch forward of a two-layer MLP on one row costs far more in per-call overhead
(module dispatch, tensor wrapping, a grad-mode context) than in arithmetic; the same
matrix products in numpy cost a few microseconds. :func:`numpy_forward` turns the
networks whose structure it knows — ``nn.Linear`` / ``nn.ReLU`` in an
``nn.Sequential``, :class:`irl.models.RewardMLP` and
:class:`irl.models.StateOnlyRewardMLP` — into a function of a numpy batch, with
the weights copied at the call (the callers evaluate a copy they own, or a fitted
network that nothing trains on). Any other module gives None, and the caller runs
torch. The arithmetic is torch's, in the weights' dtype, up to the order of the
floating-point sums of a matrix product.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import torch
from torch import nn

from irl.models import RewardMLP, StateOnlyRewardMLP

NumpyForward = Callable[[np.ndarray], np.ndarray]
"""(B, D) inputs (any float dtype) -> (B,) float64 outputs."""

__all__ = ["NumpyForward", "numpy_forward"]


def numpy_forward(module: nn.Module) -> NumpyForward | None:
    """``module``'s forward as a numpy function of (B, D) rows, or None when its
    structure is not one this module knows (module docstring)."""
    layers = _layers(module)
    if layers is None:
        return None
    dtype = next((w.dtype for w, _ in layers if w is not None), np.dtype(np.float64))
    if dtype not in (np.float32, np.float64):
        return None
    width = _input_width(module)

    def forward(x: np.ndarray) -> np.ndarray:
        h = np.asarray(x, dtype=dtype)
        if width is not None:
            h = h[:, :width]
        for weight_t, bias in layers:
            h = np.maximum(h, 0) if weight_t is None else np.dot(h, weight_t) + bias
        return h.reshape(-1).astype(np.float64)

    return forward


Layer = tuple[np.ndarray | None, np.ndarray | None]
"""(W^T, b) of a linear layer; (None, None) for a ReLU."""


def _layers(module: nn.Module) -> list[Layer] | None:
    if type(module) in (RewardMLP, StateOnlyRewardMLP):
        return _layers(module.net)  # type: ignore[arg-type]
    if type(module) is nn.Sequential:
        out: list[Layer] = []
        for child in module:
            inner = _layers(child)
            if inner is None:
                return None
            out += inner
        return out
    if type(module) is nn.Linear:
        with torch.no_grad():
            weight_t = module.weight.detach().cpu().numpy().T.copy()
            bias = (
                module.bias.detach().cpu().numpy().copy()
                if module.bias is not None
                else np.zeros(weight_t.shape[1], dtype=weight_t.dtype)
            )
        return [(weight_t, bias)]
    if type(module) is nn.ReLU:
        return [(None, None)]
    return None


def _input_width(module: nn.Module) -> int | None:
    """The leading columns the module reads (StateOnlyRewardMLP drops the action part)."""
    if isinstance(module, StateOnlyRewardMLP):
        return module.feature_dim + module.num_dfa_states
    return None
