# SPDX-License-Identifier: MIT
# bench/device/bench_cli_start.py inside the guest, where a CLI start is slowest (emulation): this tree's package
# against the baseline package in build/bench-cli-baseline (pip install --no-deps --target of an earlier commit).
# not in all: a benchmark
set -eu
. "$FILTERCAM_REPO/tests/vm/lib.sh"
[ -d "$FILTERCAM_REPO/build/bench-cli-baseline/filtercam" ] || die "no baseline package in build/bench-cli-baseline"
python3 "$FILTERCAM_REPO/bench/device/bench_cli_start.py" --baseline "$FILTERCAM_REPO/build/bench-cli-baseline" \
  --rounds "${FILTERCAM_BENCH_ROUNDS:-3}"
