"""MiniGrid environments as finite MDPs: states, labels from named predicates, view features.

:func:`enumerate_minigrid` runs :func:`automata.envs.enumerate_env` on a MiniGrid
env with a snapshot made for MiniGrid: one *layout* (the grid after
``env.reset(seed=seed)``) is fixed, and a state is

* the agent's cell ``(x, y)`` and direction (0 right, 1 down, 2 left, 3 up);
* what it carries;
* where the layout's movable objects are (keys, balls, boxes — and doors, for
  their state): ``(cell, object, state)`` for each, the object written as its
  MiniGrid ``(type, colour)`` numbers (a box with what it contains), the state
  as MiniGrid's door state (0 open, 1 closed, 2 locked; 0 for the others).

Walls, floor tiles, goals and lava never change. Objects are named by what they
are, never by identity, so the same state of a freshly reset env of the same
layout has the same key (:func:`state_index`). Restoring a snapshot sets these
fields back in place, which is much faster than deep-copying the env
(``snapshot="deepcopy"`` does that instead, for subclasses with state of their
own). During the search MiniGrid's observation (``gen_obs``, most of the cost
of a step) is not computed; the env is reset with ``seed`` afterwards.

The in-place snapshot follows MiniGrid's own ``step``, in which an action changes
the grid only in the cell in front of the agent (pickup, drop, toggle). A
subclass whose ``step`` changes other cells, or keeps state outside the grid,
the agent and what it carries, needs ``snapshot="deepcopy"``.

**Predicates** (the names a task file uses as atoms; docs/environments.md):

==========================  =================================================
``carrying``                the agent carries something
``carrying_<obj>``          ... an object matching ``<obj>``
``<door>_open``             some door matching ``<door>`` is open (also
                            ``_closed``, ``_locked``)
``on_<obj>``                the agent's cell holds ``<obj>`` (goal, lava,
                            floor, an open door); ``at_goal`` = ``on_goal``
``facing_<obj>``            the cell in front of the agent holds ``<obj>``
``next_to_<obj>``           one of the 4 cells beside the agent holds ``<obj>``
==========================  =================================================

``<obj>`` is a MiniGrid type (``key``, ``ball``, ``box``, ``door``, ``goal``,
``lava``, ``floor``, ``wall``) or a colour and a type (``yellow_key``,
``red_floor``); ``<door>`` is ``door`` or ``<colour>_door``.

**Features** (``view``): the egocentric view MiniGrid's agent sees (its
``gen_obs()["image"]``, occlusion included), ``view`` cells wide, or the full
grid with the agent in it (``view="full"``, as MiniGrid's ``FullyObsWrapper``).
Each cell is one-hot over object type (11), colour (6) and state (4) —
``NUM_CHANNELS = 21`` channels, colour and state left at 0 on unseen and empty
cells — laid out as ``feature_shape = (21, rows, columns)`` for a CNN
(``irl.models.BCNet``); in the egocentric view the agent is at the bottom row,
middle column, facing up.

**Start states** (``start``): ``"reset"`` — the reset state of the layout, with
probability 1 (the default); ``"room"`` — uniform over every empty cell of the
agent's room (the cells reachable from the reset cell without crossing a wall
or a door: where MiniGrid's DoorKey generator may put the agent) and the 4
directions; or an explicit ``{(x, y, direction): probability}``.

Needs MiniGrid: ``pip install "todirl[minigrid]"``.
"""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import operator
import weakref
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from typing import Any, Literal

import numpy as np

from automata.envs import enumerate_env
from automata.errors import MDPError
from automata.mdp import DEFAULT_GAMMA, FiniteMDP, Label
from automata.minigrid_features import (
    NUM_CHANNELS,
    egocentric,
    full_view,
    minigrid_constants,
    onehot,
)

Snapshot = tuple[int, int, int, Any, tuple[tuple[int, Any, int], ...]]
"""A MiniGrid state: ``(x, y, direction, carried object or None, ((cell, object, state), ...))``."""

View = int | Literal["full"] | None
"""Features: an egocentric view this many cells wide (odd), the full grid, or none."""

Start = Literal["reset", "room"] | Mapping[tuple[int, int, int], float]
"""Start states: the reset state, the agent's room (all directions), or explicit poses."""

MOVABLE = frozenset({"door", "key", "ball", "box"})
"""Object types whose place or state can change (doors for their state)."""

DEFAULT_ACTIONS = (0, 1, 2, 3, 5)
"""MiniGrid's left, right, forward, pickup and toggle. Left out: ``drop`` (4), with
which a key can lie on any cell (a DoorKey-16x16 layout grows from about 2 700 to
over 350 000 states), and ``done`` (6), which does nothing."""

DIRECTIONS = ("right", "down", "left", "up")

DOOR_STATES = ("open", "closed", "locked")
_PLACES = ("on", "facing", "next_to")


# ------------------------------------------------------------------ snapshots


def _describe(obj: Any, types: Mapping[str, int], colours: Mapping[str, int]) -> Any:
    """An object as ``(type, colour)`` numbers, a box as ``(type, colour, contents)``."""
    if obj.type == "box" and obj.contains is not None:
        return (types["box"], colours[obj.color], _describe(obj.contains, types, colours))
    return (types[obj.type], colours[obj.color])


def _door_state(obj: Any) -> int:
    if obj.type != "door":
        return 0
    return 0 if obj.is_open else 2 if obj.is_locked else 1


class Layout:
    """The fixed part of one MiniGrid layout and the snapshots of its states.

    Built from an env right after ``reset``: it keeps the static objects (walls,
    goals, lava, floor) as the *background*, and every movable object (with the
    contents of boxes) in a pool, to be put back by :meth:`restore`.

    Attributes:
        width, height: the grid's size.
        tag: a short hash of the static objects, which starts every state name,
            so that a state of another layout is not mistaken for one of this.
    """

    def __init__(self, env: Any) -> None:
        constants = minigrid_constants()
        self.types: dict[str, int] = constants.OBJECT_TO_IDX
        self.colours: dict[str, int] = constants.COLOR_TO_IDX
        self.type_names = {v: k for k, v in self.types.items()}
        self.colour_names = {v: k for k, v in self.colours.items()}
        grid = env.grid
        self.width, self.height = int(grid.width), int(grid.height)
        self.background: list[Any] = [
            None if obj is None or obj.type in MOVABLE else obj for obj in grid.grid
        ]
        self.door_cells = [
            i for i, obj in enumerate(grid.grid) if obj is not None and obj.type == "door"
        ]
        self.pool: dict[Any, list[Any]] = {}  # description -> object instances
        self._described: dict[int, Any] = {}  # id(object) -> description, for the pool
        for obj in [*grid.grid, env.carrying]:
            while obj is not None and obj.type in MOVABLE:
                self._add_to_pool(obj)
                obj = obj.contains
        self.static = np.zeros((self.width, self.height, 3), dtype=np.uint8)  # [x, y]
        self.static[:, :, 0] = self.types["empty"]
        for i, obj in enumerate(self.background):
            if obj is not None:
                self.static[i % self.width, i // self.width] = obj.encode()
        self.static.flags.writeable = False
        digest = hashlib.sha1(self.static.tobytes() + bytes([self.width, self.height % 256]))
        self.tag = digest.hexdigest()[:8]
        self._cells = range(self.width * self.height)
        self._grid: Any = None  # the grid whose objects _placed describes
        self._placed: dict[int, Any] = {}  # cell -> movable object, in the state last seen
        self._pose: tuple[int, int, int] | None = None  # the agent's pose in that state
        self._objects: tuple[tuple[int, Any, int], ...] | None = None  # its key part, if known

    def _add_to_pool(self, obj: Any) -> None:
        desc = _describe(obj, self.types, self.colours)
        self.pool.setdefault(desc, []).append(obj)
        self._described[id(obj)] = desc

    def _desc(self, obj: Any) -> Any:
        desc = self._described.get(id(obj))
        return _describe(obj, self.types, self.colours) if desc is None else desc

    # --------------------------------------------------------- key / restore
    #
    # The fast path follows MiniGrid's step: an action changes the grid only in
    # the cell in front of the agent (pickup, drop, toggle). The layout remembers
    # which of its objects sits in which cell (``_placed``) for the state the env
    # was last put in or seen in, so a key after a step looks at one cell, and a
    # restore rewrites only the cells that differ.

    def _track(self, env: Any) -> dict[int, Any]:
        """Finds the movable objects in the env's grid (cells that differ from the background)."""
        cells = env.grid.grid
        placed = {}
        for i in itertools.compress(self._cells, map(operator.is_not, cells, self.background)):
            placed[i] = self._check_movable(i, cells[i])
        self._grid, self._placed, self._objects = env.grid, placed, None
        return placed

    def _check_movable(self, i: int, obj: Any) -> Any:
        if obj is None or obj.type not in MOVABLE:
            raise MDPError(
                f"cell ({i % self.width}, {i // self.width}) changed from "
                f"{self.background[i]!r} to {obj!r}: automata.minigrid follows movable "
                "objects only (keys, balls, boxes, doors)"
            )
        return obj

    def key(self, env: Any) -> Snapshot:
        """The snapshot of the env's current state (it must hold this layout's grid).

        The fast path of the enumeration: it assumes at most one ``step`` since the
        last :meth:`restore` or :meth:`key` on this grid, and looks only at the cell
        that was in front of the agent; on another grid it compares every cell
        with the background (by identity: the layout's own object instances).
        Anywhere else — after several steps, on a freshly reset env — use
        :meth:`scan_key`, which gives the same snapshot.

        Raises:
            MDPError: if a static object is gone or an object appeared that is
                not movable (a ``step`` this adapter does not cover).
        """
        if env.grid is not self._grid or self._pose is None:
            self._track(env)
        else:
            x0, y0, d0 = self._pose
            dx, dy = _STEP[d0]
            fx, fy = x0 + dx, y0 + dy
            if 0 <= fx < self.width and 0 <= fy < self.height:
                f = fy * self.width + fx
                obj = env.grid.grid[f]
                placed = self._placed
                if obj is not placed.get(f):
                    if obj is self.background[f]:
                        placed.pop(f, None)
                    else:
                        placed[f] = self._check_movable(f, obj)
                    self._objects = None
                elif obj is not None and obj.type == "door":
                    self._objects = None  # a toggle may have opened or closed it
        objects = self._objects
        if objects is None:
            objects = self._objects = tuple(
                (i, self._desc(obj), _door_state(obj)) for i, obj in sorted(self._placed.items())
            )
        carrying = env.carrying
        x, y = env.agent_pos
        pose = (int(x), int(y), int(env.agent_dir))
        self._pose = pose
        return (*pose, None if carrying is None else self._desc(carrying), objects)

    def restore(self, env: Any, snapshot: Snapshot) -> None:
        """Puts the env into ``snapshot`` by setting the agent and the movable objects back.

        Raises:
            MDPError: if the snapshot names more objects of a kind than the layout has.
        """
        x, y, direction, carried, wanted = snapshot
        cells = env.grid.grid
        old = self._placed if env.grid is self._grid else self._track(env)
        free = {desc: iter(objs) for desc, objs in self.pool.items()}
        placed = {}
        for i, desc, state in wanted:
            obj = self._take(free, desc)
            placed[i] = cells[i] = obj
            if obj.type == "door":
                obj.is_open, obj.is_locked = state == 0, state == 2
        for i in old:
            if i not in placed:
                cells[i] = self.background[i]
        self._placed, self._objects = placed, wanted
        env.carrying = None if carried is None else self._take(free, carried)
        env.agent_pos = (x, y)
        env.agent_dir = direction
        self._pose = (x, y, direction)

    def scan_key(self, env: Any) -> Snapshot:
        """:meth:`key` by looking at every cell: for any env of this layout (a fresh reset)."""
        out = []
        for i, obj in enumerate(env.grid.grid):
            if obj is not None and obj.type in MOVABLE:
                out.append((i, _describe(obj, self.types, self.colours), _door_state(obj)))
        carrying = env.carrying
        x, y = env.agent_pos
        return (
            int(x),
            int(y),
            int(env.agent_dir),
            None if carrying is None else _describe(carrying, self.types, self.colours),
            tuple(out),
        )

    def _take(self, free: dict[Any, Iterator[Any]], desc: Any) -> Any:
        obj = next(free.get(desc, iter(())), None)
        if obj is None:
            raise MDPError(f"the snapshot has more objects {desc} than the layout has")
        return obj

    # --------------------------------------------------------------- naming

    def describe(self, desc: Any) -> str:
        """``(5, 4)`` -> ``"yellow key"``; a box with its contents."""
        text = f"{self.colour_names[desc[1]]} {self.type_names[desc[0]]}"
        return f"{text} with {self.describe(desc[2])}" if len(desc) == 3 else text

    def name(self, snapshot: Snapshot) -> str:
        """A readable, unique name: layout tag, agent, what it carries, the movable objects."""
        x, y, direction, carried, placed = snapshot
        parts = [
            f"{self.tag}: agent ({x},{y}) {DIRECTIONS[direction]}",
            "carrying " + ("nothing" if carried is None else self.describe(carried)),
        ]
        for i, desc, state in placed:
            where = f"({i % self.width},{i // self.width})"
            door = f" {DOOR_STATES[state]}" if desc[0] == self.types["door"] else ""
            parts.append(f"{self.describe(desc)}{door} at {where}")
        return "; ".join(parts)

    def snapshot_at(self, env: Any, x: int, y: int, direction: int) -> Snapshot:
        """The env's current snapshot with the agent moved to ``(x, y)`` facing ``direction``."""
        _, _, _, carried, placed = self.key(env)
        return (int(x), int(y), int(direction), carried, placed)

    # ------------------------------------------------------------- encoding

    def objects(self, snapshot: Snapshot) -> dict[int, tuple[Any, int]]:
        """``{cell: (description, state)}`` of the movable objects of a snapshot."""
        return {i: (desc, state) for i, desc, state in snapshot[4]}

    def encodings(self, snapshots: Sequence[Snapshot]) -> np.ndarray:
        """MiniGrid's ``grid.encode()`` of each snapshot's grid, ``(S, width, height, 3)`` uint8."""
        grids = np.repeat(self.static[None], len(snapshots), axis=0)
        cells = [(s, i, d[0], d[1], st) for s, snap in enumerate(snapshots) for i, d, st in snap[4]]
        if cells:
            s, i, kind, colour, state = np.array(cells, dtype=np.int64).T
            grids[s, i % self.width, i // self.width] = np.stack([kind, colour, state], axis=1)
        return grids

    def room(self, x: int, y: int) -> list[tuple[int, int]]:
        """The cells reachable from ``(x, y)`` (itself included) without crossing a wall or a door.

        Cells holding objects are included: the caller keeps the empty ones.
        """
        blocked = (self.static[:, :, 0] == self.types["wall"]).tolist()  # [x][y]
        for i in self.door_cells:
            blocked[i % self.width][i // self.width] = True
        seen = {(x, y)}
        todo = [(x, y)]
        while todo:
            cx, cy = todo.pop()
            for nx, ny in ((cx + 1, cy), (cx - 1, cy), (cx, cy + 1), (cx, cy - 1)):
                inside = 0 <= nx < self.width and 0 <= ny < self.height
                if inside and (nx, ny) not in seen and not blocked[nx][ny]:
                    seen.add((nx, ny))
                    todo.append((nx, ny))
        return sorted(seen)


# --------------------------------------------------------------- predicates

Predicate = Callable[["Layout", Snapshot], bool]
"""A predicate of a MiniGrid state, read from the layout and the snapshot."""


def _matcher(text: str, layout: Layout) -> Callable[[Any], bool] | None:
    """``"yellow_key"`` -> a test on ``(type, colour)`` descriptions; None if not an object."""
    types, colours = layout.types, layout.colours
    colour, _, kind = text.rpartition("_")
    if kind not in types or kind in ("unseen", "empty", "agent"):
        return None
    if colour and colour not in colours:
        return None
    t, c = types[kind], colours.get(colour)
    if c is None:
        return lambda desc: desc is not None and desc[0] == t
    return lambda desc: desc is not None and desc[0] == t and desc[1] == c


def _cell_desc(layout: Layout, objects: dict[int, tuple[Any, int]], x: int, y: int) -> Any:
    """The ``(type, colour)`` at a cell (None when empty or outside the grid)."""
    if not (0 <= x < layout.width and 0 <= y < layout.height):
        return None
    i = y * layout.width + x
    if i in objects:
        return objects[i][0]
    t, c, _ = layout.static[x, y]
    return None if t == layout.types["empty"] else (int(t), int(c))


_STEP = ((1, 0), (0, 1), (-1, 0), (0, -1))  # DIR_TO_VEC: right, down, left, up


def predicate(name: str, layout: Layout) -> Predicate:
    """The predicate called ``name`` (see the module's table).

    Raises:
        MDPError: for a name outside the vocabulary, listing its forms.
    """
    if name == "carrying":
        return lambda lay, snap: snap[3] is not None
    if name == "at_goal":
        name = "on_goal"
    if name.startswith("carrying_"):
        carried = _matcher(name.removeprefix("carrying_"), layout)
        if carried is not None:
            return lambda lay, snap: carried(snap[3])
    for code, state in enumerate(DOOR_STATES):
        door = name.removesuffix(f"_{state}")
        doors = _matcher(door, layout) if door != name else None
        if doors is not None and door.rpartition("_")[2] == "door":
            return _door_predicate(doors, code)
    for place in _PLACES:
        if name.startswith(place + "_"):
            match = _matcher(name.removeprefix(place + "_"), layout)
            if match is not None:
                return _place_predicate(place, match)
    raise MDPError(
        f"unknown MiniGrid predicate {name!r}; the predicates are carrying, carrying_<obj>, "
        "<door>_open / _closed / _locked, on_<obj>, at_goal, facing_<obj>, next_to_<obj>, "
        "with <obj> a type (key, ball, box, door, goal, lava, floor, wall) or "
        "<colour>_<type> (colours: red, green, blue, purple, yellow, grey)"
    )


def _door_predicate(match: Callable[[Any], bool], code: int) -> Predicate:
    def holds(layout: Layout, snap: Snapshot) -> bool:
        return any(match(desc) and state == code for _, desc, state in snap[4])

    return holds


def _place_predicate(place: str, match: Callable[[Any], bool]) -> Predicate:
    def holds(layout: Layout, snap: Snapshot) -> bool:
        x, y, direction = snap[0], snap[1], snap[2]
        objects = layout.objects(snap)
        if place == "on":
            cells = [(x, y)]
        elif place == "facing":
            dx, dy = _STEP[direction]
            cells = [(x + dx, y + dy)]
        else:
            cells = [(x + dx, y + dy) for dx, dy in _STEP]
        return any(match(_cell_desc(layout, objects, cx, cy)) for cx, cy in cells)

    return holds


LabelSpec = Sequence[str] | Mapping[str, str]
"""Label names: predicate names, or ``{label name: predicate name}`` to rename them."""


def _predicates(labels: LabelSpec, layout: Layout) -> list[tuple[str, Predicate]]:
    if isinstance(labels, str):
        raise MDPError(f"labels must be a list of predicate names, got the string {labels!r}")
    pairs = labels.items() if isinstance(labels, Mapping) else ((n, n) for n in labels)
    return [(label, predicate(pred, layout)) for label, pred in pairs]


_LAYOUTS: dict[int, tuple[weakref.ref[Any], Layout]] = {}
"""The layout of live MiniGrid grid objects, by ``id`` (a reset makes a new grid)."""
_LAYOUTS_KEPT = 64  # grids whose layouts are remembered (the oldest is dropped)


def _remember(grid: Any, layout: Layout) -> None:
    if len(_LAYOUTS) >= _LAYOUTS_KEPT:
        del _LAYOUTS[next(iter(_LAYOUTS))]
    _LAYOUTS[id(grid)] = (weakref.ref(grid), layout)


def layout_of(env: Any) -> Layout:
    """The :class:`Layout` of the env's current grid, cached while that grid lives."""
    base = getattr(env, "unwrapped", env)
    grid = getattr(base, "grid", None)
    if grid is None:
        raise MDPError(f"{type(base).__name__} has no MiniGrid grid; reset the env first")
    found = _LAYOUTS.get(id(grid))
    if found is not None and found[0]() is grid:
        return found[1]
    layout = Layout(base)
    _remember(grid, layout)
    return layout


def label_function(labels: LabelSpec) -> Callable[[Any], Label]:
    """A function ``env -> label`` evaluating named predicates in a MiniGrid env's state.

    For :class:`automata.wrappers.TaskWrapper` and anyone reading labels at run
    time. It looks at the whole grid, so it works on any env and layout (a
    fresh reset too); names are checked on the first call.

    Args:
        labels: predicate names, or ``{label name: predicate name}``.

    Raises:
        MDPError: (on the first call) for a name outside the vocabulary.
    """
    cache: list[list[tuple[str, Predicate]]] = []

    def label(env: Any) -> Label:
        base = getattr(env, "unwrapped", env)
        layout = layout_of(base)
        if not cache:
            cache.append(_predicates(labels, layout))
        snap = layout.scan_key(base)
        return frozenset(name for name, holds in cache[0] if holds(layout, snap))

    return label


# ------------------------------------------------------------- enumeration


@contextmanager
def _no_observations(env: Any) -> Iterator[None]:
    """MiniGrid's ``gen_obs`` returns None for the duration (the search never reads it)."""
    env.gen_obs = _no_observation
    try:
        yield
    finally:
        del env.gen_obs


def _no_observation() -> None:
    return None


def _start_states(layout: Layout, env: Any, start: Start) -> dict[Snapshot, float] | None:
    if isinstance(start, str):
        if start == "reset":
            return None
        if start != "room":
            raise MDPError(f"start must be 'reset', 'room' or {{(x, y, dir): p}}, got {start!r}")
        x, y = (int(v) for v in env.agent_pos)
        cells = [c for c in layout.room(x, y) if env.grid.get(*c) is None]
        p = 1.0 / (4 * len(cells))
        return {layout.snapshot_at(env, cx, cy, d): p for cx, cy in cells for d in range(4)}
    out: dict[Snapshot, float] = {}
    for pose, p in start.items():
        try:
            cx, cy, d = (int(v) for v in pose)
        except (TypeError, ValueError):
            raise MDPError(f"start poses must be (x, y, direction), got {pose!r}") from None
        free = 0 <= cx < layout.width and 0 <= cy < layout.height
        cell = env.grid.get(cx, cy) if free else None
        if not free or not 0 <= d < 4 or (cell is not None and not cell.can_overlap()):
            raise MDPError(f"start pose {pose!r} is not a free cell of the grid and a direction")
        out[layout.snapshot_at(env, cx, cy, d)] = p
    return out


def enumerate_minigrid(
    env: Any,
    *,
    labels: LabelSpec = (),
    view: View = 7,
    start: Start = "reset",
    seed: int | None = None,
    actions: Sequence[int] = DEFAULT_ACTIONS,
    gamma: float = DEFAULT_GAMMA,
    max_states: int = 1_000_000,
    snapshot: Literal["fields", "deepcopy"] = "fields",
    progress: bool | Callable[[int, int], None] = False,
) -> FiniteMDP:
    """Enumerates one layout of a MiniGrid env into a :class:`FiniteMDP` (see the module doc).

    The env is reset with ``seed`` (its layout is the MDP's), searched
    breadth-first by :func:`automata.envs.enumerate_env`, and reset with
    ``seed`` again at the end (with ``seed=None``, put back into MDP state 0
    without a reset, which would draw another layout). State names start with
    the layout's tag.

    Args:
        env: a MiniGrid env (wrapped or not).
        labels: predicate names, or ``{label name: predicate name}``; each state's
            label is the set of those that hold.
        view: features: the egocentric view this many cells wide (odd; MiniGrid's
            own is ``env.agent_view_size``, 7), ``"full"`` for the whole grid, or
            None for no features.
        start: ``"reset"``, ``"room"`` or ``{(x, y, direction): probability}``.
        seed: the layout's seed.
        actions: the env actions, MDP action ``i`` being ``actions[i]``; default
            all but ``done`` (so MDP and env actions have the same numbers).
        gamma: the discount factor.
        max_states: passed to :func:`~automata.envs.enumerate_env`.
        snapshot: ``"fields"`` (set the state back in place) or ``"deepcopy"``
            (deep-copy the env; slow, for subclasses with state of their own;
            with ``start="reset"`` only).
        progress: True for a tqdm bar, or a callback ``(expanded, found)``.

    Returns:
        The MDP, with ``features`` of shape ``(S, 21 * rows * columns)`` and
        ``feature_shape = (21, rows, columns)`` when ``view`` is not None.

    Raises:
        MDPError: for an unknown predicate, a bad ``view`` or ``start``, or any
            error of :func:`~automata.envs.enumerate_env`.
        ImportError: when MiniGrid is not installed.
    """
    minigrid_constants()
    base = getattr(env, "unwrapped", env)
    if not hasattr(base, "gen_obs_grid"):
        raise MDPError(f"{type(base).__name__} is not a MiniGrid env (no gen_obs_grid)")
    odd = isinstance(view, int) and not isinstance(view, bool) and view > 0 and view % 2 == 1
    if view is not None and view != "full" and not odd:
        raise MDPError(f"view must be an odd number of cells, 'full' or None, got {view!r}")
    if snapshot not in ("fields", "deepcopy"):
        raise MDPError(f"snapshot must be 'fields' or 'deepcopy', got {snapshot!r}")
    if snapshot == "deepcopy" and start != "reset":
        raise MDPError("snapshot='deepcopy' starts from the reset state only (start='reset')")
    base.reset(seed=seed)
    layout = Layout(base)
    _remember(base.grid, layout)
    preds = _predicates(labels, layout)
    key = layout.key if snapshot == "fields" else layout.scan_key
    restore = layout.restore if snapshot == "fields" else None
    initial = _start_states(layout, base, start)

    found: list[Snapshot] = []  # the states in MDP order (labels are read once per state)

    def label(env: Any) -> Label:
        snap = key(env)
        found.append(snap)
        return frozenset(name for name, holds in preds if holds(layout, snap))

    names = [a.name for a in base.actions] if hasattr(base, "actions") else None
    with _no_observations(base):
        mdp = enumerate_env(
            base,
            key=key,
            restore=restore,
            labels=label,
            actions=actions,
            action_names=None if names is None else [names[a] for a in actions],
            state_name=layout.name,
            initial=initial,
            reset=False,
            gamma=gamma,
            max_states=max_states,
            progress=progress,
        )
    if seed is None:  # a reset would draw another layout: back to state 0 in place
        layout.restore(base, found[0])
        base.step_count = 0
    else:
        env.reset(seed=seed)  # through the wrappers, so that they know of it
    if view is None:
        return mdp
    feats, shape = features(layout, found, view, bool(base.see_through_walls))
    return dataclasses.replace(mdp, features=feats, feature_shape=shape)


def features(layout: Layout, snapshots: Sequence[Snapshot], view: View, see_through_walls: bool
             ) -> tuple[np.ndarray, tuple[int, int, int]]:  # fmt: skip
    """One-hot view features of many states of one layout (see the module doc).

    Args:
        layout: the states' layout.
        snapshots: the states, ``S`` of them.
        view: an odd view width, or ``"full"``.
        see_through_walls: the env's option (egocentric views only).

    Returns:
        ``(features, feature_shape)``: ``(S, 21 * rows * columns)`` float64 and
        ``(21, rows, columns)``.
    """
    grids = layout.encodings(snapshots)
    poses = np.array([snap[:3] for snap in snapshots], dtype=np.int64).reshape(-1, 3)
    x, y, direction = poses.T
    if view is None:
        raise MDPError("features need a view: an odd width or 'full'")
    if view == "full":
        images = full_view(grids, x, y, direction)
    else:
        carried = np.array(
            [(-1, -1) if snap[3] is None else snap[3][:2] for snap in snapshots], dtype=np.int64
        ).reshape(-1, 2)
        images = egocentric(grids, x, y, direction, int(view), carried, see_through_walls)
    out = onehot(images)
    return out.reshape(out.shape[0], -1), out.shape[1:]


# ----------------------------------------------------------- env -> state


def state_index(mdp: FiniteMDP, env: Any) -> int:
    """The MDP state of a MiniGrid env's current state, for an MDP of :func:`enumerate_minigrid`.

    The env may be any env of the MDP's layout (the one enumerated, or a fresh
    one reset with the same seed); the lookup is by state name.

    Raises:
        MDPError: if the state is not in the MDP — not reached by the enumeration,
            or a state of another layout (the names' layout tags differ).
    """
    from automata.envs import state_index as by_name

    layout = layout_of(env)
    return by_name(mdp, env, key=layout.scan_key, state_name=layout.name)


def product_state(product: Any, env: Any, q: int | None = None) -> int:
    """The product state ``(s, q)`` of a MiniGrid env's current state ``s``.

    Args:
        product: an :class:`automata.ProductMDP` built on an :func:`enumerate_minigrid` MDP.
        env: the env.
        q: the task's DFA state *after* reading the current state's label (what
            :class:`automata.wrappers.TaskWrapper` tracks); None at the start of an
            episode, where it is ``delta(q0, L(s))`` (docs/semantics.md, Semantics 1).

    Returns:
        The product index ``x`` with ``product.states[x] = (s, q)``.

    Raises:
        MDPError: if ``(s, q)`` is not a reachable product state (with ``q=None``:
            if ``s`` is not a start state).
    """
    s = state_index(product.mdp, env)
    if q is None:
        starts = np.flatnonzero((product.states[:, 0] == s) & (product.initial > 0))
        if starts.size != 1:
            raise MDPError(f"MDP state {s} is not a start state of the product; pass q")
        return int(starts[0])
    x = product.index_of(s, q)
    if x is None:
        raise MDPError(f"the pair (s={s}, q={q}) is not a reachable product state")
    return x


__all__ = [
    "DEFAULT_ACTIONS",
    "MOVABLE",
    "NUM_CHANNELS",
    "LabelSpec",
    "Layout",
    "Predicate",
    "Snapshot",
    "Start",
    "View",
    "egocentric",
    "enumerate_minigrid",
    "features",
    "full_view",
    "label_function",
    "layout_of",
    "onehot",
    "predicate",
    "product_state",
    "state_index",
]
