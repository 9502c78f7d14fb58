"""Checkpoint files: model weights plus a JSON configuration, written atomically.

A checkpoint is one ``torch.save`` file holding only plain types and tensors::

    {"format": "todirl-checkpoint", "version": 2, "kind": "TODIRL" | "MaxEntIRL" | ...,
     "config": "<JSON text>", "state_dict": {name: tensor}, "sha256": "<hex digest>"}

so it loads with ``torch.load(..., weights_only=True)`` (no pickled code runs).
The configuration records the network shape, the task (name, DFA fingerprint)
and the feature layout; the models check them against every product they are
applied to (:meth:`irl.models.FeatureLayout.check`).

What a file may not do, whatever it holds:

* change silently: ``sha256`` covers the kind, the configuration text and every
  weight's name, dtype, shape and bytes; a mismatch (a flipped bit) is refused.
  Version 1 files (before the checksum) still load, with a warning;
* hold NaN or infinite weights;
* choose code to run: a model class is looked up among the classes the caller
  allows (:func:`model_class`), never imported from a module the file names;
* ask for more memory than its own weights: :func:`build_model` builds a model
  on torch's ``meta`` device first and compares its weight shapes with the file's.

Saving refuses to replace a file unless ``overwrite=True`` (as
``Demonstrations.save``), and removes the temporary files a killed save of the
same target left behind (:func:`automata.atomic.atomic_writer`, as every save).
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import warnings
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path
from typing import Any

import torch
from torch import nn
from torch.nn.modules.module import (
    register_module_buffer_registration_hook,
    register_module_module_registration_hook,
    register_module_parameter_registration_hook,
)

from automata.atomic import atomic_writer
from automata.errors import TodirlError

__all__ = [
    "CHECKPOINT_FORMAT",
    "CHECKPOINT_VERSION",
    "CheckpointError",
    "build_model",
    "load_checkpoint",
    "model_class",
    "save_checkpoint",
    "weights_digest",
]

CHECKPOINT_FORMAT = "todirl-checkpoint"
CHECKPOINT_VERSION = 2
_READS_VERSIONS = (1, 2)  # version 1: no checksum


class CheckpointError(TodirlError, ValueError):
    """A checkpoint file that cannot be read, or does not fit what it is loaded into."""


def weights_digest(kind: str, config_text: str, state_dict: dict[str, torch.Tensor]) -> str:
    """The SHA-256 (hex) of a checkpoint's kind, configuration text and weights.

    Each weight contributes its name, dtype, shape and bytes (C order, on the CPU),
    in order of name, so the digest does not depend on how the file was written.
    """
    digest = hashlib.sha256()
    for part in (kind, config_text):
        digest.update(part.encode("utf-8"))
        digest.update(b"\0")
    for name in sorted(state_dict):
        tensor = state_dict[name].detach().cpu().contiguous()
        header = f"{name}\0{tensor.dtype}\0{tuple(tensor.shape)}\0"
        digest.update(header.encode("utf-8"))
        digest.update(tensor.reshape(-1).view(torch.uint8).numpy().tobytes())
    return digest.hexdigest()


def save_checkpoint(
    path: str | os.PathLike[str],
    *,
    kind: str,
    config: dict[str, Any],
    state_dict: dict[str, torch.Tensor],
    overwrite: bool = False,
) -> Path:
    """Write a checkpoint atomically (a temporary file in the same folder, then ``os.replace``).

    Args:
        path: destination file.
        kind: the model class name, checked on load.
        config: JSON-able configuration.
        state_dict: the module's weights (moved to CPU).
        overwrite: allow replacing an existing file.

    Returns:
        The path written.

    Raises:
        FileExistsError: if ``path`` exists and ``overwrite`` is False.
    """
    path = Path(path)
    if path.exists() and not overwrite:
        raise FileExistsError(f"{path} exists; pass overwrite=True to replace it")
    weights = {k: v.detach().cpu().clone() for k, v in state_dict.items()}
    text = json.dumps(config, sort_keys=True)
    payload = {
        "format": CHECKPOINT_FORMAT,
        "version": CHECKPOINT_VERSION,
        "kind": kind,
        "config": text,
        "state_dict": weights,
        "sha256": weights_digest(kind, text, weights),
    }
    with atomic_writer(path) as handle:  # removes what killed saves of path left
        torch.save(payload, handle)
    return path


def load_checkpoint(
    path: str | os.PathLike[str], *, kind: str
) -> tuple[dict[str, Any], dict[str, torch.Tensor]]:
    """Read and validate a checkpoint written by :func:`save_checkpoint`.

    Args:
        path: the file.
        kind: the expected model class name.

    Returns:
        ``(config, state_dict)``.

    Raises:
        CheckpointError: missing or unreadable file, not a todirl checkpoint,
            another version, a checkpoint of another model kind, weights that are
            not named tensors, NaN or infinite weights, or a checksum mismatch.
    """
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"{path}: no such checkpoint file")
    try:
        payload = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as err:  # torch raises several types for corrupt files
        raise CheckpointError(f"{path}: not a readable checkpoint ({err})") from None
    if not isinstance(payload, dict) or payload.get("format") != CHECKPOINT_FORMAT:
        raise CheckpointError(f"{path}: not a todirl checkpoint")
    version = payload.get("version")
    if isinstance(version, bool) or version not in _READS_VERSIONS:
        raise CheckpointError(
            f"{path}: checkpoint version {version!r}, "
            f"this code reads versions {list(_READS_VERSIONS)}"
        )
    if payload.get("kind") != kind:
        raise CheckpointError(f"{path}: a {payload.get('kind')} checkpoint, not a {kind} one")
    text = payload.get("config")
    state = payload.get("state_dict")
    if not isinstance(text, str):
        raise CheckpointError(f"{path}: damaged configuration (not a JSON text)")
    if not isinstance(state, dict) or not all(
        isinstance(k, str) and isinstance(v, torch.Tensor) for k, v in state.items()
    ):
        raise CheckpointError(f"{path}: damaged weights (not a dict of named tensors)")
    if version == 1:
        warnings.warn(
            f"{path}: a version 1 checkpoint has no checksum; its weights are not verified "
            "(save it again to add one)",
            UserWarning,
            stacklevel=2,
        )
    elif payload.get("sha256") != weights_digest(kind, text, state):
        raise CheckpointError(
            f"{path}: the checksum does not match the weights and configuration "
            "(the file was damaged or edited)"
        )
    for name, tensor in state.items():
        inexact = tensor.is_floating_point() or tensor.is_complex()
        if inexact and not bool(torch.isfinite(tensor).all()):
            raise CheckpointError(f"{path}: weight {name!r} holds NaN or infinite values")
    try:
        config = json.loads(text)
    except json.JSONDecodeError as err:
        raise CheckpointError(f"{path}: damaged configuration ({err})") from None
    if not isinstance(config, dict):
        raise CheckpointError(f"{path}: damaged configuration (not a JSON object)")
    return config, state


def model_class(
    path: str | os.PathLike[str],
    module: Any,
    qualname: Any,
    allowed: Iterable[type[nn.Module]],
) -> type[nn.Module]:
    """The class a checkpoint names, found among ``allowed`` (nothing is imported).

    Args:
        path: the checkpoint, named in errors.
        module: the class's ``__module__`` as the file has it.
        qualname: the class's ``__qualname__`` as the file has it.
        allowed: the classes the caller accepts.

    Raises:
        CheckpointError: if no allowed class has that module and name.
    """
    for cls in allowed:
        if cls.__module__ == module and cls.__qualname__ == qualname:
            return cls
    raise CheckpointError(
        f"{path}: holds a reward model of class {module}.{qualname}, which is not among the "
        "classes allowed (a checkpoint never imports a module its file names); pass "
        "model_classes=[that class] or reward_model=<an instance> to load it"
    )


def build_model(
    path: str | os.PathLike[str],
    build: Callable[[], nn.Module],
    state_dict: dict[str, torch.Tensor],
    *,
    args: Any = None,
    where: str = "the reward model",
    input_width: int = 0,
) -> nn.Module:
    """Builds a model from a checkpoint's configuration, no larger than the file's weights.

    Every integer in ``args`` (the constructor arguments the file gives) must be at
    most the number of weight entries the file holds (a width or a count of heads
    larger than that cannot describe these weights), or at most ``input_width`` (the
    input width the file's own layout declares: a model may read past inputs it has
    no weight for, as a reward of the DFA state alone does); then the model is built on
    torch's ``meta`` device (no memory) and its weight names and shapes compared
    with the file's; only then is it built for real (torch's global random state
    is left as it was).

    Building on the meta device costs no memory but still one Python object per
    module: it is stopped once it registers more modules and tensors than a model
    of the file's weight tensors can have (a count of heads from the file).

    Raises:
        CheckpointError: an argument too large, a build that registers too much, a
            model the constructor refuses, or weights of other names or shapes than
            the file's.
    """
    entries = sum(t.numel() for t in state_dict.values())
    for value in _integers(args):
        if value > max(entries, input_width):
            raise CheckpointError(
                f"{path}: {where} asks for a size {value}, more than the {entries} weight "
                f"entries the file holds and its layout's input width {input_width}"
            )
    budget = _REGISTRATIONS_PER_TENSOR * len(state_dict) + _REGISTRATIONS_SLACK
    try:
        with torch.device("meta"), _registration_budget(budget):
            shell = build()
    except _OverBudget:
        raise CheckpointError(
            f"{path}: building {where} registers more than {budget} modules, parameters "
            f"and buffers, for a file of {len(state_dict)} weight tensors"
        ) from None
    except Exception as err:  # a constructor refusing its arguments may raise any type
        raise CheckpointError(f"{path}: cannot rebuild {where}: {err}") from None
    want = {k: tuple(v.shape) for k, v in shell.state_dict().items()}
    have = {k: tuple(v.shape) for k, v in state_dict.items()}
    if want != have:
        diff = sorted(set(want.items()) ^ set(have.items()))[:3]
        raise CheckpointError(
            f"{path}: weights do not fit {where}: it has {len(want)} tensors, the file "
            f"{len(have)}; first differences (name, shape): {diff}"
        )
    with torch.random.fork_rng(devices=[]):
        return build()


#: building a model on the meta device may register at most this many modules,
#: parameters and buffers per weight tensor of the file (plus the slack): each
#: registered tensor is one of the file's, and containers and activations are a few
#: per layer, so a count of heads or layers in the file beyond its weights stops the
#: build at once instead of creating millions of (memory-free) modules
_REGISTRATIONS_PER_TENSOR = 8
_REGISTRATIONS_SLACK = 64


class _OverBudget(Exception):
    """Raised inside a registration hook to stop a model's construction."""


@contextlib.contextmanager
def _registration_budget(limit: int) -> Iterator[None]:
    """Counts every submodule, parameter and buffer registered by any module while the
    block runs, and stops the block (``_OverBudget``) beyond ``limit``."""
    count = 0

    def spend(*_: Any) -> None:
        nonlocal count
        count += 1
        if count > limit:
            raise _OverBudget

    handles = [
        register_module_module_registration_hook(spend),
        register_module_parameter_registration_hook(spend),
        register_module_buffer_registration_hook(spend),
    ]
    try:
        yield
    finally:
        for handle in handles:
            handle.remove()


def _integers(value: Any) -> Iterable[int]:
    """Every int (not bool) inside nested lists, tuples and dict values."""
    if isinstance(value, bool):
        return
    if isinstance(value, int):
        yield value
    elif isinstance(value, (list, tuple)):
        for item in value:
            yield from _integers(item)
    elif isinstance(value, dict):
        for item in value.values():
            yield from _integers(item)
