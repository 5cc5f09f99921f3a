# SPDX-License-Identifier: MIT
"""Parser of the protocol's single-source tables (protocol/include/fcproto/*.def), Python stdlib only."""
from __future__ import annotations

import dataclasses
import pathlib
import re

DEF_DIR = pathlib.Path(__file__).resolve().parents[1] / "include" / "fcproto"

C_TYPES = {  # ctype -> (struct format char, size, signed)
    "uint8_t": ("B", 1, False), "int8_t": ("b", 1, True),
    "uint16_t": ("H", 2, False), "int16_t": ("h", 2, True),
    "uint32_t": ("I", 4, False), "int32_t": ("i", 4, True),
    "uint64_t": ("Q", 8, False),
}


@dataclasses.dataclass
class Field:
    ctype: str
    name: str
    count: int
    unit: str
    min: int
    max: int
    doc: str
    offset: int = 0

    @property
    def size(self) -> int:
        return C_TYPES[self.ctype][1]


@dataclasses.dataclass
class Message:
    id: int
    NAME: str
    name: str
    dir: str
    accept: list[str]
    reply: str
    timeout_ms: int
    doc: str
    fields: list[Field]

    @property
    def payload_len(self) -> int:
        return sum(f.size * f.count for f in self.fields)


@dataclasses.dataclass
class Tables:
    messages: list[Message]
    states: list[tuple[int, str, str]]
    errors: list[tuple[int, str, int, str, str, str, str]]  # value, name, wire, meaning, remedy, field, detail
    faults: list[tuple[int, str, str, str, str]]  # value, name, meaning, remedy, axis and detail
    bits: list[tuple[str, str, int, str, str]]  # (kind BIT/ENUM, group, value, NAME, doc)
    config: list[tuple[int, str, str, int, int, int, str]]
    version: tuple[int, int]


def _strip_comments(text: str) -> str:
    out, i, n = [], 0, len(text)
    while i < n:
        if text[i] == '"':
            j = i + 1
            while text[j] != '"':
                j += 2 if text[j] == "\\" else 1
            out.append(text[i:j + 1])
            i = j + 1
        elif text.startswith("/*", i):
            i = text.index("*/", i) + 2
        elif text.startswith("//", i):
            i = text.index("\n", i)
        else:
            out.append(text[i])
            i += 1
    return "".join(out)


def _calls(text: str, macro: str) -> list[list[str]]:
    """Argument lists (top-level split, stripped) of every call of `macro` in text."""
    result = []
    for m in re.finditer(r"\b%s\s*\(" % re.escape(macro), text):
        i, depth, args, cur = m.end(), 1, [], []
        while depth:
            c = text[i]
            if c == '"':
                j = i + 1
                while text[j] != '"':
                    j += 2 if text[j] == "\\" else 1
                cur.append(text[i:j + 1])
                i = j + 1
                continue
            if c == "(":
                depth += 1
            elif c == ")":
                depth -= 1
                if depth == 0:
                    break
            elif c == "," and depth == 1:
                args.append("".join(cur).strip())
                cur = []
                i += 1
                continue
            cur.append(c)
            i += 1
        args.append("".join(cur).strip())
        result.append(args)
    return result


def _int(expr: str) -> int:
    """Value of an integer literal expression of the tables ("0x1F", "-2147483647 - 1", "18446744073709551615u")."""
    clean = re.sub(r"(?<=[0-9A-Fa-f])[uUlL]+\b", "", expr)
    if not re.fullmatch(r"[0-9xXa-fA-F\s+\-()]+", clean):
        raise ValueError(f"not an integer literal expression: {expr!r}")
    return int(eval(clean, {"__builtins__": {}}, {}))  # noqa: S307 - only digits and + - ( ) pass the check


def _str(s: str) -> str:
    if not (s.startswith('"') and s.endswith('"')):
        raise ValueError(f"expected a string literal: {s!r}")
    return bytes(s[1:-1], "utf-8").decode("unicode_escape")


def _fields(arg: str) -> list[Field]:
    out: list[Field] = []
    for m in re.finditer(r"\b(FCP_F|FCP_A)\s*\(", arg):
        args = _calls(arg[m.start():], m.group(1))[0]
        if m.group(1) == "FCP_F":
            args.insert(2, "1")
        ctype, name, count, unit, lo, hi, doc = args
        out.append(Field(ctype, name, _int(count), _str(unit), _int(lo), _int(hi), _str(doc)))
    off = 0
    for f in out:
        f.offset = off
        off += f.size * f.count
    return out


def _read(name: str) -> str:
    return _strip_comments((DEF_DIR / name).read_text(encoding="utf-8"))


def load() -> Tables:
    msgs = []
    for a in _calls(_read("messages.def"), "FCP_MSG"):
        accept = [] if a[4] == "0" else [s.strip().removeprefix("FCP_SB_") for s in a[4].split("|")]
        msgs.append(Message(_int(a[0]), a[1], a[2], a[3], accept, a[5], _int(a[6]), _str(a[7]), _fields(a[8])))
    states = [(_int(a[0]), a[1], _str(a[2])) for a in _calls(_read("states.def"), "FCP_STATE")]
    errors = [(_int(a[0]), a[1], _int(a[2]), _str(a[3]), _str(a[4]), _str(a[5]), _str(a[6]))
              for a in _calls(_read("errors.def"), "FCP_ERROR")]
    faults = [(_int(a[0]), a[1], _str(a[2]), _str(a[3]), _str(a[4])) for a in _calls(_read("faults.def"), "FCP_FAULT")]
    bits_text = _read("bits.def")
    bits = [("BIT", a[0], _int(a[1]), a[2], _str(a[3])) for a in _calls(bits_text, "FCP_BIT")]
    bits += [("ENUM", a[0], _int(a[1]), a[2], _str(a[3])) for a in _calls(bits_text, "FCP_ENUM")]
    config = [(_int(a[0]), a[1], _str(a[2]), _int(a[3]), _int(a[4]), _int(a[5]), _str(a[6]))
              for a in _calls(_read("config.def"), "FCP_CFG")]
    codes = (DEF_DIR / "codes.h").read_text(encoding="utf-8")
    major = int(re.search(r"#define FCP_PROTO_MAJOR (\d+)", codes).group(1))
    minor = int(re.search(r"#define FCP_PROTO_MINOR (\d+)", codes).group(1))
    return Tables(msgs, states, errors, faults, bits, config, (major, minor))
