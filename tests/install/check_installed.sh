#!/bin/sh
# SPDX-License-Identifier: MIT
# Install the development files of a build tree into a fresh prefix, then build a C and a C++ program against that
# prefix only (pkg-config flags, no source-tree include path) and run them.
#   check_installed.sh BUILD_DIR SOURCE_DIR CC CXX
set -eu
build=$1 src=$2 cc=$3 cxx=$4
prefix=$(mktemp -d)
trap 'rm -rf "$prefix"' EXIT
cmake --install "$build" --prefix "$prefix" --component devel >/dev/null
pc=$(find "$prefix" -name filtercam.pc)
export PKG_CONFIG_PATH="$(dirname "$pc")"
cflags=$(pkg-config --cflags filtercam)
libs=$(pkg-config --libs filtercam)
libdir=$(pkg-config --variable=libdir filtercam)
case "$cflags" in *"$src"*) echo "include path points into the source tree: $cflags" >&2; exit 1 ;; esac
"$cc" -std=c11 -Wall -Wextra -Werror -pedantic $cflags "$src/tests/install/consumer.c" -o "$prefix/consumer_c" $libs
"$cxx" -std=c++17 -Wall -Wextra -Werror $cflags "$src/tests/install/consumer.cpp" -o "$prefix/consumer_cpp" $libs
LD_LIBRARY_PATH="$libdir" "$prefix/consumer_c"
LD_LIBRARY_PATH="$libdir" "$prefix/consumer_cpp"
echo "installed headers and library: C and C++ consumers built and ran"
