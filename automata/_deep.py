"""Run a recursive computation on a stack deep enough for every documented input size.

The compiler's BDD operations, progression and printers recurse as deep as the
formula is nested, or as the number of BDD variables (atoms, temporal leaves).
Python's default limit of 1 000 frames is reached by inputs the language allows
(a conjunction of 500 atoms, ``exclusive atoms p0 … p999``, ``{a{1000}}``).
Rewriting every memoised recursion with explicit stacks would slow the hot
paths; instead :func:`deep` runs the computation in a worker thread with a
large C stack and a raised recursion limit, and only when the direct call ran
out of frames. The limits users see are checked up front where the input is
read (nesting depth, text size), so a ``RecursionError`` here means an input
beyond them that no check caught: the caller turns it into its own error.
"""

from __future__ import annotations

import sys
import threading
from collections.abc import Callable
from typing import TypeVar

__all__ = ["DEEP_RECURSION_LIMIT", "deep", "run_deep"]

R = TypeVar("R")

DEEP_RECURSION_LIMIT = 200_000
"""Frames allowed in the worker thread (Python frames of 3.11 live on the heap)."""

_STACK_BYTES = 512 << 20
"""The worker's C stack: reserved address space, touched only as deep as it recurses."""

_lock = threading.Lock()  # one deep run at a time: the recursion limit is process-wide
_local = threading.local()


def deep(fn: Callable[..., R], *args: object, **kwargs: object) -> R:
    """``fn(*args, **kwargs)``, retried on a deep stack if it runs out of frames.

    The direct call costs nothing extra; only a call that raises ``RecursionError``
    runs again, from the start, in a thread with a 512 MiB stack and a recursion limit
    of ``DEEP_RECURSION_LIMIT``, while the calling thread waits. ``fn`` must be safe
    to run twice (it may only fill caches on the way). Inside a deep run, nested
    ``deep`` calls are direct.

    Raises:
        RecursionError: the computation is deeper than even the deep stack allows.
        Exception: whatever ``fn`` raises.
    """
    if getattr(_local, "deep", False):
        return fn(*args, **kwargs)
    try:
        return fn(*args, **kwargs)
    except RecursionError:
        pass
    return run_deep(fn, *args, **kwargs)


def run_deep(fn: Callable[..., R], *args: object, **kwargs: object) -> R:
    """``fn(*args, **kwargs)`` on the deep stack at once (for a caller that knows its
    input is deep, to save the direct attempt); direct inside a deep run.

    Raises:
        RecursionError: the computation is deeper than even the deep stack allows.
        Exception: whatever ``fn`` raises.
    """
    if getattr(_local, "deep", False):
        return fn(*args, **kwargs)
    result: list[R] = []
    failure: list[BaseException] = []

    def run() -> None:
        _local.deep = True
        try:
            result.append(fn(*args, **kwargs))
        except BaseException as err:  # handed to the caller's thread
            failure.append(err)

    with _lock:
        old_limit = sys.getrecursionlimit()
        old_stack = threading.stack_size()
        try:
            threading.stack_size(_STACK_BYTES)
            worker = threading.Thread(target=run, name="todirl-deep", daemon=True)
        finally:
            threading.stack_size(old_stack)
        sys.setrecursionlimit(max(old_limit, DEEP_RECURSION_LIMIT))
        try:
            worker.start()
            worker.join()
        finally:
            sys.setrecursionlimit(old_limit)
    if failure:
        raise failure[0]
    return result[0]
