"""Checkpoint files: model weights plus a JSON configuration, written atomically.

A checkpoint is one ``torch.save`` file holding only plain types and tensors::

    {"format": "todirl-checkpoint", "version": 1, "kind": "TODIRL" | "MaxEntIRL" | ...,
     "config": "<JSON text>", "state_dict": {name: tensor}}

so it loads with ``torch.load(..., weights_only=True)`` (no pickled code runs).
The configuration records the network shape, the task (name, DFA fingerprint)
and the feature layout; the models check them against every product they are
applied to (:meth:`irl.models.FeatureLayout.check`).
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import torch

from automata.atomic import atomic_writer

__all__ = [
    "CHECKPOINT_FORMAT",
    "CHECKPOINT_VERSION",
    "CheckpointError",
    "load_checkpoint",
    "save_checkpoint",
]

CHECKPOINT_FORMAT = "todirl-checkpoint"
CHECKPOINT_VERSION = 1


class CheckpointError(ValueError):
    """A checkpoint file that cannot be read, or does not fit what it is loaded into."""


def save_checkpoint(
    path: str | os.PathLike[str],
    *,
    kind: str,
    config: dict[str, Any],
    state_dict: dict[str, torch.Tensor],
) -> Path:
    """Write a checkpoint atomically (a temporary file in the same folder, then ``os.replace``).

    Args:
        path: destination file.
        kind: the model class name, checked on load.
        config: JSON-able configuration.
        state_dict: the module's weights (moved to CPU).

    Returns:
        The path written.
    """
    path = Path(path)
    payload = {
        "format": CHECKPOINT_FORMAT,
        "version": CHECKPOINT_VERSION,
        "kind": kind,
        "config": json.dumps(config, sort_keys=True),
        "state_dict": {k: v.detach().cpu().clone() for k, v in state_dict.items()},
    }
    with atomic_writer(path) as handle:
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
            another version, or a checkpoint of another model kind.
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
    if payload.get("version") != CHECKPOINT_VERSION:
        raise CheckpointError(
            f"{path}: checkpoint version {payload.get('version')!r}, "
            f"this code reads version {CHECKPOINT_VERSION}"
        )
    if payload.get("kind") != kind:
        raise CheckpointError(f"{path}: a {payload.get('kind')} checkpoint, not a {kind} one")
    try:
        config = json.loads(payload["config"])
    except (KeyError, TypeError, json.JSONDecodeError) as err:
        raise CheckpointError(f"{path}: damaged configuration ({err})") from None
    state = payload.get("state_dict")
    if not isinstance(state, dict) or not all(isinstance(v, torch.Tensor) for v in state.values()):
        raise CheckpointError(f"{path}: damaged weights")
    return config, state
