#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""Fail if the C files of one folder call each other in a circle.

A file depends on another file of its folder when it names a function with external linkage that the other one
defines (a call or a function pointer). A circle is a strongly connected component of that graph with more than one
file. Only the standard library: comments, strings and preprocessor lines are stripped, then the top level of each
file is scanned for function definitions (`name(...) {` outside any brace).

    python3 scripts/circles.py            every folder with tracked .c files; exit 1 on a circle
    python3 scripts/circles.py DIR...     only those folders

scripts/style.sh runs it. KNOWN_OPEN lists the circles not broken yet, each with its reason; one listed there is
reported but does not fail, and one that is gone (or changed) fails until its entry is removed, so the list only
shrinks.
"""

from __future__ import annotations

import re
import subprocess
import sys
from collections import defaultdict
from pathlib import Path

# Circles not broken yet: folder -> its files. Remove an entry when its circle is gone (the check then insists).
KNOWN_OPEN: dict[str, frozenset[str]] = {}

_LEXEME = re.compile(
    r"""/\*.*?\*/|//[^\n]*|"(?:\\.|[^"\\\n])*"|'(?:\\.|[^'\\\n])*'|^[ \t]*\#(?:[^\n]*\\\n)*[^\n]*""",
    re.DOTALL | re.MULTILINE,
)
_TOKEN = re.compile(r"\d[\w.]*|[A-Za-z_]\w*|->|==|[{}();.=]")


def tokens(source: str) -> list[str]:
    """Identifiers and the punctuation that shapes the top level, with comments, literals, directives, numbers and
    member names (after `.` or `->`: a struct field, not a function) removed."""
    out: list[str] = []
    member = False
    for tok in _TOKEN.findall(_LEXEME.sub(" ", source)):
        if tok in (".", "->"):
            member = True
            continue
        if not (member or tok[0].isdigit()):
            out.append(tok)
        member = False
    return out


def scan(source: str) -> tuple[set[str], set[str]]:
    """Return (functions and initialised objects with external linkage this file defines, identifiers it names
    inside function bodies and initialisers)."""
    defined: set[str] = set()
    named: set[str] = set()
    depth = 0
    paren = 0
    declaration: list[str] = []  # the tokens of the current top-level declaration
    initialiser = False  # inside a top-level `= ...;` (a function named there is referenced)
    for tok in tokens(source):
        if depth > 0:
            if tok == "{":
                depth += 1
            elif tok == "}":
                depth -= 1
            elif tok not in "();":
                named.add(tok)
            continue
        if tok == "(":
            paren += 1
            declaration.append(tok)
        elif tok == ")":
            paren -= 1
            declaration.append(tok)
        elif tok == ";" and paren == 0:
            declaration = []
            initialiser = False
        elif tok == "=":
            initialiser = True
            # `T name = …;` at file scope defines an object with external linkage (e.g. a kernel's function pointer)
            if paren == 0 and declaration and declaration[-1].isidentifier() and not {"static", "extern", "typedef"} \
                    & set(declaration):
                defined.add(declaration[-1])
        elif initialiser:
            if tok.isidentifier():
                named.add(tok)
        elif tok == "{":
            depth = 1
            if not initialiser and declaration and declaration[-1] == ")" and "(" in declaration:
                name = declaration[declaration.index("(") - 1]
                if "static" not in declaration and name.isidentifier():
                    defined.add(name)
            declaration = []
        elif tok == "}":
            declaration = []
        else:
            declaration.append(tok)
    return defined, named


def components(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components of more than one node (Tarjan, iterative)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []
    for root in sorted(graph):
        if root in index:
            continue
        work = [(root, iter(sorted(graph[root])))]
        index[root] = low[root] = len(index)
        stack.append(root)
        on_stack.add(root)
        while work:
            node, children = work[-1]
            child = next(children, None)
            if child is not None:
                if child not in index:
                    index[child] = low[child] = len(index)
                    stack.append(child)
                    on_stack.add(child)
                    work.append((child, iter(sorted(graph[child]))))
                elif child in on_stack:
                    low[node] = min(low[node], index[child])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[node])
            if low[node] == index[node]:
                members = []
                while True:
                    member = stack.pop()
                    on_stack.discard(member)
                    members.append(member)
                    if member == node:
                        break
                if len(members) > 1:
                    found.append(sorted(members))
    return found


def folder_graph(files: list[Path]) -> dict[str, set[str]]:
    """File name -> the files of the same folder whose functions it names."""
    scanned = {f.name: scan(f.read_text(encoding="utf-8", errors="replace")) for f in files}
    owners: dict[str, set[str]] = defaultdict(set)  # alternatives (gpio_v1.c / gpio_v2.c) define the same names
    for name, (defined, _) in scanned.items():
        for function in defined:
            owners[function].add(name)
    graph: dict[str, set[str]] = {}
    for name, (defined, named) in scanned.items():
        graph[name] = {o for i in named - defined if i in owners for o in owners[i]} - {name}
    return graph


def main(argv: list[str]) -> int:
    root = Path(__file__).resolve().parent.parent
    listed = subprocess.run(["git", "ls-files", "*.c"], cwd=root, check=True, capture_output=True, text=True)
    by_folder: dict[Path, list[Path]] = defaultdict(list)
    for line in listed.stdout.splitlines():
        path = root / line
        by_folder[path.parent.relative_to(root)].append(path)
    wanted = {Path(a).resolve().relative_to(root) for a in argv} if argv else set(by_folder)
    unknown = wanted - set(by_folder)
    if unknown:
        print(f"circles: no tracked .c files in {', '.join(map(str, sorted(unknown)))}", file=sys.stderr)
        return 2
    status = 0
    known = 0
    for folder in sorted(wanted):
        graph = folder_graph(by_folder[folder])
        found = components(graph)
        expected = KNOWN_OPEN.get(folder.as_posix())
        for members in found:
            calls = "; ".join(f"{m} -> {', '.join(sorted(graph[m] & set(members)))}" for m in members)
            if expected is not None and frozenset(members) == expected:
                known += 1
                print(f"{folder}: known circle (KNOWN_OPEN in {Path(__file__).name}): {calls}")
                continue
            status = 1
            print(f"{folder}: circle of {len(members)} files: {calls}")
            print("  give each file one direction: move what both call into a leaf file, or have the lower one")
            print("  return what the upper one must act on instead of calling it")
        if expected is not None and frozenset(expected) not in {frozenset(m) for m in found}:
            status = 1
            print(f"{folder}: the known circle {', '.join(sorted(expected))} is gone or changed: update KNOWN_OPEN")
    if status == 0:
        print(f"circles: none in {len(wanted)} folders" + (f" besides {known} known (KNOWN_OPEN)" if known else ""))
    return status


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
