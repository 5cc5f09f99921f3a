#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Style checks: ruff (lint + import order) on all Python, mypy --strict on the filtercam package (both configured in
# pyproject.toml), and clang-format (.clang-format) on the C/C++ files that scripts/clang-format.files selects.
# Also scripts/circles.py (standard library only): no circle between the C files of one folder.
#   bash scripts/style.sh             check; non-zero exit on any finding
#   bash scripts/style.sh --apply-c   reformat every tracked C/C++ file once and select them all for the check
# Needs the lint extra: .venv/bin/pip install -e '.[lint]' (or pip install ruff mypy clang-format).
set -euo pipefail
cd "$(dirname "$0")/.."
bin=${FILTERCAM_LINT_BIN:-.venv/bin}
list=scripts/clang-format.files

all_c() { git ls-files '*.c' '*.h' '*.cpp' '*.hpp'; }
selected_c() { grep -v '^\s*\(#\|$\)' "$list" | xargs -r git ls-files -- | grep -E '\.(c|h|cpp|hpp)$' || true; }

if [ "${1:-}" = "--apply-c" ]; then
  all_c | xargs "$bin/clang-format" -i
  printf '# SPDX-License-Identifier: MIT\n# git pathspecs of the C/C++ files clang-format checks (scripts/style.sh).\n*\n' > "$list"
  echo "reformatted $(all_c | wc -l) files; $list now selects all of them"
  exit 0
fi
[ $# -eq 0 ] || { echo "usage: $0 [--apply-c]" >&2; exit 2; }

status=0
echo "ruff";         "$bin/ruff" check . || status=1
echo "mypy";         "$bin/mypy" || status=1
files=$(selected_c)
echo "clang-format ($(echo "$files" | grep -c . || true) files selected by $list)"
[ -z "$files" ] || echo "$files" | xargs "$bin/clang-format" --dry-run --Werror || status=1
echo "circles";      python3 scripts/circles.py || status=1
exit $status
