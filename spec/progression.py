"""The compiler's engine: hash-consed formulas, progression and regex derivatives.

Formulas are turned into negation normal form over integer node ids in a
unique table (structurally equal formulas are the same id; ``&`` and ``|`` are
flattened, sorted and deduplicated, ``true``/``false`` absorbed, ``x & !x`` for
literals folded). A state's residual is a boolean combination of *leaves*
(atoms and temporal nodes); it is kept as a reduced ordered BDD over the
leaves, so residuals equal as boolean functions of their leaves are the same
node. That keeps the states finite (finitely many leaves, hence finitely many
functions of them) where syntactic simplification alone can let residuals
grow forever (``(a W last) W G a``).

Progression (docs/semantics.md, Semantics 3). A formula ``ψ`` speaks about the current
step, which exists. Reading that step's letter ``σ`` leaves an obligation on
the rest of the trace, which may be empty; ``prog(ψ, σ)`` returns it as a pair
``(strong, φ)``: the rest must satisfy ``φ`` at its first step, and
``strong`` says whether the rest must be non-empty. This single pair is exact
because ``X a & X b = X(a & b)``, ``X a | X b = X(a | b)``,
``X a & WX b = X(a & b)`` and ``X a | WX b = WX(a | b)``: every boolean
combination of "next" obligations is one strong (``X``) or weak (``WX``) next.
So ``(strong, φ)`` is a DFA state, accepting iff the rest may be empty
(``not strong``), and the initial state is ``(True, formula)``: the trace must
have a first step, so the initial state never accepts.

Regular expressions progress by Brzozowski derivatives in the same engine: at
a step, ``{r}`` leaves ``{d_σ r}`` on the rest, weak iff ``d_σ r`` accepts the
empty word; ``!{r}`` dually. Regexes live in their own unique table (union
flattened, sorted and deduplicated; concatenation right-nested; ε and ∅
absorbed), which keeps the derivatives finite.

Letters are bit masks over the atoms (bit ``i`` = ``atoms[i]``).
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from typing import Any

from automata.bdd import BDD
from automata.guards import FALSE as G_FALSE
from automata.guards import TRUE as G_TRUE
from automata.guards import Guard, guard_of, node_and, node_branches, node_of, node_or
from automata.transitions import Diagram, DiagramFull
from spec import ast

__all__ = ["Engine", "TooManySuccessors"]

# Formula node kinds.
(
    TRUE,
    FALSE,
    LIT,
    AND,
    OR,
    NEXT,
    WNEXT,
    EVENTUALLY,
    ALWAYS,
    UNTIL,
    RELEASE,
    WUNTIL,
    MATCH,
    NMATCH,
) = range(14)
# Regex node kinds.
R_EMPTY, R_EPS, R_LETTER, R_CAT, R_UNION, R_STAR = range(6)

T = 0  # the formula node id of true
F = 1  # the formula node id of false
# Progression results and DFA states: (state BDD << 1) | strong; BDD 1 is true, 0 false.
RES_TRUE = (1 << 1) | 0  # true, the rest may be empty: accept everything from here
RES_FALSE = (0 << 1) | 1  # false, and the rest must be non-empty: the trap


Partition = tuple[tuple[int, int, int, int], ...]  # (guard node, pos, neg, result) parts
_TRUE_PARTITION: Partition = ((1, 0, 0, RES_TRUE),)
_FALSE_PARTITION: Partition = ((1, 0, 0, RES_FALSE),)


def _add(acc: dict[int, tuple[int, int, int, int]], r: int, g: int, pos: int, neg: int) -> None:
    """Merge the part (g, pos, neg, r) into result ``r``'s part of ``acc``."""
    old = acc.get(r)
    if old is None:
        acc[r] = (g, pos, neg, r)
    else:
        acc[r] = (node_or(old[0], g), old[1] & pos, old[2] & neg, r)


def _no_diagram(v: int, lo: int, hi: int) -> int:
    raise RuntimeError("Engine.diagram needs Engine.start_diagram first")


def _no_diagram_both(a: int, b: int) -> int:
    raise RuntimeError("Engine.diagram needs Engine.start_diagram first")


class TooManySuccessors(Exception):
    """A state has more than ``Engine.successor_limit`` successors: raised while its
    successors are still being computed (``Engine.psym``), not after all of them are.

    Attributes:
        limit: the limit that was passed.
    """

    def __init__(self, limit: int) -> None:
        super().__init__(f"more than {limit} successors")
        self.limit = limit


class Engine:
    """One compilation's tables: formulas, regexes and their memoised operations.

    Args:
        atoms: the alphabet's atoms; ``atoms[i]`` is bit ``i`` of a letter mask.
    """

    def __init__(self, atoms: tuple[str, ...]) -> None:
        self.atoms = atoms
        self.index = {a: i for i, a in enumerate(atoms)}
        self.kind: list[int] = [TRUE, FALSE]
        self.args: list[tuple[int, ...]] = [(), ()]
        self.table: dict[tuple[int, tuple[int, ...]], int] = {}
        self.rkind: list[int] = [R_EMPTY, R_EPS]
        self.rargs: list[tuple[int, ...]] = [(), ()]
        self.rtable: dict[tuple[int, tuple[int, ...]], int] = {}
        self._prog: dict[tuple[int, int], int] = {}
        self._deriv: dict[tuple[int, int], int] = {}
        self._nullable: dict[int, bool] = {0: False, 1: True}
        self._rnonempty: dict[int, int] = {}
        self._upto: dict[int, tuple[int, int]] = {}  # r{0,k} node -> (r, k) (Engine.regex)
        self._tails: dict[int, tuple[tuple[int, ...], int, int] | None] = {}  # Engine._tail
        self._support: dict[int, int] = {}
        self._rfirst: dict[int, int] = {}
        self._nnf: dict[tuple[int, bool], tuple[ast.Formula, int]] = {}
        self._ast: dict[int, ast.Formula] = {}
        self._rast: dict[int, ast.Regex] = {}
        # State BDDs, in this compilation's own manager: variables are leaf formulas
        # (var_leaf[v] is variable v's leaf).
        self.manager = states = BDD()
        self.bvar, self.blo, self.bhi = states.var, states.lo, states.hi
        self._bnode, self.band, self.bor = states.mk, states.and_, states.or_
        self.bnot, self.bite = states.not_, states.ite
        self._bdd: dict[int, int] = {}
        self.var_leaf: list[int] = []
        self._var_of: dict[int, int] = {}
        self._bsupport: dict[int, int] = {}
        self._psym_cache: dict[int, Partition] = {}
        self.successor_limit = sys.maxsize  # psym raises TooManySuccessors past this
        self._guard_atoms: dict[int, int] = {}  # guard node -> its atoms (bit mask)
        self._reduce: dict[tuple[int, int], int] = {}
        self._exists: dict[int, int] = {}  # c -> c with its top variable quantified out
        self._variables: dict[int, int] = {}
        self._canon: dict[int, int] = {}
        self.care = 1  # set from invariants() by the compiler
        self._psym_leaf: dict[int, Partition] = {}
        self._dsym: dict[int, Partition] = {}
        self._neg_lit: dict[int, int] = {}
        self.shared: Diagram | None = None  # start_diagram makes one for Engine.diagram
        self._diagram: dict[int, int] = {}
        self._leaf_diagram: dict[int, int] = {}
        self._ite_diagram_memo: dict[tuple[int, int, int], int] = {}
        self._and_diagram_memo: dict[tuple[int, int], int] = {}
        self._dvar: list[int] = []  # the shared diagram's tables (start_diagram)
        self._dlo: list[int] = []
        self._dhi: list[int] = []
        self._dmk: Callable[[int, int, int], int] = _no_diagram
        self._ite_diagram: Callable[[int, int, int], int] = _no_diagram
        self._and_diagram: Callable[[int, int], int] = _no_diagram_both
        self._diagram_methods: list[Callable[..., int]] = []  # see _diagram_operations
        self._bdd_limit = sys.maxsize  # state BDD nodes the diagram's results may reach
        self._made: set[int] = set()  # the diagram's results so far (Engine.expanding)
        self._made_limit = sys.maxsize

    # ------------------------------------------------------------------ formula table

    def _node(self, kind: int, args: tuple[int, ...]) -> int:
        key = (kind, args)
        node = self.table.get(key)
        if node is None:
            node = len(self.kind)
            self.kind.append(kind)
            self.args.append(args)
            self.table[key] = node
        return node

    def lit(self, atom: int, positive: bool) -> int:
        """The literal ``atoms[atom]`` (or its negation)."""
        node = self._node(LIT, (atom, int(positive)))
        self._neg_lit[node] = self._node(LIT, (atom, int(not positive)))
        return node

    def mk_and(self, children: list[int] | tuple[int, ...]) -> int:
        """``&`` of the children: flattened, deduplicated, sorted, constants absorbed."""
        flat: set[int] = set()
        kind, args = self.kind, self.args
        for c in children:
            k = kind[c]
            if k == AND:
                flat.update(args[c])
            elif k == FALSE:
                return F
            elif k != TRUE:
                flat.add(c)
        if not flat:
            return T
        if len(flat) == 1:
            return next(iter(flat))
        neg = self._neg_lit
        for c in flat:
            if kind[c] == LIT and neg[c] in flat:
                return F
        return self._node(AND, tuple(sorted(flat)))

    def mk_or(self, children: list[int] | tuple[int, ...]) -> int:
        """``|`` of the children: flattened, deduplicated, sorted, constants absorbed."""
        flat: set[int] = set()
        kind, args = self.kind, self.args
        for c in children:
            k = kind[c]
            if k == OR:
                flat.update(args[c])
            elif k == TRUE:
                return T
            elif k != FALSE:
                flat.add(c)
        if not flat:
            return F
        if len(flat) == 1:
            return next(iter(flat))
        neg = self._neg_lit
        for c in flat:
            if kind[c] == LIT and neg[c] in flat:
                return T
        return self._node(OR, tuple(sorted(flat)))

    def mk_match(self, regex: int, positive: bool) -> int:
        """``{regex}`` (or ``!{regex}``) at a step that exists: ∅ and ε match no such suffix."""
        if regex in (0, 1):  # R_EMPTY, R_EPS
            return F if positive else T
        return self._node(MATCH if positive else NMATCH, (regex,))

    # ------------------------------------------------------------------ regex table

    def _rnode(self, kind: int, args: tuple[int, ...]) -> int:
        key = (kind, args)
        node = self.rtable.get(key)
        if node is None:
            node = len(self.rkind)
            self.rkind.append(kind)
            self.rargs.append(args)
            self.rtable[key] = node
        return node

    def r_letter(self, prop: int) -> int:
        return 0 if prop == F else self._rnode(R_LETTER, (prop,))

    def r_cat(self, left: int, right: int) -> int:
        if left == 0 or right == 0:
            return 0
        if left == 1:
            return right
        if right == 1:
            return left
        if self.rkind[left] == R_CAT:  # (a ; b) ; c  =  a ; (b ; c)
            a, b = self.rargs[left]
            return self.r_cat(a, self.r_cat(b, right))
        return self._rnode(R_CAT, (left, right))

    def r_union(self, parts: list[int]) -> int:
        flat: set[int] = set()
        for p in parts:
            if self.rkind[p] == R_UNION:
                flat.update(self.rargs[p])
            elif p != 0:
                flat.add(p)
        if not flat:
            return 0
        if len(flat) == 1:
            return next(iter(flat))
        if self._upto:
            flat = self._drop_shorter_tails(flat)
        return self._rnode(R_UNION, tuple(sorted(flat)))

    def _drop_shorter_tails(self, flat: set[int]) -> set[int]:
        """``flat`` without the members ``x ; r{0,j}`` that a member ``x ; r{0,k}`` with
        ``k > j`` contains (r{0,j} ⊆ r{0,k}). The derivatives of a bounded repetition
        whose body can end in more than one place ((a?;b?){1000}) are unions of such
        tails, one per place: without this they grow with the bound."""
        best: dict[tuple[tuple[int, ...], int], tuple[int, int]] = {}
        kept: set[int] = set()
        for p in flat:
            tail = self._tail(p)
            if tail is None:
                kept.add(p)
                continue
            prefix, body, bound = tail
            known = best.get((prefix, body))
            if known is None or known[1] < bound:
                best[prefix, body] = (p, bound)
        kept.update(p for p, _ in best.values())
        return kept

    def _tail(self, r: int) -> tuple[tuple[int, ...], int, int] | None:
        """``(prefix, body, k)`` when ``r`` is ``prefix ; body{0,k}`` with ``body{0,k}`` one
        of the unrolled repetitions (``Engine.regex``); None otherwise."""
        done = self._tails.get(r)
        if done is None and r not in self._tails:
            upto = self._upto.get(r)
            if upto is not None:
                done = ((), *upto)
            elif self.rkind[r] == R_CAT:
                left, right = self.rargs[r]
                rest = self._tail(right)
                done = None if rest is None else ((left, *rest[0]), rest[1], rest[2])
            self._tails[r] = done
        return done

    def r_star(self, arg: int) -> int:
        if arg in (0, 1):
            return 1
        if self.rkind[arg] == R_STAR:
            return arg
        return self._rnode(R_STAR, (arg,))

    def nullable(self, r: int) -> bool:
        """Whether regex ``r`` matches the empty word."""
        known = self._nullable.get(r)
        if known is not None:
            return known
        kind, args = self.rkind[r], self.rargs[r]
        if kind == R_LETTER:
            value = False
        elif kind == R_CAT:
            value = self.nullable(args[0]) and self.nullable(args[1])
        elif kind == R_UNION:
            value = any(self.nullable(a) for a in args)
        else:  # R_STAR
            value = True
        self._nullable[r] = value
        return value

    def r_nonempty(self, r: int) -> int:
        """A regex of the non-empty words of ``r`` (``r`` minus ε), sharing ``r``'s nodes."""
        if not self.nullable(r):
            return r
        done = self._rnonempty.get(r)
        if done is not None:
            return done
        kind, args = self.rkind[r], self.rargs[r]
        if kind == R_EPS:
            out = 0
        elif kind == R_CAT:  # both nullable: (l - ε) ; r2  |  (r2 - ε)
            left, right = args
            out = self.r_union([self.r_cat(self.r_nonempty(left), right), self.r_nonempty(right)])
        elif kind == R_UNION:
            out = self.r_union([self.r_nonempty(a) for a in args])
        else:  # R_STAR: (r1 - ε) ; r1*
            out = self.r_cat(self.r_nonempty(args[0]), r)
        self._rnonempty[r] = out
        return out

    def deriv(self, r: int, mask: int) -> int:
        """The Brzozowski derivative of regex ``r`` by the letter ``mask``."""
        key = (r, mask)
        done = self._deriv.get(key)
        if done is not None:
            return done
        kind, args = self.rkind[r], self.rargs[r]
        if kind in (R_EMPTY, R_EPS):
            out = 0
        elif kind == R_LETTER:
            out = 1 if self.prog_term(args[0], mask) == RES_TRUE else 0
        elif kind == R_CAT:
            left, right = args
            first = self.r_cat(self.deriv(left, mask), right)
            out = self.r_union([first, self.deriv(right, mask)]) if self.nullable(left) else first
        elif kind == R_UNION:
            out = self.r_union([self.deriv(a, mask) for a in args])
        else:  # R_STAR
            out = self.r_cat(self.deriv(args[0], mask), r)
        self._deriv[key] = out
        return out

    # ------------------------------------------------------------------ from the AST

    def formula(self, node: ast.Formula, negated: bool = False) -> int:
        """The NNF node of ``node`` (of ``!node`` if ``negated``).

        Memoised per AST object (a definition used twice is one object), not by the
        nodes' structural hash, which walks the whole subtree at every level of it."""
        key = (id(node), negated)
        done = self._nnf.get(key)
        if done is None:
            done = (node, self._formula(node, negated))  # kept alive: its id stays its own
            self._nnf[key] = done
        return done[1]

    def _formula(self, node: ast.Formula, neg: bool) -> int:
        f = self.formula
        match node:
            case ast.Atom(name):
                return self.lit(self.index[name], not neg)
            case ast.Const(value):
                return T if value != neg else F
            case ast.Last():  # last = WX false;  !last = X true
                return self._node(NEXT, (T,)) if neg else self._node(WNEXT, (F,))
            case ast.Not(arg):
                return f(arg, not neg)
            case ast.And(left, right):
                parts = [f(left, neg), f(right, neg)]
                return self.mk_or(parts) if neg else self.mk_and(parts)
            case ast.Or(left, right):
                parts = [f(left, neg), f(right, neg)]
                return self.mk_and(parts) if neg else self.mk_or(parts)
            case ast.Implies(left, right):
                if neg:
                    return self.mk_and([f(left), f(right, True)])
                return self.mk_or([f(left, True), f(right)])
            case ast.Iff(left, right):
                a, na, b, nb = f(left), f(left, True), f(right), f(right, True)
                if neg:
                    return self.mk_or([self.mk_and([a, nb]), self.mk_and([na, b])])
                return self.mk_or([self.mk_and([a, b]), self.mk_and([na, nb])])
            case ast.Next(arg):
                return self.mk_next(f(arg, neg), strong=not neg)
            case ast.WeakNext(arg):
                return self.mk_next(f(arg, neg), strong=neg)
            case ast.Eventually(arg):
                return self.mk_unary(ALWAYS if neg else EVENTUALLY, f(arg, neg))
            case ast.Always(arg):
                return self.mk_unary(EVENTUALLY if neg else ALWAYS, f(arg, neg))
            case ast.Until(left, right):  # !(a U b) = !a R !b
                return self.mk_binary(RELEASE if neg else UNTIL, f(left, neg), f(right, neg))
            case ast.Release(left, right):  # !(a R b) = !a U !b
                return self.mk_binary(UNTIL if neg else RELEASE, f(left, neg), f(right, neg))
            case ast.WeakUntil(left, right):
                if neg:  # !(a W b) = !b U (!a & !b)
                    nb = f(right, True)
                    return self.mk_binary(UNTIL, nb, self.mk_and([f(left, True), nb]))
                return self.mk_binary(WUNTIL, f(left), f(right))
            case ast.Match(regex):
                return self.mk_match(self.regex(regex), positive=not neg)
        raise TypeError(f"cannot compile {node!r}")

    def mk_next(self, arg: int, strong: bool) -> int:
        if strong and arg == F:
            return F
        if not strong and arg == T:
            return T
        return self._node(NEXT if strong else WNEXT, (arg,))

    def mk_unary(self, kind: int, arg: int) -> int:
        if arg in (T, F):  # F true = G true = true, F false = G false = false
            return arg
        if self.kind[arg] == kind:  # F F a = F a, G G a = G a
            return arg
        return self._node(kind, (arg,))

    def mk_binary(self, kind: int, left: int, right: int) -> int:
        if right in (T, F):  # a U true = a R true = a W true = true; ... false = ...
            if right == T:
                return T
            if kind == UNTIL:
                return F
            if kind == RELEASE:  # a R false = false (false must hold at the first step)
                return F
            return self.mk_unary(ALWAYS, left)  # a W false = G a
        if kind == UNTIL and left == T:
            return self.mk_unary(EVENTUALLY, right)
        if kind == UNTIL and left == F:
            return right
        if kind == RELEASE and left == F:
            return self.mk_unary(ALWAYS, right)
        if kind == RELEASE and left == T:
            return right
        if kind == WUNTIL and left == T:
            return T
        if kind == WUNTIL and left == F:
            return right
        if left == right:
            return left
        return self._node(kind, (left, right))

    def regex(self, node: ast.Regex) -> int:
        """The regex node of an AST regex (bounded repetitions unrolled)."""
        match node:
            case ast.Letter(formula):
                return self.r_letter(self.formula(formula))
            case ast.Concat(left, right):
                return self.r_cat(self.regex(left), self.regex(right))
            case ast.Union(left, right):
                return self.r_union([self.regex(left), self.regex(right)])
            case ast.Star(arg):
                return self.r_star(self.regex(arg))
            case ast.Repeat(ast.Repeat(inner, 1, None), low, high) if high != 0:
                # k >= low blocks of x+ are the words x^j, j >= low: (x+){m,n} = x{m,} and
                # (x+){0,n} = x* (unrolled, (O1+){1000} took 8 s)
                if low == 0:
                    return self.r_star(self.regex(inner))
                return self.regex(ast.Repeat(inner, low, None))
            case ast.Repeat(arg, low, high):
                r = self.regex(arg)
                if self.nullable(r):
                    # r^k ⊆ r^(k+1) when r matches ε, so r{low,high} = r{0,high} = (r minus
                    # ε){0,high}: unrolled over r itself, each derivative would be a union
                    # of all the shorter tails ((a?){1000}: 1000 per state, cubic time)
                    r, low = self.r_nonempty(r), 0
                # r{low,high} = r ; ... ; r (low times) ; (ε | r ; (ε | r ; ...)) (high-low times)
                tail = self.r_star(r) if high is None else 1
                if high is not None:
                    for k in range(1, high - low + 1):
                        tail = self.r_union([1, self.r_cat(r, tail)])
                        self._upto.setdefault(tail, (r, k))  # tail = r{0,k}
                        self._tails.pop(tail, None)
                for _ in range(low):
                    tail = self.r_cat(r, tail)
                return tail
        raise TypeError(f"cannot compile regex {node!r}")

    # ------------------------------------------------------------------ state BDDs

    def leaf_var(self, t: int) -> int:
        """The BDD variable of a leaf formula (a positive literal or a temporal node)."""
        var = self._var_of.get(t)
        if var is None:
            var = len(self.var_leaf)
            self.var_leaf.append(t)
            self._var_of[t] = var
        return var

    def bdd(self, t: int) -> int:
        """The BDD over leaf variables of formula node ``t``."""
        done = self._bdd.get(t)
        if done is not None:
            return done
        kind, args = self.kind[t], self.args[t]
        if kind == TRUE:
            done = 1
        elif kind == FALSE:
            done = 0
        elif kind in (AND, OR):
            # bottom variables first: each step then adds a node above the others (a
            # conjunction of n atoms is n steps, not n^2 down the chain built so far)
            parts = sorted((self.bdd(c) for c in args), key=self.bvar.__getitem__, reverse=True)
            op = self.band if kind == AND else self.bor
            done = parts[0]
            for part in parts[1:]:
                done = op(done, part)
        elif kind == LIT and not args[1]:
            done = self.bnot(self.bdd(self._neg_lit[t]))
        else:
            done = self._bnode(self.leaf_var(t), 0, 1)
        self._bdd[t] = done
        return done

    # ------------------------------------------------------------------ progression

    def prog(self, u: int, mask: int) -> int:
        """Progress state BDD ``u`` through one step with letter ``mask``.

        Returns:
            ``(φ << 1) | strong`` with ``φ`` a state BDD.
        """
        if u < 2:
            return RES_TRUE if u == 1 else RES_FALSE
        key = (u, mask)
        done = self._prog.get(key)
        if done is not None:
            return done
        lit = self.prog_leaf(self.var_leaf[self.bvar[u]], mask)
        if lit == RES_TRUE:
            done = self.prog(self.bhi[u], mask)
        elif lit == RES_FALSE:
            done = self.prog(self.blo[u], mask)
        else:
            done = self._ite_res(lit, self.prog(self.bhi[u], mask), self.prog(self.blo[u], mask))
        self._prog[key] = done
        return done

    def _and_res(self, x: int, y: int) -> int:
        return (self.band(x >> 1, y >> 1) << 1) | ((x | y) & 1)

    def _or_res(self, x: int, y: int) -> int:
        return (self.bor(x >> 1, y >> 1) << 1) | (x & y & 1)

    def _ite_res(self, x: int, y: int, z: int) -> int:
        """``(x & y) | (!x & z)`` of progression results. ``!(strong, φ)`` is
        ``(weak, !φ)`` and vice versa, so the rest may be empty iff it may for ``y``
        (``x`` weak: an empty rest makes ``x`` true) or for ``z`` (``x`` strong)."""
        return (self.bite(x >> 1, y >> 1, z >> 1) << 1) | ((z if x & 1 else y) & 1)

    def prog_leaf(self, t: int, mask: int) -> int:
        """Progress a leaf formula (positive literal or temporal node) through one step."""
        key = (-1 - t, mask)
        done = self._prog.get(key)
        if done is not None:
            return done
        kind, args = self.kind[t], self.args[t]
        term = self.prog_term
        if kind == LIT:
            done = RES_TRUE if (mask >> args[0]) & 1 else RES_FALSE
        elif kind == NEXT:
            done = (self.bdd(args[0]) << 1) | 1
        elif kind == WNEXT:
            done = self.bdd(args[0]) << 1
        elif kind == EVENTUALLY:  # F a = a | X F a
            done = self._or_res(term(args[0], mask), (self.bdd(t) << 1) | 1)
        elif kind == ALWAYS:  # G a = a & WX G a
            done = self._and_res(term(args[0], mask), self.bdd(t) << 1)
        elif kind == UNTIL:  # a U b = b | (a & X(a U b))
            done = self._or_res(
                term(args[1], mask), self._and_res(term(args[0], mask), (self.bdd(t) << 1) | 1)
            )
        elif kind == RELEASE:  # a R b = b & (a | WX(a R b))
            done = self._and_res(
                term(args[1], mask), self._or_res(term(args[0], mask), self.bdd(t) << 1)
            )
        elif kind == WUNTIL:  # a W b = b | (a & WX(a W b))
            done = self._or_res(
                term(args[1], mask), self._and_res(term(args[0], mask), self.bdd(t) << 1)
            )
        elif kind == MATCH:
            d = self.deriv(args[0], mask)
            done = (self.bdd(self.mk_match(d, True)) << 1) | (0 if self.nullable(d) else 1)
        elif kind == NMATCH:
            d = self.deriv(args[0], mask)
            done = (self.bdd(self.mk_match(d, False)) << 1) | (1 if self.nullable(d) else 0)
        else:  # pragma: no cover - AND/OR/constants are never leaves
            raise AssertionError(f"not a leaf: kind {kind}")
        self._prog[key] = done
        return done

    def prog_term(self, t: int, mask: int) -> int:
        """Progress formula node ``t`` through one step (via its BDD)."""
        return self.prog(self.bdd(t), mask)

    # ------------------------------------------------------------------ canonical states

    def invariants(self, max_nodes: int = 20_000) -> int:
        """The conjunction C of facts valid at every step, one or two per leaf.

        ``b -> a U b``, ``a U b -> a | b``, ``b -> F b``, ``G a -> a``, ``a R b -> b``,
        ``a & b -> a R b``, ``b -> a W b``, ``a W b -> a | b``, and ``F(a & F b) -> F b``,
        ``a U (c & F b) -> F b``. A state ``φ`` is then replaced by ``reduce(φ, C)``,
        which is equal to ``φ`` wherever C holds — everywhere that matters — and is the
        same node for any two states equal under C. So ``(a U (b U c)) | (b U c)`` and
        ``a U (b U c)`` become one state. Gives up (C = true) past ``max_nodes`` BDD
        nodes.
        """
        either = self.bor  # either(!x, y) is the fact x -> y
        # Literals rarely sit in states: facts about them would only cost time.
        facts: list[int] = []
        for t in range(2, len(self.kind)):
            kind, args = self.kind[t], self.args[t]
            if kind not in (EVENTUALLY, ALWAYS, UNTIL, RELEASE, WUNTIL):
                continue
            v = self.bdd(t)
            nv = self.bnot(v)
            lit = [self._top_literal(x) for x in args]
            if kind == EVENTUALLY:
                if not lit[0]:
                    facts.append(either(self.bnot(self.bdd(args[0])), v))
                facts.extend(either(nv, x) for x in self._eventual_conjuncts(args[0]))
            elif kind == ALWAYS:
                if not lit[0]:
                    facts.append(either(nv, self.bdd(args[0])))
            else:
                a, b = self.bdd(args[0]), self.bdd(args[1])
                if kind == RELEASE:
                    if not lit[1]:
                        facts.append(either(nv, b))
                    if not (lit[0] or lit[1]):
                        facts.append(either(self.bnot(self.band(a, b)), v))
                else:
                    if not lit[1]:
                        facts.append(either(self.bnot(b), v))
                    if kind == UNTIL:
                        facts.extend(either(nv, x) for x in self._eventual_conjuncts(args[1]))
                    if not (lit[0] or lit[1]):
                        facts.append(either(nv, self.bor(a, b)))
        # Facts come inner leaves first, and later leaves mostly get the larger variables:
        # conjoined from the last one, each fact lies above the conjunction so far, and
        # band does not walk down all of it each time.
        c = 1
        for fact in reversed(facts):
            c = self.band(fact, c)
            if len(self.bvar) > max_nodes:
                return 1
        return c

    def _eventual_conjuncts(self, t: int) -> list[int]:
        """The BDDs of the ``F`` conjuncts of node ``t`` (``F(a & F b) -> F b``)."""
        if self.kind[t] != AND:
            return []
        return [self.bdd(x) for x in self.args[t] if self.kind[x] == EVENTUALLY]

    def canon(self, res: int) -> int:
        """A progression result with its BDD reduced under ``self.care`` (see invariants)."""
        if self.care == 1 or res < 4:
            return res
        out = self._canon.get(res)
        if out is None:
            out = (self.reduce(res >> 1, self.care) << 1) | (res & 1)
            self._canon[res] = out
        return out

    def _top_literal(self, t: int) -> bool:
        """Whether node ``t``'s BDD has a literal variable (a literal under & | only)."""
        kind = self.kind[t]
        if kind == LIT:
            return True
        if kind in (AND, OR):
            return any(self._top_literal(c) for c in self.args[t])
        return False

    def reduce(self, f: int, c: int) -> int:
        """A BDD equal to ``f`` wherever ``c`` holds (``c`` not false) that depends only
        on ``f & c``, dropping top-down each variable that ``c`` makes unnecessary.

        Like the generalized cofactor ``f ↓ c`` (Coudert & Madre), which follows the
        branch where ``c`` rules the other out; and where ``c`` allows both but ``f``
        agrees on both (``f0 & c0 & c1 = f1 & c0 & c1``), the variable is dropped: ``f``
        goes on as ``ite(c1, f1, f0)`` under ``c0 | c1``. Each test and each operand
        depends on ``f & c`` only, so two BDDs equal under ``c`` give the same node. (A
        variable of ``c`` alone always drops: those above ``f``'s top are quantified out
        at once, and where ``f`` and ``c`` share no variable the answer is ``f``.) In a
        chain of leaves that imply one another (``φ_k+1 -> φ_k`` for ``φ_k = p_k U
        φ_k+1``) the cofactor keeps the chain (``φ_1 & (φ_2 | … | φ_n)``); this keeps
        the one leaf that decides (``φ_2``).
        """
        if c == 1 or f < 2:
            return f
        if f == c:
            return 1
        key = (f, c)
        done = self._reduce.get(key)
        if done is not None:
            return done
        bvar, blo, bhi = self.bvar, self.blo, self.bhi
        v = bvar[f]
        if bvar[c] < v:  # f does not depend on c's variables above its own: drop them all
            done = self.reduce(f, self._exists_above(c, v))
        elif not self.variables(f) & self.variables(c):  # nothing to rule out or drop
            done = f
        else:
            f0, f1 = blo[f], bhi[f]
            c0, c1 = (blo[c], bhi[c]) if bvar[c] == v else (c, c)
            if c1 == 0:
                done = self.reduce(f0, c0)
            elif c0 == 0:
                done = self.reduce(f1, c1)
            else:
                both = self.band(c0, c1)
                if self.band(f0, both) == self.band(f1, both):
                    done = self.reduce(self.bite(c1, f1, f0), self.bor(c0, c1))
                else:
                    done = self._bnode(v, self.reduce(f0, c0), self.reduce(f1, c1))
        self._reduce[key] = done
        return done

    def _exists_above(self, c: int, v: int) -> int:
        """``c`` with its variables above ``v`` (smaller indices) quantified out, the top
        one at a time (``∃x c = c0 | c1``, one disjunction each)."""
        bvar, blo, bhi, exists = self.bvar, self.blo, self.bhi, self._exists
        while bvar[c] < v:
            done = exists.get(c)
            if done is None:
                done = exists[c] = self.bor(blo[c], bhi[c])
            c = done
        return c

    def variables(self, u: int) -> int:
        """The variables (bit mask over their indices) that state BDD ``u`` depends on."""
        if u < 2:
            return 0
        done = self._variables.get(u)
        if done is None:
            done = (1 << self.bvar[u]) | self.variables(self.blo[u]) | self.variables(self.bhi[u])
            self._variables[u] = done
        return done

    # ------------------------------------------------------------------ symbolic progression

    # A *partition* is a tuple of parts (guard, pos, neg, result): guards over the atoms
    # (BDD node ids of automata.guards), non-false, pairwise disjoint and covering every
    # letter, one part per distinct result. It is prog(·, σ) for all letters σ at once,
    # computed compositionally, so a state's edges split only on the atoms that matter
    # there (never 2^n letters unless the successors really differ that much). ``pos``
    # and ``neg`` are masks (bit i = atoms[i]) of atoms that every letter of the guard
    # makes true and false (some of them: a product's are its operands' together, a
    # merge's those they share): two parts whose masks clash ((pos1 & neg2) | (neg1 &
    # pos2)) are disjoint without a conjunction. In right-nested chains (a U (b U …))
    # most pairs of a product are, and they cost a test each.

    def _combine(self, left: Partition, right: Partition, op, canon: bool = True) -> Partition:
        acc: dict[int, tuple[int, int, int, int]] = {}
        for g1, p1, n1, r1 in left:
            for g2, p2, n2, r2 in right:
                if p1 & n2 or n1 & p2:
                    continue
                g = node_and(g1, g2)
                if g == 0:
                    continue
                r = op(r1, r2)
                if canon:
                    r = self.canon(r)
                _add(acc, r, g, p1 | p2, n1 | n2)
        return tuple(acc.values())

    def psym(self, u: int) -> list[tuple[int, Guard]]:
        """State BDD ``u``'s progression over all letters as (result, guard) pairs: guards
        non-false, pairwise disjoint and covering every letter, one pair per result, each
        result canonical (``canon``): the compiler numbers them as they are.

        Raises:
            TooManySuccessors: more than ``successor_limit`` results. Raised as soon as
                a partition is found to hold that many results of ``u`` (in
                ``F p0 & … & F p17`` the partition of ``F p1 & … & F p17``'s), not
                after the 2^n of them.
        """
        # a partition has at most one part per letter over the atoms that u reads
        bounds = 1 << self.state_support(u).bit_count() > self.successor_limit
        return [(r, guard_of(g)) for g, _, _, r in self._psym(u, bounds)]

    def _psym(self, u: int, bounds: bool = False) -> Partition:
        """The partition of state BDD ``u``'s progression: ite(leaf, hi, lo) of the
        partitions of its variable's leaf and of its two branches.

        ``bounds``: every result of this partition is a result of the state being
        expanded (true of the state itself, and passed down by :meth:`_carries`); then
        more than ``successor_limit`` results raise ``TooManySuccessors``.
        """
        if u < 2:
            return _TRUE_PARTITION if u == 1 else _FALSE_PARTITION
        limit = self.successor_limit if bounds else sys.maxsize
        done = self._psym_cache.get(u)
        if done is not None:
            if len(done) > limit:
                raise TooManySuccessors(limit)
            return done
        leaf = self.psym_leaf(self.var_leaf[self.bvar[u]])
        hi_node, lo_node = self.bhi[u], self.blo[u]
        hi = self._psym(hi_node, bounds and self._carries(leaf, RES_TRUE, hi_node))
        lo = self._psym(lo_node, bounds and self._carries(leaf, RES_FALSE, lo_node))
        canon, add, band = self.canon, _add, self.band
        acc: dict[int, tuple[int, int, int, int]] = {}
        for gl, pl, nl, rl in leaf:
            if rl in (RES_TRUE, RES_FALSE):
                # the branch's results are canonical already (canon is idempotent)
                for g2, p2, n2, r2 in hi if rl == RES_TRUE else lo:
                    if pl & n2 or nl & p2:
                        continue
                    g = node_and(gl, g2)
                    if g:
                        old = acc.get(r2)
                        if old is None:
                            acc[r2] = (g, pl | p2, nl | n2, r2)
                            if len(acc) > limit:
                                raise TooManySuccessors(limit)
                        else:
                            acc[r2] = (
                                node_or(old[0], g),
                                old[1] & (pl | p2),
                                old[2] & (nl | n2),
                                r2,
                            )
                continue
            if lo is _FALSE_PARTITION:  # u = leaf & hi
                x, strong = rl >> 1, rl & 1
                for gh, ph, nh, rh in hi:
                    if pl & nh or nl & ph:
                        continue
                    g = node_and(gl, gh)
                    if g:  # the results' conjunction, as _and_res
                        add(
                            acc,
                            canon((band(x, rh >> 1) << 1) | ((strong | rh) & 1)),
                            g,
                            pl | ph,
                            nl | nh,
                        )
                        if len(acc) > limit:
                            raise TooManySuccessors(limit)
                continue
            for gh, ph, nh, rh in hi:
                if pl & nh or nl & ph:
                    continue
                g = node_and(gl, gh)
                if not g:
                    continue
                p, n = pl | ph, nl | nh
                for go, po, no, ro in lo:
                    if p & no or n & po:
                        continue
                    g2 = node_and(g, go)
                    if g2:
                        add(acc, canon(self._ite_res(rl, rh, ro)), g2, p | po, n | no)
                        if len(acc) > limit:
                            raise TooManySuccessors(limit)
        done = tuple(acc.values())
        self._psym_cache[u] = done
        return done

    # ------------------------------------------------------------------ shared diagrams

    # The same progression over all letters, as one multi-terminal diagram over the atoms
    # for all states (automata.transitions): a state's transition function is a node of
    # ``self.shared`` whose leaves are canonical results, and the functions of all
    # states share their sub-diagrams, where partitions list one guard per successor.

    def diagram(self, u: int) -> int:
        """State BDD ``u``'s progression over all letters: a node of ``self.shared``
        whose leaves (``~result``) are canonical results (``canon``).

        Raises:
            automata.transitions.DiagramFull: the diagram reached its ``max_nodes``.
        """
        if u < 2:
            return ~RES_TRUE if u == 1 else ~RES_FALSE
        done = self._diagram.get(u)
        if done is None:
            done = self._literal_run(u)
            if done is None:
                leaf = self._leaf_diagram_of(self.var_leaf[self.bvar[u]])
                low = self.blo[u]
                if low == 0:  # leaf & high: a conjunction, the usual case
                    done = self._conjunction(u, leaf)
                else:
                    done = self._ite_diagram(leaf, self.diagram(self.bhi[u]), self.diagram(low))
            self._diagram[u] = done
        return done

    def _conjunction(self, u: int, leaf: int) -> int:
        """The diagram of ``u = leaf1 & rest`` (``leaf``: leaf1's diagram). Where leaf1 is
        a ``G`` and the rest starts with a second conjunct, ``leaf2 & rest2``, neither a
        ``G`` nor a literal (a run of literals is one cube, ``_literal_run``), whose
        diagram tests a higher atom at its top, the ``G`` goes on down:
        ``leaf2 & (G & rest2)``. A ``G`` stays in every state it reaches (its
        progression keeps it), so the conjunctions on the way that keep it are states
        too, where those without it are no state's: in ``G p1 & F p2 & … & F pn`` the
        tails ``F pk & … & F pn`` alone cost as many diagram nodes as the states. (The
        results are the same: ``_and_res`` is associative and commutative, and
        ``canon`` depends only on what it reduces.)"""
        bvar, blo, bhi = self.bvar, self.blo, self.bhi
        high = bhi[u]
        if (
            high >= 2
            and blo[high] == 0
            and leaf >= 0
            and self.kind[self.var_leaf[bvar[u]]] == ALWAYS
            # not past a G (what drops it is no state) nor a literal (_literal_run's)
            and self.kind[self.var_leaf[bvar[high]]] not in (ALWAYS, LIT)
        ):
            second = self._leaf_diagram_of(self.var_leaf[bvar[high]])
            var = self._dvar
            if second >= 0 and var[second] > var[leaf]:
                # leaf1's variable is above rest2's in the state BDDs: one node
                moved = self._bnode(bvar[u], 0, bhi[high])
                return self._and_diagram(second, self.diagram(moved))
        return self._and_diagram(leaf, self.diagram(high))

    def _literal_run(self, u: int) -> int | None:
        """The diagram of ``u`` if it starts a run of two or more nodes that test
        literals and share a constant branch (all false: a conjunction of literals; all
        true: a disjunction), else None. The run is one cube or clause over its atoms,
        built bottom atom first, joined once to the diagram of what follows it: literal
        by literal, a conjunction of n atoms written in order (the last atom at the
        bottom of the state BDD, the top of the diagram) would copy the diagram below at
        each step, n^2 nodes in all."""
        bvar, blo, bhi, kind, var_leaf, args = (
            self.bvar,
            self.blo,
            self.bhi,
            self.kind,
            self.var_leaf,
            self.args,
        )
        low, high = blo[u], bhi[u]
        if kind[var_leaf[bvar[u]]] != LIT or (low > 1 and high > 1):
            return None
        end = low if low < 2 else high  # the run's constant: 0 (and) or 1 (or)
        wanted: list[tuple[int, bool]] = []  # (atom, its value that goes on)
        while u >= 2 and kind[var_leaf[bvar[u]]] == LIT and end in (blo[u], bhi[u]):
            on_high = blo[u] == end  # u = ite(atom, next, end): go on while it holds
            wanted.append((args[var_leaf[bvar[u]]][0], on_high))
            u = bhi[u] if on_high else blo[u]
        if len(wanted) < 2:
            return None
        mk, stop = self._dmk, ~RES_FALSE  # the run's test: true while it goes on
        test = ~RES_TRUE
        for atom, on_high in sorted(wanted):
            test = mk(atom, stop, test) if on_high else mk(atom, test, stop)
        rest = self.diagram(u)
        if end == 0:
            return self._and_diagram(test, rest)
        return self._ite_diagram(test, rest, ~RES_TRUE)

    def _leaf_diagram_of(self, t: int) -> int:
        """A leaf's progression as a diagram, as ``psym_leaf`` builds its partition: a
        literal tests its atom, a temporal leaf joins its operands' diagrams (state
        BDDs, shared with every state that has them) with its own next obligation; a
        regex match comes from its derivatives' partition, one guard at a time."""
        done = self._leaf_diagram.get(t)
        if done is not None:
            return done
        kind, args = self.kind[t], self.args[t]
        term, And = self._term_diagram, self._and_diagram
        if kind == LIT:
            done = self._dmk(args[0], ~RES_FALSE, ~RES_TRUE)
        elif kind == NEXT:
            done = ~((self.bdd(args[0]) << 1) | 1)
        elif kind == WNEXT:
            done = ~(self.bdd(args[0]) << 1)
        elif kind == EVENTUALLY:
            done = self._or_diagram(term(args[0]), ~((self.bdd(t) << 1) | 1))
        elif kind == ALWAYS:
            done = And(term(args[0]), ~(self.bdd(t) << 1))
        elif kind == UNTIL:
            done = self._or_diagram(term(args[1]), And(term(args[0]), ~((self.bdd(t) << 1) | 1)))
        elif kind == RELEASE:
            done = And(term(args[1]), self._or_diagram(term(args[0]), ~(self.bdd(t) << 1)))
        elif kind == WUNTIL:
            done = self._or_diagram(term(args[1]), And(term(args[0]), ~(self.bdd(t) << 1)))
        else:  # MATCH / NMATCH
            parts = self.psym_leaf(t)
            memo: dict[tuple[int, int, int], int] = {}
            done = ~parts[-1][3]  # the parts cover every letter: the last takes the rest
            for g, _, _, r in parts[:-1]:
                done = self._guard_diagram(g, ~r, done, memo)
        self._leaf_diagram[t] = done
        return done

    def _term_diagram(self, t: int) -> int:
        """The diagram of formula node ``t``'s state BDD."""
        return self.diagram(self.bdd(t))

    def _or_diagram(self, a: int, b: int) -> int:
        """``_or_res`` of two diagrams, leaf by leaf: ``ite(a, true, b)``."""
        return self._ite_diagram(a, ~RES_TRUE, b)

    def _guard_diagram(
        self, g: int, yes: int, no: int, memo: dict[tuple[int, int, int], int]
    ) -> int:
        """The diagram that is ``yes`` where guard node ``g`` holds, ``no`` elsewhere."""
        if g < 2:
            return yes if g == 1 else no
        key = (g, yes, no)
        done = memo.get(key)
        if done is None:
            assert self.shared is not None
            name, low, high = node_branches(g)
            test = self.shared.mk(self.index[name], ~RES_FALSE, ~RES_TRUE)
            done = self._ite_diagram(
                test,
                self._guard_diagram(high, yes, no, memo),
                self._guard_diagram(low, yes, no, memo),
            )
            memo[key] = done
        return done

    def _result_leaf(self, res: int) -> int:
        """The leaf of a new result, canonical. Past the budgets, DiagramFull: the state
        BDDs' share of the diagram's (results are BDDs of their own, 2^200 of them in the
        first step of ``(a1 -> X b1) & … & (a200 -> X b200)``), and more distinct
        results for the state being expanded than :meth:`expanding` allowed (``F p0 &
        … & F p17``'s first step: 2^18, so more than 100 000 successors are near)."""
        done = self.canon(res)
        made = self._made
        if done not in made:
            made.add(done)
            if len(made) > self._made_limit:
                raise DiagramFull(self._made_limit)
            if len(self.bvar) > self._bdd_limit:
                raise DiagramFull(self._bdd_limit)
        return ~done

    def expanding(self, results: int) -> None:
        """Allow the next state's diagram ``results`` distinct results it has not met yet
        (its successors, and its sub-diagrams' results) before DiagramFull."""
        self._made_limit = len(self._made) + results

    def start_diagram(self, max_nodes: int) -> Diagram:
        """A fresh shared diagram of at most ``max_nodes`` inner nodes for
        :meth:`diagram` (forgetting any earlier one's memo tables)."""
        self._diagram.clear()
        self._leaf_diagram.clear()
        self._ite_diagram_memo.clear()
        self._and_diagram_memo.clear()
        self._made.clear()
        self.shared = shared = Diagram(max_nodes)
        self._bdd_limit = len(self.bvar) + max_nodes
        self._dvar, self._dlo, self._dhi, self._dmk = shared.var, shared.lo, shared.hi, shared.mk
        self._ite_diagram, self._and_diagram = self._diagram_operations(shared)
        return shared

    def _diagram_operations(
        self, shared: Diagram
    ) -> tuple[Callable[[int, int, int], int], Callable[[int, int], int]]:
        """The leaf-by-leaf operations on ``shared`` (closures over its tables, as
        ``automata.bdd``'s: their recursion is the inner loop of compiling).

        ``ite(a, b, c)``: ``_ite_res`` of three diagrams (a leaf's true selects ``b``,
        its false ``c``, as in ``_psym``); ``both(a, b)``: ``_and_res`` of two, the
        ``ite(a, b, false)`` of a conjunction with less to carry. Leaves are
        canonical results (``_result_leaf``).
        """
        var, lo, hi, mk = shared.var, shared.lo, shared.hi, shared.mk
        ite_memo = self._ite_diagram_memo
        and_memo = self._and_diagram_memo
        # the engine's methods through a list that forget_progression empties: the
        # closures refer to themselves (a cycle the collector frees), not to the engine
        methods = self._diagram_methods
        methods[:] = [self._result_leaf, self._ite_res, self._and_res]
        true, false = ~RES_TRUE, ~RES_FALSE

        def ite(a: int, b: int, c: int) -> int:
            if a < 0:
                if a == true:
                    return b
                if a == false or b == c:
                    return c
                if b < 0 and c < 0:
                    return methods[0](methods[1](~a, ~b, ~c))
            elif b == c:  # (x & y) | (!x & y) is y, and so is its "rest may be empty"
                return b
            key = (a, b, c)
            done = ite_memo.get(key)
            if done is None:
                va = var[a] if a >= 0 else -1
                vb = var[b] if b >= 0 else -1
                vc = var[c] if c >= 0 else -1
                v = va if va > vb else vb
                if vc > v:
                    v = vc
                a0, a1 = (lo[a], hi[a]) if va == v else (a, a)
                b0, b1 = (lo[b], hi[b]) if vb == v else (b, b)
                c0, c1 = (lo[c], hi[c]) if vc == v else (c, c)
                done = ite_memo[key] = mk(v, ite(a0, b0, c0), ite(a1, b1, c1))
            return done

        def both(a: int, b: int) -> int:
            if a < 0:
                if a == true:
                    return b
                if a == false:
                    return a
                if b < 0:
                    return b if b == false else methods[0](methods[2](~a, ~b))
            elif b == false:
                return b
            key = (a, b)
            done = and_memo.get(key)
            if done is None:
                va = var[a] if a >= 0 else -1
                vb = var[b] if b >= 0 else -1
                if va == vb:
                    done = mk(va, both(lo[a], lo[b]), both(hi[a], hi[b]))
                elif va > vb:
                    done = mk(va, both(lo[a], b), both(hi[a], b))
                else:
                    done = mk(vb, both(a, lo[b]), both(a, hi[b]))
                and_memo[key] = done
            return done

        return ite, both

    def forget_progression(self) -> None:
        """Drop the progression's memo tables and diagram, keeping the formulas and state
        BDDs (what describing the states needs)."""
        for table in (
            self._prog,
            self._psym_cache,
            self._psym_leaf,
            self._dsym,
            self._diagram,
            self._leaf_diagram,
            self._ite_diagram_memo,
            self._and_diagram_memo,
            self._made,
        ):
            table.clear()
        self.shared = None
        self._diagram_methods.clear()  # what the operations' closures held of the engine
        self._ite_diagram, self._and_diagram = _no_diagram, _no_diagram_both
        self._dvar, self._dlo, self._dhi, self._dmk = [], [], [], _no_diagram

    def _carries(self, leaf: Partition, result: int, branch: int) -> bool:
        """Whether every result of ``branch``'s partition is one of its parent's: the
        leaf has a part with ``result`` (true: the parent goes on as its high branch,
        false: as its low one) over atoms that ``branch`` does not read, so that part
        meets every part of the branch's partition and passes its result on as it is.
        (False at once where the branch reads too few atoms to have that many parts.)"""
        reads = self.state_support(branch)
        if 1 << reads.bit_count() <= self.successor_limit:  # fewer letters than the limit
            return False
        return any(r == result and not self._atoms_of(g) & reads for g, _, _, r in leaf)

    def _atoms_of(self, g: int) -> int:
        """The atoms (bit mask) that guard node ``g`` depends on."""
        done = self._guard_atoms.get(g)
        if done is None:
            done = 0
            for name in guard_of(g).support:
                done |= 1 << self.index[name]
            self._guard_atoms[g] = done
        return done

    def psym_term(self, t: int) -> Partition:
        return self._psym(self.bdd(t))

    def psym_leaf(self, t: int) -> Partition:
        """The partition of a leaf's progression over all letters."""
        done = self._psym_leaf.get(t)
        if done is not None:
            return done
        kind, args = self.kind[t], self.args[t]
        term = self.psym_term
        And, Or = self._and_res, self._or_res
        if kind == LIT:
            g = Guard.atom(self.atoms[args[0]])
            bit = 1 << args[0]
            done = ((node_of(g), bit, 0, RES_TRUE), (node_of(~g), 0, bit, RES_FALSE))
        elif kind == NEXT:
            done = ((1, 0, 0, (self.bdd(args[0]) << 1) | 1),)
        elif kind == WNEXT:
            done = ((1, 0, 0, self.bdd(args[0]) << 1),)
        elif kind == EVENTUALLY:
            done = self._combine(term(args[0]), ((1, 0, 0, (self.bdd(t) << 1) | 1),), Or)
        elif kind == ALWAYS:
            done = self._combine(term(args[0]), ((1, 0, 0, self.bdd(t) << 1),), And)
        elif kind == UNTIL:
            rest = self._combine(term(args[0]), ((1, 0, 0, (self.bdd(t) << 1) | 1),), And)
            done = self._combine(term(args[1]), rest, Or)
        elif kind == RELEASE:
            rest = self._combine(term(args[0]), ((1, 0, 0, self.bdd(t) << 1),), Or)
            done = self._combine(term(args[1]), rest, And)
        elif kind == WUNTIL:
            rest = self._combine(term(args[0]), ((1, 0, 0, self.bdd(t) << 1),), And)
            done = self._combine(term(args[1]), rest, Or)
        else:  # MATCH / NMATCH: one result per derivative
            positive = kind == MATCH
            acc: dict[int, tuple[int, int, int, int]] = {}
            for h, p, n, d in self.dsym(args[0]):
                weak = self.nullable(d) == positive
                r = (self.bdd(self.mk_match(d, positive)) << 1) | (0 if weak else 1)
                _add(acc, r, h, p, n)
            done = tuple(acc.values())
        self._psym_leaf[t] = done
        return done

    def prop_guard(self, t: int) -> Guard:
        """The guard of a propositional formula node."""
        kind, args = self.kind[t], self.args[t]
        if kind == TRUE:
            return G_TRUE
        if kind == FALSE:
            return G_FALSE
        if kind == LIT:
            g = Guard.atom(self.atoms[args[0]])
            return g if args[1] else ~g
        parts = [self.prop_guard(c) for c in args]
        out = parts[0]
        for p in parts[1:]:
            out = (out & p) if kind == AND else (out | p)
        return out

    def dsym(self, r: int) -> Partition:
        """The derivatives of regex ``r`` by all letters: a partition of derivatives."""
        done = self._dsym.get(r)
        if done is not None:
            return done
        kind, args = self.rkind[r], self.rargs[r]
        if kind in (R_EMPTY, R_EPS):
            done = ((1, 0, 0, 0),)
        elif kind == R_LETTER:  # no masks: the letter's formula need not be a cube
            g = self.prop_guard(args[0])
            done = tuple((node_of(h), 0, 0, d) for h, d in ((g, 1), (~g, 0)) if not h.is_false)
        elif kind == R_CAT:
            left, right = args
            first = tuple((g, p, n, self.r_cat(d, right)) for g, p, n, d in self.dsym(left))
            if self.nullable(left):
                done = self._combine(
                    first, self.dsym(right), lambda x, y: self.r_union([x, y]), canon=False
                )
            else:
                done = self._merge(first)
        elif kind == R_UNION:
            done = self._union_dsym(args)
        else:  # R_STAR
            done = self._merge(
                tuple((g, p, n, self.r_cat(d, r)) for g, p, n, d in self.dsym(args[0]))
            )
        self._dsym[r] = done
        return done

    def _union_dsym(self, members: tuple[int, ...]) -> Partition:
        """The derivatives of a union: its members' partitions combined, each part's
        derivatives kept as a linked list (``(d, rest)``) and unioned once at the end.
        Folding ``r_union`` member by member rebuilt a growing union at every step: cubic
        time on the long unions that a bounded repetition's derivatives are."""
        parts: list[tuple[int, int, int, Any]] = [(1, 0, 0, None)]
        for member in members:
            split = []
            for g1, p1, n1, rest in parts:
                for g2, p2, n2, d in self.dsym(member):
                    if p1 & n2 or n1 & p2:
                        continue
                    g = node_and(g1, g2)
                    if g:
                        split.append((g, p1 | p2, n1 | n2, (d, rest) if d else rest))
            parts = split
        done = []
        for g, p, n, rest in parts:
            derivatives = []
            while rest is not None:
                derivatives.append(rest[0])
                rest = rest[1]
            done.append((g, p, n, self.r_union(derivatives)))
        return self._merge(tuple(done))

    @staticmethod
    def _merge(parts: Partition) -> Partition:
        acc: dict[int, tuple[int, int, int, int]] = {}
        for g, p, n, x in parts:
            _add(acc, x, g, p, n)
        return tuple(acc.values())

    # ------------------------------------------------------------------ support

    def support(self, t: int) -> int:
        """The atoms (bit mask) that the current step's letter can matter for in ``t``."""
        done = self._support.get(t)
        if done is not None:
            return done
        kind, args = self.kind[t], self.args[t]
        if kind == LIT:
            out = 1 << args[0]
        elif kind in (TRUE, FALSE, NEXT, WNEXT):
            out = 0
        elif kind in (MATCH, NMATCH):
            out = self.first(args[0])
        else:
            out = 0
            for c in args:
                out |= self.support(c)
        self._support[t] = out
        return out

    def state_support(self, u: int) -> int:
        """The atoms (bit mask) the current letter can matter for in state BDD ``u``."""
        if u < 2:
            return 0
        done = self._bsupport.get(u)
        if done is None:
            done = (
                self.support(self.var_leaf[self.bvar[u]])
                | self.state_support(self.blo[u])
                | self.state_support(self.bhi[u])
            )
            self._bsupport[u] = done
        return done

    def first(self, r: int) -> int:
        """The atoms (bit mask) that the first letter of a word of regex ``r`` can depend on."""
        done = self._rfirst.get(r)
        if done is not None:
            return done
        kind, args = self.rkind[r], self.rargs[r]
        if kind == R_LETTER:
            out = self.support(args[0])
        elif kind == R_CAT:
            out = self.first(args[0]) | (self.first(args[1]) if self.nullable(args[0]) else 0)
        elif kind in (R_UNION, R_STAR):
            out = 0
            for a in args:
                out |= self.first(a)
        else:
            out = 0
        self._rfirst[r] = out
        return out

    # ------------------------------------------------------------------ back to the AST

    def to_ast(self, t: int) -> ast.Formula:
        """An AST equal (as a formula) to node ``t``, for describing states (one object
        per node: the leaves of a chain share their subtrees)."""
        done = self._ast.get(t)
        if done is None:
            done = self._ast[t] = self._to_ast(t)
        return done

    def _to_ast(self, t: int) -> ast.Formula:
        kind, args = self.kind[t], self.args[t]
        if kind in (TRUE, FALSE):
            return ast.Const(kind == TRUE)
        if kind == LIT:
            atom = ast.Atom(self.atoms[args[0]])
            return atom if args[1] else ast.Not(atom)
        if kind in (AND, OR):
            cls = ast.And if kind == AND else ast.Or
            parts = [self.to_ast(c) for c in args]
            out = parts[0]
            for p in parts[1:]:
                out = cls(out, p)
            return out
        if kind == NEXT:
            return ast.Not(ast.Last()) if args[0] == T else ast.Next(self.to_ast(args[0]))
        if kind == WNEXT:
            return ast.Last() if args[0] == F else ast.WeakNext(self.to_ast(args[0]))
        if kind in (EVENTUALLY, ALWAYS):
            return (ast.Eventually if kind == EVENTUALLY else ast.Always)(self.to_ast(args[0]))
        if kind in (UNTIL, RELEASE, WUNTIL):
            cls2: Any = {UNTIL: ast.Until, RELEASE: ast.Release, WUNTIL: ast.WeakUntil}[kind]
            return cls2(self.to_ast(args[0]), self.to_ast(args[1]))
        match = ast.Match(self.regex_ast(args[0]))
        return match if kind == MATCH else ast.Not(match)

    def regex_ast(self, r: int) -> ast.Regex:
        """An AST of regex node ``r`` (one object per node, as :meth:`to_ast`: the
        derivatives of a long concatenation share its suffixes)."""
        done = self._rast.get(r)
        if done is None:
            done = self._rast[r] = self._regex_ast(r)
        return done

    def _regex_ast(self, r: int) -> ast.Regex:
        kind, args = self.rkind[r], self.rargs[r]
        if kind == R_EMPTY:
            return ast.Letter(ast.Const(False))
        if kind == R_EPS:
            return ast.Repeat(ast.Letter(ast.Const(True)), 0, 0)
        if kind == R_LETTER:
            return ast.Letter(self.to_ast(args[0]))
        if kind == R_CAT:
            return ast.Concat(self.regex_ast(args[0]), self.regex_ast(args[1]))
        if kind == R_UNION:
            parts = [self.regex_ast(a) for a in args]
            out = parts[0]
            for p in parts[1:]:
                out = ast.Union(out, p)
            return out
        return ast.Star(self.regex_ast(args[0]))
