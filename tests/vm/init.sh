#!/bin/busybox sh
# SPDX-License-Identifier: MIT
# The VM's /init: load the 9p and overlay modules, make the host's root (shared read-only over 9p) the guest's
# root with a tmpfs overlay on top, add this kernel's modules, run the job the host wrote into the "out" share,
# store its exit status there, power off.
/bin/busybox --install -s /bin
export PATH=/bin
mount -t proc proc /proc
mount -t sysfs sys /sys
mount -t devtmpfs dev /dev
while read -r m; do insmod "$m" || echo "fcvm: insmod $m failed"; done < /boot-modules

die() { echo "fcvm: $*"; poweroff -f; }
mount -t 9p -o trans=virtio,version=9p2000.L,ro,cache=loose,msize=262144 hostroot /lower || die "no host root"
mount -t tmpfs -o size=768m tmpfs /upper
mkdir -p /upper/u /upper/w
mount -t overlay overlay -o lowerdir=/lower,upperdir=/upper/u,workdir=/upper/w /newroot || die "no overlay"
r=/newroot
mkdir -p $r/lib/modules
cp -a /lib/modules/. $r/lib/modules/
mount -t proc proc $r/proc
mount -t sysfs sys $r/sys
mount -t devtmpfs dev $r/dev
mkdir -p $r/dev/pts $r/dev/shm
mount -t devpts devpts $r/dev/pts
mount -t tmpfs tmpfs $r/dev/shm
# /tmp stays the overlay's: the host's /tmp shows through (a checkout there, e.g. a CI clone, keeps its path), writes
# land in the upper tmpfs
mount -t tmpfs tmpfs $r/run
mount -t configfs configfs $r/sys/kernel/config
mount -t debugfs debugfs $r/sys/kernel/debug
mkdir -p $r/run/fcvm/out
mount -t 9p -o trans=virtio,version=9p2000.L,cache=none hostout $r/run/fcvm/out || die "no out share"

t0=$(cut -d' ' -f1 /proc/uptime)
HOME=/root PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin PYTHONDONTWRITEBYTECODE=1 \
  FCVM_OUT=/run/fcvm/out chroot $r /bin/sh /run/fcvm/out/job > $r/run/fcvm/out/scenario.log 2>&1
rc=$?
t1=$(cut -d' ' -f1 /proc/uptime)
echo "$t0 $t1" > $r/run/fcvm/out/uptime
echo $rc > $r/run/fcvm/out/rc
echo "fcvm: job exited with $rc"
sync
poweroff -f
