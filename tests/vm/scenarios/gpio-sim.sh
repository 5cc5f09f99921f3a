# SPDX-License-Identifier: MIT
# The host's libgpiod backend against gpio-sim (built out of tree): one chip labelled "fc-head" made through
# configfs, its lines named as a head's would be; vm_gpio_sim_roles drives trigger, strobe edges with kernel
# timestamps, relay and interlock, playing the wiring through gpio-sim's sysfs (value, pull). Once per libgpiod
# generation the host build has (Debian bookworm: libgpiod 1.6.3, the v1 API; v2 when built from the gpiod sdist).
set -eu
. "$FILTERCAM_REPO/tests/vm/lib.sh"
modprobe gpio-sim
cfg=/sys/kernel/config/gpio-sim/fc
mkdir "$cfg" "$cfg/bank0"
echo fc-head > "$cfg/bank0/label"
echo 5 > "$cfg/bank0/num_lines"
i=0
for name in CAM_TRIGGER CAM_STROBE LIGHT_RELAY INTERLOCK SPARE; do
  mkdir "$cfg/bank0/line$i"
  echo "$name" > "$cfg/bank0/line$i/name"
  i=$((i + 1))
done
echo 1 > "$cfg/live"
chip=$(cat "$cfg/bank0/chip_name")
sysfs=/sys/devices/platform/$(cat "$cfg/dev_name")/$chip
step "gpioinfo (Debian's libgpiod tools): the chip and its named lines"
gpioinfo "$chip" | tee "$OUT/gpioinfo.txt"
expect_in "$OUT/gpioinfo.txt" '"CAM_STROBE"'
ran=0
for gen in v1 v2; do
  bin="$BUILD/tests/vm/vm_gpio_sim_roles_$gen"
  [ -x "$bin" ] || { echo "libgpiod $gen: not built in $BUILD (skipped)"; continue; }
  step "roles through the host backend built for libgpiod $gen"
  "$bin" "$sysfs"
  ran=$((ran + 1))
done
[ $ran -gt 0 ] || die "no vm_gpio_sim_roles_* binary in $BUILD/tests/vm"
echo "gpio-sim: all checks passed ($ran libgpiod generation(s))"
