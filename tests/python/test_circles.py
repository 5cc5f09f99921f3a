# SPDX-License-Identifier: MIT
"""scripts/circles.py, the check that the C files of one folder call each other in one direction: it finds a
circle through calls and function pointers, and is not fooled by struct members, static functions, comments,
strings or alternative implementations of one interface."""
from __future__ import annotations

import importlib.util
import subprocess
import sys
from pathlib import Path
from types import ModuleType

REPO = Path(__file__).resolve().parents[2]


def _circles() -> ModuleType:
    spec = importlib.util.spec_from_file_location("circles", REPO / "scripts" / "circles.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


circles = _circles()


def _graph(tmp_path: Path, files: dict[str, str]) -> dict[str, set[str]]:
    for name, text in files.items():
        (tmp_path / name).write_text(text)
    return circles.folder_graph(sorted(tmp_path / name for name in files))


def test_a_call_back_is_a_circle(tmp_path: Path) -> None:
    graph = _graph(
        tmp_path,
        {
            "upper.c": "#include \"lower.h\"\nint upper_run(void)\n{\n    return lower_step(1);\n}\n",
            "lower.c": "int lower_step(int x)\n{\n    if (x) {\n        upper_run();\n    }\n    return x;\n}\n",
            "leaf.c": "int leaf(void) { return 0; }\n",
        },
    )
    assert graph == {"upper.c": {"lower.c"}, "lower.c": {"upper.c"}, "leaf.c": set()}
    assert circles.components(graph) == [["lower.c", "upper.c"]]


def test_a_function_pointer_in_an_initialiser_is_a_dependency(tmp_path: Path) -> None:
    graph = _graph(
        tmp_path,
        {
            "ops.c": "struct ops { int (*run)(void); };\nconst struct ops table = {.run = impl_run};\n",
            "impl.c": "int impl_run(void)\n{\n    return 0;\n}\n",
        },
    )
    assert graph["ops.c"] == {"impl.c"}


def test_a_file_scope_object_is_a_dependency_of_its_readers(tmp_path: Path) -> None:
    # a kernel exported as a function-pointer object: choosing it from another file depends on the defining file
    graph = _graph(
        tmp_path,
        {
            "choose.c": "typedef int (*fn)(void);\nextern const fn fast;\nint tail(void)\n{\n    return 0;\n}\n"
                        "fn pick(void)\n{\n    return fast ? fast : tail;\n}\n",
            "fast.c": "typedef int (*fn)(void);\nstatic int run(void)\n{\n    return tail();\n}\n"
                      "const fn fast = run;\nstatic int hidden = 1;\n",
        },
    )
    assert graph == {"choose.c": {"fast.c"}, "fast.c": {"choose.c"}}
    assert circles.components(graph) == [["choose.c", "fast.c"]]


def test_members_statics_comments_and_strings_are_not_calls(tmp_path: Path) -> None:
    graph = _graph(
        tmp_path,
        {
            "a.c": (
                "static int helper(void) { return 1; }\n"
                "int a_entry(struct s *p)\n{\n"
                "    /* b_entry() is named in a comment */\n"
                '    const char *m = "b_entry()";\n'
                "    return p->b_entry + p[0].b_entry + helper() + (m != 0);\n}\n"
            ),
            "b.c": "static int helper(void) { return 2; }\nint b_entry(void) { return a_entry(0) + helper(); }\n",
        },
    )
    assert graph == {"a.c": set(), "b.c": {"a.c"}}
    assert circles.components(graph) == []


def test_alternative_implementations_are_not_a_circle(tmp_path: Path) -> None:
    # Two backends of one interface (one is compiled into a build) and the common file above both.
    def backend(n: str) -> str:
        own = f"int backend_{n}(void) {{ return 0; }}\n"
        return own + f"int backend_get(void) {{ return backend_{n}() + common_fail(); }}\n"

    graph = _graph(
        tmp_path,
        {
            "common.c": "int common_use(void)\n{\n    return backend_get();\n}\n",
            "errors.c": "int common_fail(void)\n{\n    return -1;\n}\n",
            "v1.c": backend("v1"),
            "v2.c": backend("v2"),
        },
    )
    assert graph == {"common.c": {"v1.c", "v2.c"}, "errors.c": set(), "v1.c": {"errors.c"}, "v2.c": {"errors.c"}}
    assert circles.components(graph) == []


def test_the_tree_has_no_circle_but_the_known_ones() -> None:
    done = subprocess.run([sys.executable, str(REPO / "scripts" / "circles.py")], capture_output=True, text=True)
    assert done.returncode == 0, done.stdout + done.stderr
