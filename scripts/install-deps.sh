#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# The one list of Debian packages filtercam needs to build, test and cross-build (Python packages live in pyproject.toml).
set -euo pipefail

packages=(
  # build
  build-essential cmake ninja-build pkg-config git
  # host library
  libusb-1.0-0-dev libv4l-dev v4l-utils libcamera-dev libopenexr-dev openexr libgpiod-dev gpiod
  # the scan journal's CRC-32
  zlib1g-dev
  # firmware cross-build and its emulator
  gcc-arm-none-eabi libnewlib-arm-none-eabi binutils-arm-none-eabi qemu-system-arm dfu-util
  # sanitizers and the fuzzer
  clang libclang-rt-14-dev llvm valgrind
  # Python: Debian's interpreter, because umockdev's GObject bindings exist only for it
  python3 python3-dev python3-venv python3-pip python3-gi
  # emulated USB devices for libusb and pyusb
  umockdev libumockdev-dev gir1.2-umockdev-1.0
  # the VM tier (tests/vm): the emulator, the initramfs tools, and the host tools run inside the guest
  qemu-system-x86 busybox-static cpio kmod usbutils udev libcamera-ipa libcamera-tools
)

if [ "$(id -u)" -ne 0 ]; then sudo=sudo; else sudo=; fi
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ "${#missing[@]}" -gt 0 ]; then
  echo "install-deps: installing ${missing[*]}"
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}"
else
  echo "install-deps: all ${#packages[@]} Debian packages present"
fi
