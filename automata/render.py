"""Draw a DFA: DOT text with readable guards, and SVG/PNG/PDF through graphviz's ``dot``.

What a picture shows (``to_dot``):

* one edge per pair of states, its guard written as a short formula under the
  alphabet's care set (``O1``, ``!O1 & !OB``; under an exclusive alphabet
  ``O1`` already means "O1 and no other atom");
* ``else`` on the edge whose guard is the rest of the letters, where that
  reads better than the formula (a state with two or more edges, on the edge
  with the longest formula; a self-loop wins ties — "otherwise stay");
* an arrow from nowhere into the initial state, double circles for accepting
  states;
* trap states (those that can never accept) grey and dashed, on the far
  right, or left out with ``hide_traps=True``;
* with ``descriptions=True``, each state's text (the residual formula it
  stands for, ``dfa.descriptions``) under its name.

DOT is produced here and only here; everything upstream works on the DFA.

Example:
    >>> from automata.dfa import DFA
    >>> from automata.guards import Guard
    >>> d = DFA.from_table([{Guard.atom("a"): 1, "else": 0}, {"else": 1}], [1], ("a",))
    >>> print(to_dot(d))  # doctest: +ELLIPSIS
    digraph "dfa" {
    ...
      q1 [label="q1", shape=doublecircle];
      start -> q0;
      q0 -> q0 [label="!a"];
      q0 -> q1 [label="a", weight=5];
      q1 -> q1 [label="true"];
    }
    <BLANKLINE>
"""

from __future__ import annotations

import os
import shutil
import subprocess
import textwrap
from pathlib import Path

from automata.atomic import write_atomic
from automata.dfa import DFA
from automata.errors import TodirlError

__all__ = ["FORMATS", "DotNotFoundError", "RenderError", "edge_labels", "render", "to_dot"]

FORMATS = ("dot", "svg", "png", "pdf")
_INSTALL_HINT = (
    "install graphviz: `apt-get install graphviz` (Debian/Ubuntu), `brew install graphviz` "
    "(macOS), `conda install graphviz`, or see https://graphviz.org/download/"
)


class RenderError(TodirlError, RuntimeError):
    """``dot`` failed to render a picture (its message is included)."""


class DotNotFoundError(RenderError):
    """graphviz's ``dot`` program is not installed; the ``.dot`` text was written anyway.

    Attributes:
        dot_path: where the DOT text was written.
    """

    def __init__(self, message: str, dot_path: Path) -> None:
        super().__init__(message)
        self.dot_path = dot_path


def _quote(text: str) -> str:
    """A DOT double-quoted string (newlines become centred line breaks)."""
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n") + '"'


def _literals(formula: str) -> int:
    return sum(formula.count(a) for a in ("&", "|")) + 1


def edge_labels(dfa: DFA, q: int, *, use_else: bool = True) -> dict[int, str]:
    """The label of each edge out of ``q``, by target: a short formula or ``else``.

    Args:
        dfa: the automaton.
        q: the state.
        use_else: write ``else`` on the edge that takes the remaining letters,
            where that is shorter than its formula.

    Returns:
        ``{target: label}`` in the order of ``dfa.edges[q]``.
    """
    labels = {t: g.to_formula(care=dfa.care, atoms=dfa.atoms) for g, t in dfa.edges[q]}
    if use_else and len(labels) >= 2:
        # the edge with the most complicated formula becomes "else"; self-loops win ties
        best = max(labels, key=lambda t: (_literals(labels[t]), len(labels[t]), t == q))
        if _literals(labels[best]) >= 2:
            labels[best] = "else"
    return labels


def _state_label(dfa: DFA, q: int, descriptions: bool, width: int) -> str:
    name = f"q{q}"
    if descriptions and dfa.descriptions is not None and dfa.descriptions[q]:
        wrapped = textwrap.wrap(dfa.descriptions[q], width=width) or [""]
        return name + "\n" + "\n".join(wrapped)
    return name


def to_dot(
    dfa: DFA,
    *,
    hide_traps: bool = False,
    descriptions: bool = False,
    title: str | None = None,
    use_else: bool = True,
    name: str = "dfa",
    wrap: int = 30,
) -> str:
    """The DFA as graphviz DOT text.

    Args:
        dfa: the automaton.
        hide_traps: leave out trap states (never accepting again) and the
            edges into them; a note under the picture says so.
        descriptions: show each state's description (``dfa.descriptions``).
        title: a line drawn above the picture (e.g. the task and its formula).
        use_else: write ``else`` for the remaining letters where it reads better.
        name: the graph's name.
        wrap: wrap descriptions at this many characters.

    Returns:
        The DOT text (deterministic: same DFA, same text).
    """
    traps = dfa.traps
    hidden = {q for q in traps if q != dfa.initial} if hide_traps else set()
    boxes = descriptions and dfa.descriptions is not None
    lines = [f"digraph {_quote(name)} {{", '  rankdir=LR; fontname="Helvetica";']
    if title is not None or hidden:
        caption = []
        if title is not None:
            caption.append(title)
        if hidden:
            caption.append(
                f"({len(hidden)} trap state{'s' if len(hidden) > 1 else ''} "
                "hidden: letters with no edge lead to rejection)"
            )
        lines.append(f"  labelloc=t; label={_quote(chr(10).join(caption))}; fontsize=14;")
    shape = "shape=box, style=rounded" if boxes else "shape=circle"
    lines.append(f'  node [{shape}, fontname="Helvetica", fontsize=12];')
    lines.append('  edge [fontname="Helvetica", fontsize=11];')
    lines.append('  start [shape=point, width=0.08, label=""];')
    for q in range(dfa.num_states):
        if q in hidden:
            continue
        attrs = [f"label={_quote(_state_label(dfa, q, descriptions, wrap))}"]
        if q in dfa.accepting:
            attrs.append("shape=doublecircle" if not boxes else "peripheries=2")
        if q in traps:
            attrs.append(
                'color=grey50, fontcolor=grey50, style="dashed' + (',rounded"' if boxes else '"')
            )
        lines.append(f"  q{q} [{', '.join(attrs)}];")
    visible_traps = sorted(traps - hidden)
    if visible_traps and len(visible_traps) < dfa.num_states:
        lines.append("  { rank=sink; " + " ".join(f"q{q};" for q in visible_traps) + " }")
    lines.append(f"  start -> q{dfa.initial};")
    for q in range(dfa.num_states):
        if q in hidden:
            continue
        # "else" would hide what a hidden trap edge takes: write formulas then
        cut = any(t in hidden for t in dfa.targets(q))
        labels = edge_labels(dfa, q, use_else=use_else and not cut)
        for _, t in dfa.edges[q]:
            if t in hidden:
                continue
            attrs = [f"label={_quote(labels[t])}"]
            if t in traps:
                attrs.append("color=grey50, fontcolor=grey50, style=dashed")
            elif t != q:
                attrs.append("weight=5")  # keep the task's progress on a straight line
            lines.append(f"  q{q} -> q{t} [{', '.join(attrs)}];")
    lines.append("}")
    return "\n".join(lines) + "\n"


def render(
    dfa: DFA,
    path: str | os.PathLike[str],
    *,
    format: str | None = None,
    hide_traps: bool = False,
    descriptions: bool = False,
    title: str | None = None,
    use_else: bool = True,
    dot_binary: str = "dot",
) -> Path:
    """Write the DFA as a picture (or DOT text), atomically.

    Args:
        dfa: the automaton.
        path: the output file; its suffix picks the format unless ``format``
            is given (``.dot``, ``.svg``, ``.png``, ``.pdf``).
        format: one of :data:`FORMATS`.
        hide_traps: as in :func:`to_dot`.
        descriptions: as in :func:`to_dot`.
        title: as in :func:`to_dot`.
        use_else: as in :func:`to_dot`.
        dot_binary: the graphviz program to run (looked up on ``PATH``).

    Returns:
        The path written.

    Raises:
        ValueError: an unknown format.
        DotNotFoundError: ``dot`` is not installed; the DOT text was written
            next to ``path`` (same name, ``.dot`` suffix) and the message says
            how to install graphviz.
        RenderError: ``dot`` ran and failed.
    """
    path = Path(path)
    fmt = (format or path.suffix.lstrip(".")).lower()
    if fmt not in FORMATS:
        raise ValueError(
            f"cannot render to {fmt or 'a file without suffix'!r}; "
            f"choose one of {', '.join(FORMATS)}"
        )
    text = to_dot(
        dfa, hide_traps=hide_traps, descriptions=descriptions, title=title, use_else=use_else
    )
    if fmt == "dot":
        write_atomic(path, text.encode())
        return path
    binary = shutil.which(dot_binary)
    if binary is None:
        dot_path = path.with_suffix(".dot")
        write_atomic(dot_path, text.encode())
        raise DotNotFoundError(
            f"cannot write {path}: graphviz's `{dot_binary}` program was not found on PATH; "
            f"{_INSTALL_HINT}. The DOT text was written to {dot_path}; render it later with "
            f"`dot -T{fmt} {dot_path} -o {path}`.",
            dot_path,
        )
    try:
        extra = ["-Gdpi=120"] if fmt == "png" else []
        done = subprocess.run(
            [binary, f"-T{fmt}", *extra],
            input=text.encode(),
            capture_output=True,
            check=False,
            timeout=120,
        )
    except (OSError, subprocess.TimeoutExpired) as err:
        raise RenderError(f"running {binary} failed: {err}") from err
    if done.returncode != 0 or not done.stdout:
        raise RenderError(
            f"{binary} -T{fmt} failed (exit {done.returncode}): "
            f"{done.stderr.decode(errors='replace').strip()}"
        )
    write_atomic(path, done.stdout)
    return path
