"""Reduced ordered binary decision diagrams (ROBDDs): the one BDD manager of the project.

A :class:`BDD` holds a unique table of nodes and memo tables for its operations.
Nodes are ints: 0 is false, 1 is true; an inner node ``n`` tests variable
``var[n]`` (a smaller index lies nearer the root) and goes on to ``lo[n]`` when
the variable is false, ``hi[n]`` when it is true. Nodes are hash-consed, so two
nodes denote the same boolean function iff they are the same int, and a node's
children always have smaller ids than the node.

Two kinds of instance live in the project: :mod:`automata.guards` keeps one for
the process (guards over atom names, shared by every DFA), and each compilation
of ``spec.progression`` makes its own (its states' residuals over their leaf
formulas), dropped with the compilation. The process-wide one stays bounded by
:meth:`BDD.compact`, which keeps only the nodes reachable from given roots.

The operations recurse once per variable along a path; callers with inputs deeper
than Python's frame limit run them on a deep stack (``automata._deep``).

Example:
    >>> m = BDD()
    >>> a, b = m.mk(0, 0, 1), m.mk(1, 0, 1)
    >>> m.or_(m.and_(a, b), m.and_(a, m.not_(b))) == a
    True
    >>> m.ite(a, b, m.not_(b)) == m.not_(m.xor(a, b))
    True
"""

from __future__ import annotations

from collections.abc import Callable, Iterable

__all__ = ["BDD", "TERMINAL_VAR"]

TERMINAL_VAR = 1 << 30
"""The variable index of the terminals 0 and 1: below every real variable."""


class BDD:
    """One manager: node tables and memoised ``and``/``or``/``xor``/``not``/``ite``.

    The operations are closures over the tables (attributes holding functions), so a
    recursive call costs a cell lookup, not an attribute lookup: this is the inner
    loop of compiling and minimizing. Tables are only ever changed in place, so a
    caller may keep references to ``var``, ``lo`` and ``hi``.

    Attributes:
        var, lo, hi: per node, its variable and its two children (terminals:
            ``TERMINAL_VAR`` and themselves).
        mk: ``mk(var, lo, hi)``, the node testing ``var`` (``lo`` if both children agree).
        and_, or_, xor: binary operations on nodes.
        not_: negation.
        ite: ``ite(f, g, h) = (f & g) | (!f & h)``.
    """

    __slots__ = (
        "_caches",
        "_unique",
        "and_",
        "hi",
        "ite",
        "lo",
        "mk",
        "not_",
        "or_",
        "var",
        "xor",
    )

    var: list[int]
    lo: list[int]
    hi: list[int]
    mk: Callable[[int, int, int], int]
    and_: Callable[[int, int], int]
    or_: Callable[[int, int], int]
    xor: Callable[[int, int], int]
    not_: Callable[[int], int]
    ite: Callable[[int, int, int], int]

    def __init__(self) -> None:
        var: list[int] = [TERMINAL_VAR, TERMINAL_VAR]
        lo: list[int] = [0, 1]
        hi: list[int] = [0, 1]
        unique: dict[tuple[int, int, int], int] = {}
        and_memo: dict[tuple[int, int], int] = {}
        or_memo: dict[tuple[int, int], int] = {}
        xor_memo: dict[tuple[int, int], int] = {}
        not_memo: dict[int, int] = {}
        ite_memo: dict[tuple[int, int, int], int] = {}

        def mk(v: int, low: int, high: int) -> int:
            if low == high:
                return low
            key = (v, low, high)
            node = unique.get(key)
            if node is None:
                node = len(var)
                var.append(v)
                lo.append(low)
                hi.append(high)
                unique[key] = node
            return node

        def not_(u: int) -> int:
            if u < 2:
                return 1 - u
            r = not_memo.get(u)
            if r is None:
                r = mk(var[u], not_(lo[u]), not_(hi[u]))
                not_memo[u] = r
                not_memo[r] = u
            return r

        def and_(u: int, v: int) -> int:
            if u == 0 or v == 0:
                return 0
            if u == 1:
                return v
            if v == 1 or u == v:
                return u
            if u > v:
                u, v = v, u
            key = (u, v)
            r = and_memo.get(key)
            if r is None:
                x, y = var[u], var[v]
                if x == y:
                    r = mk(x, and_(lo[u], lo[v]), and_(hi[u], hi[v]))
                elif x < y:
                    r = mk(x, and_(lo[u], v), and_(hi[u], v))
                else:
                    r = mk(y, and_(u, lo[v]), and_(u, hi[v]))
                and_memo[key] = r
            return r

        def or_(u: int, v: int) -> int:
            if u == 1 or v == 1:
                return 1
            if u == 0:
                return v
            if v == 0 or u == v:
                return u
            if u > v:
                u, v = v, u
            key = (u, v)
            r = or_memo.get(key)
            if r is None:
                x, y = var[u], var[v]
                if x == y:
                    r = mk(x, or_(lo[u], lo[v]), or_(hi[u], hi[v]))
                elif x < y:
                    r = mk(x, or_(lo[u], v), or_(hi[u], v))
                else:
                    r = mk(y, or_(u, lo[v]), or_(u, hi[v]))
                or_memo[key] = r
            return r

        def xor(u: int, v: int) -> int:
            if u == v:
                return 0
            if u == 0:
                return v
            if v == 0:
                return u
            if u == 1:
                return not_(v)
            if v == 1:
                return not_(u)
            if u > v:
                u, v = v, u
            key = (u, v)
            r = xor_memo.get(key)
            if r is None:
                x, y = var[u], var[v]
                if x == y:
                    r = mk(x, xor(lo[u], lo[v]), xor(hi[u], hi[v]))
                elif x < y:
                    r = mk(x, xor(lo[u], v), xor(hi[u], v))
                else:
                    r = mk(y, xor(u, lo[v]), xor(u, hi[v]))
                xor_memo[key] = r
            return r

        def ite(f: int, g: int, h: int) -> int:
            if f == 1 or g == h:
                return g
            if f == 0:
                return h
            if g == 1:
                return or_(f, h)
            if h == 0:
                return and_(f, g)
            if g == 0:
                return and_(not_(f), h)
            if h == 1:
                return or_(not_(f), g)
            key = (f, g, h)
            r = ite_memo.get(key)
            if r is None:
                v = min(var[f], var[g], var[h])
                f0, f1 = (lo[f], hi[f]) if var[f] == v else (f, f)
                g0, g1 = (lo[g], hi[g]) if var[g] == v else (g, g)
                h0, h1 = (lo[h], hi[h]) if var[h] == v else (h, h)
                r = mk(v, ite(f0, g0, h0), ite(f1, g1, h1))
                ite_memo[key] = r
            return r

        self.var, self.lo, self.hi, self._unique = var, lo, hi, unique
        self._caches = (and_memo, or_memo, xor_memo, not_memo, ite_memo)
        self.mk, self.not_, self.and_, self.or_, self.xor, self.ite = mk, not_, and_, or_, xor, ite

    def __len__(self) -> int:
        """The number of nodes, terminals included."""
        return len(self.var)

    def cached(self) -> int:
        """The number of memoised operation results."""
        return sum(len(c) for c in self._caches)

    def clear_caches(self) -> None:
        """Forget the memoised results (always safe: they are recomputed on demand)."""
        for cache in self._caches:
            cache.clear()

    def compact(self, roots: Iterable[int]) -> tuple[list[int], list[int]]:
        """Keep only the nodes reachable from ``roots``, renumbered, and only the variables
        they test, renumbered in the same order; the memo tables are cleared.

        Node ids held outside this call are invalid afterwards unless mapped through
        the returned table. Iterative (a chain of any length is fine).

        Returns:
            ``(node_map, old_vars)``: ``node_map[old]`` is the new id of a kept node (-1
            for a dropped one), ``old_vars[new]`` the old index of a kept variable.
        """
        var, lo, hi = self.var, self.lo, self.hi
        keep = bytearray(len(var))
        keep[0] = keep[1] = 1
        stack = [u for u in roots if u > 1]
        while stack:
            u = stack.pop()
            if keep[u]:
                continue
            keep[u] = 1
            for child in (lo[u], hi[u]):
                if not keep[child]:
                    stack.append(child)
        old_vars = sorted({var[u] for u in range(2, len(var)) if keep[u]})
        new_var = {v: i for i, v in enumerate(old_vars)}
        node_map = [-1] * len(var)
        node_map[0], node_map[1] = 0, 1
        new_var_list, new_lo, new_hi = [TERMINAL_VAR, TERMINAL_VAR], [0, 1], [0, 1]
        for u in range(2, len(var)):  # children before parents: ids grow upwards
            if keep[u]:
                node_map[u] = len(new_var_list)
                new_var_list.append(new_var[var[u]])
                new_lo.append(node_map[lo[u]])
                new_hi.append(node_map[hi[u]])
        var[:], lo[:], hi[:] = new_var_list, new_lo, new_hi
        self._unique.clear()
        self._unique.update(((var[u], lo[u], hi[u]), u) for u in range(2, len(var)))
        self.clear_caches()
        return node_map, old_vars
