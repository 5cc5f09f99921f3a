#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""Generate the tables of protocol/PROTOCOL.md and the Python message classes from the .def tables.

    fcpgen.py --write   rewrite the generated sections of PROTOCOL.md and host/python/filtercam/protocol_table.py
    fcpgen.py --check   exit 1 (naming what differs) if either is not what the tables generate
"""
from __future__ import annotations

import argparse
import os
import pathlib
import re
import sys
import tempfile

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
import fcpdefs  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parents[2]
DOC = ROOT / "protocol" / "PROTOCOL.md"
PYMOD = ROOT / "host" / "python" / "filtercam" / "protocol_table.py"
MARK = re.compile(r"<!-- fcpgen:begin (\S+) -->\n.*?<!-- fcpgen:end \1 -->", re.S)
DIRS = {"REQUEST": "request", "RESPONSE": "response", "EVENT": "event"}


def md(s: str) -> str:
    return s.replace("|", "\\|")


def rng(f: fcpdefs.Field) -> str:
    return f"{f.min:,} … {f.max:,}".replace(",", "\u2009") if f.min != f.max else f"= 0x{f.min:08X}"


def accepted(t: fcpdefs.Tables, m: fcpdefs.Message) -> list[str]:
    return [s[1] for s in t.states] if m.accept == ["ALL"] else m.accept


def sec_summary(t: fcpdefs.Tables) -> str:
    rows = ["| Id | Message | Direction | Payload | Success reply | Timeout | Accepted in states | Purpose |",
            "|---|---|---|---|---|---|---|---|"]
    for m in t.messages:
        req = m.dir == "REQUEST"
        states = ", ".join(accepted(t, m)) if len(accepted(t, m)) < len(t.states) else "all"
        rows.append(f"| 0x{m.id:02X} | `{m.NAME}` | {DIRS[m.dir]} | {m.payload_len} B | "
                    f"{'`' + m.reply + '`' if req else '—'} | {str(m.timeout_ms) + ' ms' if req else '—'} | "
                    f"{states if req else '—'} | {md(m.doc)} |")
    return "\n".join(rows)


def sec_layouts(t: fcpdefs.Tables) -> str:
    out = []
    for m in t.messages:
        out.append(f"#### 0x{m.id:02X} `{m.NAME}` — {DIRS[m.dir]}, {m.payload_len}-byte payload\n\n{md(m.doc)}\n")
        if not m.fields:
            out.append("Empty payload.\n")
            continue
        out += ["| Offset | Field | Type | Unit | Range | Meaning |", "|---|---|---|---|---|---|"]
        for f in m.fields:
            typ = f.ctype + (f"[{f.count}]" if f.count > 1 else "")
            out.append(f"| {f.offset} | `{f.name}` | {typ} | {md(f.unit)} | {rng(f)} | {md(f.doc)} |")
        out.append("")
    return "\n".join(out).rstrip()


def sec_acceptance(t: fcpdefs.Tables) -> str:
    names = [s[1] for s in t.states]
    rows = ["| Request | " + " | ".join(names) + " |", "|---|" + "---|" * len(names)]
    for m in (m for m in t.messages if m.dir == "REQUEST"):
        acc = accepted(t, m)
        rows.append(f"| `{m.NAME}` | " + " | ".join("yes" if s in acc else "BAD_STATE" for s in names) + " |")
    return "\n".join(rows)


def sec_states(t: fcpdefs.Tables) -> str:
    return "\n".join(["| Value | State | Meaning |", "|---|---|---|"] +
                     [f"| {v} | `{n}` | {md(d)} |" for v, n, d in t.states])


def sec_errors(t: fcpdefs.Tables) -> str:
    head = ["| Code | Error | In ERROR responses | Meaning | Remedy shown to the user |", "|---|---|---|---|---|"]
    return "\n".join(head +
                     [f"| {v} | `{n}` | {'yes' if w else 'no (local)'} | {md(m)} | {md(r)} |"
                      for v, n, w, m, r, *_ in t.errors])


def sec_error_fields(t: fcpdefs.Tables) -> str:
    return "\n".join(["| Code | Error | `ERROR.field` | `ERROR.detail` |", "|---|---|---|---|"] +
                     [f"| {v} | `{n}` | {md(f)} | {md(d)} |" for v, n, w, _, _, f, d in t.errors if w])


def sec_faults(t: fcpdefs.Tables) -> str:
    return "\n".join(["| Code | Fault | Meaning | Remedy shown to the user | `FAULT.axis` and `FAULT.detail` |",
                      "|---|---|---|---|---|"] +
                     [f"| {v} | `{n}` | {md(m)} | {md(r)} | {md(d)} |" for v, n, m, r, d in t.faults])


def sec_bits(t: fcpdefs.Tables) -> str:
    rows = ["| Group | Name | Value | Meaning |", "|---|---|---|---|"]
    for kind, group, v, name, doc in t.bits:
        val = f"bit {v} (0x{1 << v:02X})" if kind == "BIT" else f"{v} (0x{v:X})"
        rows.append(f"| {group} | `FCP_{group}_{name}` | {val} | {md(doc)} |")
    return "\n".join(rows)


def sec_config(t: fcpdefs.Tables) -> str:
    rows = ["| Key | Name | Unit | Range | Default | Meaning |", "|---|---|---|---|---|---|"]
    rows += [f"| 0x{k:04X} | `{n}` | {md(u)} | {lo} … {hi} | {d} | {md(doc)} |" for k, n, u, lo, hi, d, doc in t.config]
    axis = next(m for m in t.messages if m.NAME == "CONFIGURE_AXIS")
    rows += [f"| 0x1{a}{i:02X} | axis {a} `{f.name}` | {md(f.unit)} | {f.min} … {f.max} | 0 | CONFIGURE_AXIS field |"
             for a in range(1) for i, f in enumerate(axis.fields) if i > 0]
    return "\n".join(rows) + ("\n\nAxis keys repeat for axes 1–3 at 0x11xx, 0x12xx, 0x13xx "
                              "(`FCP_CFG_AXIS(axis, field)`).")


SECTIONS = {"summary": sec_summary, "layouts": sec_layouts, "acceptance": sec_acceptance, "states": sec_states,
            "errors": sec_errors, "error_fields": sec_error_fields, "faults": sec_faults, "bits": sec_bits,
            "config": sec_config}


def render_doc(t: fcpdefs.Tables, text: str) -> str:
    seen = set()

    def repl(m: re.Match[str]) -> str:
        seen.add(m.group(1))
        if m.group(1) not in SECTIONS:
            raise SystemExit(f"PROTOCOL.md: unknown generated section {m.group(1)!r}")
        return f"<!-- fcpgen:begin {m.group(1)} -->\n{SECTIONS[m.group(1)](t)}\n<!-- fcpgen:end {m.group(1)} -->"

    out = MARK.sub(repl, text)
    missing = set(SECTIONS) - seen
    if missing:
        raise SystemExit(f"PROTOCOL.md lacks generated sections: {', '.join(sorted(missing))}")
    return out


def render_py(t: fcpdefs.Tables) -> str:
    from fcpgen_py import render  # noqa: PLC0415 - sibling module, kept separate to keep files small
    return render(t)


def write_atomic(path: pathlib.Path, text: str) -> None:
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.name + ".")
    with os.fdopen(fd, "w", encoding="utf-8") as f:
        f.write(text)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    g = ap.add_mutually_exclusive_group(required=True)
    g.add_argument("--write", action="store_true")
    g.add_argument("--check", action="store_true")
    args = ap.parse_args()
    t = fcpdefs.load()
    wanted = {DOC: render_doc(t, DOC.read_text(encoding="utf-8")), PYMOD: render_py(t)}
    stale = [p for p, text in wanted.items() if not p.exists() or p.read_text(encoding="utf-8") != text]
    if args.check:
        for p in stale:
            print(f"{p.relative_to(ROOT)} disagrees with the .def tables: run protocol/tools/fcpgen.py --write",
                  file=sys.stderr)
        return 1 if stale else 0
    for p in stale:
        write_atomic(p, wanted[p])
        print(f"wrote {p.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
