# SPDX-License-Identifier: MIT
# The VM itself: Debian's kernel, the host root as the guest's, every peer module loadable.
set -eu
uname -r
test -f "$FILTERCAM_REPO/tests/vm/vm.py"
for m in dummy_hcd raw_gadget vivid vimc v4l2loopback gpio-sim; do modprobe "$m"; done
lsmod
ls /dev/video* /dev/raw-gadget
echo ok
