# SPDX-License-Identifier: MIT
# Helpers for the scenarios (sourced inside the VM; $FILTERCAM_REPO and $FCVM_OUT are set by tests/vm/init.sh).
OUT=${FCVM_OUT:-/tmp}
BUILD=${FILTERCAM_BUILD:-$FILTERCAM_REPO/build/default}
export PATH="$FILTERCAM_REPO/.venv/bin:$PATH"
# The guest's one emulated CPU stalls for hundreds of milliseconds when the host is loaded: a wider retransmission
# margin than USB's 20 ms (PROTOCOL.md 3), as for the other emulated links.
export FILTERCAM_LINK_MARGIN_MS=${FILTERCAM_LINK_MARGIN_MS:-500}
BG_PIDS=""

step() { printf '\n=== %s (%s s)\n' "$1" "$(cut -d' ' -f1 /proc/uptime)"; }
die() { echo "FAIL: $*"; exit 1; }
expect_in() { grep -qF -- "$2" "$1" || die "$1 lacks: $2"; }

# udevd, so that libusb (built with udev) receives hotplug events.
start_udev() {
  /lib/systemd/systemd-udevd --daemon
  udevadm trigger --action=add >/dev/null 2>&1 || true
  udevadm settle --timeout=30 || true
}

# filtercam-sim-gadget in the background, its log in $OUT/gadget.log. At a higher priority than the host programs:
# a real controller has a CPU of its own, while here it shares the guest's one emulated CPU with them.
gadget() {
  nice -n -10 "$BUILD/sim/filtercam-sim-gadget" "$@" > "$OUT/gadget.log" 2>&1 &
  GADGET_PID=$!
  BG_PIDS="$BG_PIDS $GADGET_PID"
}

# usb_board SERIAL [GADGET-OPTIONS...]: dummy_hcd + raw_gadget, udevd, and the simulated controller on them, enumerated.
usb_board() {
  serial=$1; shift
  modprobe dummy_hcd
  modprobe raw_gadget
  start_udev
  gadget --serial "$serial" "$@"
  wait_usb 1209:0001 present
}

# wait_usb VID:PID present|absent: poll the kernel's device list (at most 60 s of guest time).
wait_usb() {
  i=0
  while :; do
    if lsusb -d "$1" >/dev/null 2>&1; then now=present; else now=absent; fi
    [ "$now" = "$2" ] && return 0
    i=$((i + 1))
    [ $i -le 600 ] || die "USB device $1 not $2 after 60 s"
    sleep 0.1
  done
}

fc() { filtercam "$@"; }

cleanup() { for p in $BG_PIDS; do kill "$p" 2>/dev/null || true; done; wait 2>/dev/null || true; }
trap cleanup EXIT

# video_node NAME: the /dev/videoN whose driver card name starts with NAME.
video_node() {
  for d in /sys/class/video4linux/video*; do
    case "$(cat "$d/name")" in "$1"*) echo "/dev/$(basename "$d")"; return 0 ;; esac
  done
  die "no video node named $1*"
}

# wait_for WHAT CMD...: poll CMD (at most 30 s of guest time).
wait_for() {
  what=$1; shift
  i=0
  until "$@"; do
    i=$((i + 1))
    [ $i -le 300 ] || die "$what not there after 30 s"
    sleep 0.1
  done
}
