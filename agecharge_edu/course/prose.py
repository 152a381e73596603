"""Every claim a lecture's prose makes is backed by a cell that prints and asserts it.

A lecture's Markdown is read sentence by sentence. A sentence is a **claim** when it
states a result: a percentage, a comparison or a verdict (a word such as *than*, *lower*,
*within*, *tie* or *fails*), or a number quoted to two decimals or more (``0.534``,
``2.1e-4``). A claim is **backed** when

* a code cell right beside its Markdown cell (the cell just before or just after it)
  contains an ``assert`` statement, or
* the sentence carries ``<!-- backed: ID -->``, naming a code cell of the same lecture,
  by its cell id, that contains an ``assert`` (a summary recalling an earlier result).

Where the test cannot tell a result from a setting, the author says so:
``<!-- given -->`` marks a sentence that states an input, a definition or a value taken
from a source (a parameter table, the paper's settings), not a result of the lecture.
A marker on a line of its own applies to the block that follows it (a paragraph, a list
or a table, up to the next blank line); inside a sentence it applies to that sentence.

Questions (a sentence ending in ``?``), headings, and the objectives and prerequisites
of the opening are not claims. :func:`unbacked_claims` lists the claims a lecture leaves
unbacked, and the markers that name no asserting cell.
"""

from __future__ import annotations

import ast
import json
import pathlib
import re
from dataclasses import dataclass

__all__ = ["Claim", "find_claims", "unbacked_claims"]

#: Words that make a sentence a comparison or a verdict.
_VERDICT_WORDS = (
    "than|more|less|fewer|better|worse|best|worst|higher|highest|lower|lowest|larger|"
    "largest|smaller|smallest|faster|fastest|slower|slowest|cheaper|cheapest|costlier|"
    "ahead|behind|beats?|outperforms?|exceeds?|exceeded|within|ties?|tied|wins?|"
    "fails?|failed|passes|passed|holds|held|agrees?|agreed|matches|doubles|halves|"
    "over-predicts?|under-predicts?|overshoots?|undershoots?|closer|closest|nearer|nearest|"
    "farther|farthest|steeper|greater"
)
_VERDICT = re.compile(rf"\b({_VERDICT_WORDS})\b", re.I)
_PERCENT = re.compile(r"\d\s*(%|\\%|per\s+cent)", re.I)
#: A number quoted to two decimals or more, or in scientific notation.
_PRECISE = re.compile(r"(?<![\w.])[-+−]?\d+\.\d{2,}|(?<![\w.])\d+(\.\d+)?\s*[eE][-+−]?\d+\b")
_MARKER = re.compile(r"<!--\s*(backed|given)\s*(?::\s*([\w-]+))?\s*-->")
_ANY_MARKER = re.compile(r"<!--(.*?)-->", re.S)
_EXEMPT_OPENING = re.compile(r"^\s*\*\*(Objectives|Prerequisites|Time)\b")


@dataclass(frozen=True)
class Claim:
    """One claim of a lecture's prose.

    Attributes
    ----------
    cell : str
        The id of the Markdown cell it is in.
    sentence : str
        The sentence, as written (markers removed).
    kind : str
        What makes it a claim: ``"percentage"``, ``"comparison"`` or ``"number"``.
    backed_by : str or None
        The id of the asserting code cell that backs it, ``"given"`` for a marked
        setting, or None: unbacked.
    problem : str
        Why it is unbacked (empty when backed).
    """

    cell: str
    sentence: str
    kind: str
    backed_by: str | None
    problem: str = ""


def _asserts(source: str) -> bool:
    """Whether a code cell contains an ``assert`` statement (magics and shell lines
    stripped before parsing)."""
    lines = [line for line in source.splitlines() if not line.lstrip().startswith(("%", "!"))]
    try:
        tree = ast.parse("\n".join(lines))
    except SyntaxError:
        return bool(re.search(r"^\s*assert\b", source, re.M))
    return any(isinstance(node, ast.Assert) for node in ast.walk(tree))


def _plain(text: str) -> str:
    """Markdown reduced to prose: code blocks and display math out; inline code and
    math kept as their content (their numbers count, their TeX commands do not)."""
    text = re.sub(r"```.*?```", " ", text, flags=re.S)
    text = re.sub(r"\$\$.*?\$\$", " [equation] ", text, flags=re.S)
    text = re.sub(r"`([^`]*)`", r"\1", text)
    text = re.sub(r"\$([^$]*)\$", lambda m: re.sub(r"\\[A-Za-z]+", " ", m.group(1)), text)
    text = re.sub(r"\[([^\]]*)\]\([^)]*\)", r"\1", text)  # links: their text
    return text


def _sentences(block: str) -> list[str]:
    """A paragraph's sentences; a table's rows and a list's items are sentences too."""
    out = []
    for item in re.split(r"\n(?=\s*(?:[*+-]|\d+\.)\s)|\n(?=\s*\|)", block):
        if re.fullmatch(r"\s*\|?[\s:|-]*\|[\s:|-]*", item):
            continue  # a table's rule
        item = " ".join(item.split())
        # split after . ! ? followed by a space and an upper-case letter, and after a
        # marker (which belongs to the sentence it ends)
        parts = re.split(r"(?<=[.!?])\s+(?=[A-Z*(\"'])|(?<=-->)\s+", item)
        out += [s for s in parts if s.strip()]
    return out


def _kind(sentence: str) -> str | None:
    text = _plain(_MARKER.sub("", sentence))
    if text.rstrip(" *_)").endswith("?"):
        return None
    if _PERCENT.search(text):
        return "percentage"
    if _VERDICT.search(text):
        return "comparison"
    if _PRECISE.search(text):
        return "number"
    return None


def _blocks(source: str):
    """A Markdown cell's blocks (paragraphs, lists, tables), each with the marker of the
    line standing alone before it, headings left out."""
    marker = None
    for block in re.split(r"\n\s*\n", source):
        lines = [line for line in block.splitlines() if not line.lstrip().startswith("#")]
        if lines and _MARKER.fullmatch(lines[0].strip()):
            marker, lines = _MARKER.fullmatch(lines[0].strip()), lines[1:]
        text = "\n".join(lines).strip()
        if text:
            yield marker, text
        marker = None


def find_claims(notebook: dict) -> list[Claim]:
    """Every claim of a notebook's Markdown, backed or not.

    Parameters
    ----------
    notebook : dict
        The notebook, as read by :func:`json.load` (nbformat 4: cells with ``id``).

    Returns
    -------
    list of Claim
        In the order of the lecture.

    Raises
    ------
    ValueError
        If a marker is malformed.
    """
    _check_markers(notebook)
    cells = notebook["cells"]
    asserting = {
        c.get("id"): _asserts("".join(c["source"])) for c in cells if c["cell_type"] == "code"
    }
    found = []
    for i, cell in enumerate(cells):
        if cell["cell_type"] != "markdown":
            continue
        beside = [
            cells[j]
            for j in (i - 1, i + 1)
            if 0 <= j < len(cells) and cells[j]["cell_type"] == "code"
        ]
        near = next((c.get("id") for c in beside if asserting.get(c.get("id"))), None)
        source = "".join(cell["source"])
        for block_marker, block in _blocks(source):
            if _EXEMPT_OPENING.match(block):
                continue
            for sentence in _sentences(block):
                kind = _kind(sentence)
                if kind is None:
                    continue
                own = _MARKER.search(sentence)
                marker = own or block_marker
                found.append(
                    _judge(cell.get("id", f"#{i}"), sentence, kind, marker, near, asserting)
                )
    return found


def _judge(cell_id, sentence, kind, marker, near, asserting) -> Claim:
    text = " ".join(_MARKER.sub("", sentence).split())
    if marker is not None and marker.group(1) == "given":
        return Claim(cell_id, text, kind, "given")
    if marker is not None:  # backed: ID
        target = marker.group(2)
        if target is None:
            return Claim(cell_id, text, kind, None, "<!-- backed: ID --> names no cell")
        if target not in asserting:
            return Claim(cell_id, text, kind, None, f"backed by {target!r}: no such code cell")
        if not asserting[target]:
            return Claim(cell_id, text, kind, None, f"backed by {target!r}: it asserts nothing")
        return Claim(cell_id, text, kind, target)
    if near is not None:
        return Claim(cell_id, text, kind, near)
    return Claim(
        cell_id, text, kind, None, "no asserting code cell beside it, and no backed/given marker"
    )


def _check_markers(notebook: dict) -> None:
    """Raise on a malformed marker (``<!-- backed -->`` without an id, an id on ``given``)."""
    for cell in notebook["cells"]:
        if cell["cell_type"] != "markdown":
            continue
        for comment in _ANY_MARKER.finditer("".join(cell["source"])):
            word = comment.group(1).strip().split(":")[0].strip()
            marker = _MARKER.fullmatch(comment.group(0))
            wrong = marker is None or (marker.group(1) == "backed") != bool(marker.group(2))
            if word in ("backed", "given") and wrong:
                raise ValueError(
                    f"cell {cell.get('id')}: malformed marker {comment.group(0)!r}; write "
                    "<!-- given --> or <!-- backed: CELL_ID -->"
                )


def unbacked_claims(source) -> list[Claim]:
    """The claims of a lecture that no asserting cell backs, and the markers that name no
    asserting cell.

    Parameters
    ----------
    source : str, path-like or dict
        A notebook (``.ipynb``), or one already read (:func:`find_claims`'s).

    Returns
    -------
    list of Claim
        Empty when every claim is backed.

    Raises
    ------
    ValueError
        If a marker is malformed (``<!-- backed -->`` without an id, or an unknown
        marker word).
    """
    notebook = source if isinstance(source, dict) else json.loads(pathlib.Path(source).read_text())
    return [c for c in find_claims(notebook) if c.backed_by is None]
