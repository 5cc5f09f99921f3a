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
# The library exports its API and nothing else: every function a public header declares at file scope, and no
# symbol without the fc_/fcp_ prefix.
exported=$(nm -D --defined-only "$libdir/libfiltercam.so" | awk '{print $3}')
other=$(echo "$exported" | grep -v '^fc_\|^fcp_' || true)
[ -z "$other" ] || { echo "exported without the fc_/fcp_ prefix: $other" >&2; exit 1; }
declared=$(grep -h -E '^(FC_API )?[A-Za-z_][A-Za-z_0-9 ]*[ *](fc|fcp)_[a-z0-9_]+\(' "$prefix"/include/filtercam/*.h \
           "$prefix"/include/fcproto/*.h | grep -v -E '^(static|typedef|extern|#)' |
           sed -E 's/^[^(]*[ *]((fc|fcp)_[a-z0-9_]+)\(.*/\1/' | sort -u)
for f in $declared; do
  echo "$exported" | grep -qx "$f" || { echo "$f is declared in a public header but not exported (FC_API?)" >&2; exit 1; }
done
echo "exports: $(echo "$exported" | wc -l) symbols, all fc_/fcp_; $(echo "$declared" | wc -w) declared functions all exported"
# libcamera is no dependency of libfiltercam.so: its backend is the module beside it, dlopen()ed on first use.
if ldd "$libdir/libfiltercam.so" | grep -q 'libcamera\|lttng'; then
  echo "libfiltercam.so links libcamera or lttng-ust: $(ldd "$libdir/libfiltercam.so")" >&2; exit 1
fi
if pkg-config --exists libcamera && [ ! -f "$libdir/libfiltercam-libcamera.so" ]; then
  echo "libfiltercam-libcamera.so is not installed beside libfiltercam.so in $libdir" >&2; exit 1
fi
echo "libraries: $(cd "$libdir" && ls libfiltercam*.so | tr '\n' ' ')(libcamera only in the module)"
want="module missing"
if pkg-config --exists libcamera; then want="module loaded"; fi
out=$(env -u FILTERCAM_LIBCAMERA_MODULE LD_LIBRARY_PATH="$libdir" "$prefix/consumer_c")
echo "$out"
case "$out" in *"libcamera backend: $want"*) ;; *) echo "expected 'libcamera backend: $want'" >&2; exit 1 ;; esac
LD_LIBRARY_PATH="$libdir" "$prefix/consumer_cpp"
echo "installed headers and library: C and C++ consumers built and ran"
