# SPDX-License-Identifier: MIT
"""Build the VM tier's kernel and initramfs from Debian packages only, cached by package versions.

The kernel is the one the Debian mirror serves now (linux-image-amd64's dependency); the modules Debian does not
build (raw_gadget, vimc, gpio-sim, v4l2loopback) are compiled out of tree from linux-source and
v4l2loopback-dkms against the exactly matching linux-headers. The initramfs holds busybox, the modules and
tests/vm/init.sh; the guest's userland is the host's own root, shared read-only over 9p (see docs/vm-tests.md).

    python3 tests/vm/image.py [--print]     build if needed, print the image directory
"""

from __future__ import annotations

import argparse
import gzip
import hashlib
import json
import lzma
import os
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
# Modules loaded at boot (with their dependencies, from modules.dep): the 9p root, overlayfs, and every peer the
# scenarios use. Out-of-tree ones are marked so they are built first.
BOOT_MODULES = ["virtio_pci", "9pnet_virtio", "9p", "overlay", "configfs"]
PEER_MODULES = ["dummy_hcd", "raw_gadget", "usb_f_fs", "libcomposite", "vivid", "vimc", "v4l2loopback",
                "gpio-sim", "configfs"]
# Source files of the out-of-tree modules inside linux-source-X.Y.tar.xz (paths below linux-source-X.Y/).
KERNEL_SOURCES = {
    "raw_gadget": ["drivers/usb/gadget/legacy/raw_gadget.c"],
    "vimc": ["drivers/media/test-drivers/vimc/"],
    "gpio-sim": ["drivers/gpio/gpio-sim.c", "drivers/gpio/gpiolib.h", "kernel/irq/irq_sim.c"],
}


def log(msg: str) -> None:
    print(f"vm-image: {msg}", file=sys.stderr, flush=True)


def cache_root() -> Path:
    env = os.environ.get("FILTERCAM_VM_CACHE")
    if env:
        return Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "filtercam" / "vm"


def run(cmd: list[str], **kw) -> subprocess.CompletedProcess:
    return subprocess.run(cmd, check=True, **kw)


def candidate(pkg: str) -> str:
    """The version apt would install now (the mirror's current one)."""
    out = run(["apt-cache", "policy", pkg], capture_output=True, text=True).stdout
    m = re.search(r"Candidate:\s*(\S+)", out)
    if not m or m.group(1) == "(none)":
        raise SystemExit(f"vm-image: apt knows no installable version of {pkg}: run 'apt-get update' first")
    return m.group(1)


def kernel_abi() -> str:
    """linux-image-amd64 depends on linux-image-<abi>-amd64; returns '<abi>-amd64' (e.g. 6.1.0-59-amd64)."""
    out = run(["apt-cache", "depends", "linux-image-amd64"], capture_output=True, text=True).stdout
    m = re.search(r"Depends:\s*linux-image-(\d+\.\d+\.\d+-\d+-amd64)\b", out)
    if not m:
        raise SystemExit("vm-image: cannot tell which kernel linux-image-amd64 points to")
    return m.group(1)


def packages() -> dict[str, str]:
    abi = kernel_abi()
    series = ".".join(abi.split(".")[:2])
    names = [f"linux-image-{abi}", f"linux-headers-{abi}", f"linux-headers-{abi.rsplit('-', 1)[0]}-common",
             f"linux-kbuild-{series}", f"linux-source-{series}", "v4l2loopback-dkms"]
    pkgs = {n: candidate(n) for n in names}
    # Headers and source must be the exact build of the kernel: the same Debian source version.
    versions = {pkgs[n] for n in names[:5]}
    if len(versions) != 1:
        raise SystemExit(f"vm-image: kernel, headers and source versions differ: {sorted(versions)}")
    return pkgs


def download(pkgs: dict[str, str], debs: Path) -> dict[str, Path]:
    debs.mkdir(parents=True, exist_ok=True)
    out = {}
    for name, ver in pkgs.items():
        found = [p for p in debs.glob(f"{name}_*.deb") if p.name.split("_")[1].replace("%3a", ":") == ver]
        if not found:
            log(f"downloading {name} {ver}")
            # As root, apt hands the download to its _apt user, who cannot write into a private cache.
            sandbox = ["-o", "APT::Sandbox::User=root"] if os.geteuid() == 0 else []
            run(["apt-get", "download", "-q", *sandbox, f"{name}={ver}"], cwd=debs, stdout=subprocess.DEVNULL)
            found = [p for p in debs.glob(f"{name}_*.deb") if p.name.split("_")[1].replace("%3a", ":") == ver]
        if len(found) != 1:
            raise SystemExit(f"vm-image: apt-get download of {name}={ver} left no single .deb in {debs}")
        out[name] = found[0]
    return out


def recipe_key(pkgs: dict[str, str], *recipe: str) -> str:
    """A cache key: the package versions and the files of the recipe (in this folder)."""
    h = hashlib.sha256()
    for name in sorted(pkgs):
        h.update(f"{name}={pkgs[name]}\n".encode())
    for f in recipe:
        h.update((HERE / f).read_bytes())
    return h.hexdigest()[:16]


def extract_vmlinux(bzimage: Path, out: Path) -> None:
    """The ELF kernel inside bzImage: QEMU boots it directly (PVH entry), skipping the decompressor, which under
    software emulation costs seconds."""
    data = bzimage.read_bytes()
    for magic, open_stream in ((b"\xfd7zXZ\x00", lambda b: lzma.LZMADecompressor().decompress(b)),
                               (b"\x1f\x8b\x08", lambda b: gzip.decompress(b))):
        pos = data.find(magic)
        while pos >= 0:
            try:
                elf = open_stream(data[pos:])
            except (lzma.LZMAError, OSError, EOFError):
                elf = b""
            if elf[:4] == b"\x7fELF":
                out.write_bytes(elf)
                return
            pos = data.find(magic, pos + 1)
    raise SystemExit(f"vm-image: no ELF kernel found inside {bzimage}")


def build_modules(work: Path, root: Path, abi: str, series: str, log_path: Path) -> list[Path]:
    """Compile raw_gadget, vimc, gpio-sim and v4l2loopback against the extracted headers."""
    kdir = root / "usr/src" / f"linux-headers-{abi}"
    # The headers' Makefile includes the -common one by its installed, absolute path.
    mk = kdir / "Makefile"
    mk.write_text(mk.read_text().replace("include /usr/src/", f"include {root}/usr/src/"))
    tarball = root / "usr/src" / f"linux-source-{series}.tar.xz"
    src = work / "src"
    members = [f"linux-source-{series}/{p}" for files in KERNEL_SOURCES.values() for p in files]
    log("extracting the module sources from linux-source")
    run(["tar", "-xJf", str(tarball), "-C", str(work), *members])
    (work / f"linux-source-{series}").rename(src)
    jobs = os.environ.get("FILTERCAM_VM_JOBS", "2")
    env = dict(os.environ, KBUILD_BUILD_TIMESTAMP="", LC_ALL="C")

    mods = work / "mods"
    # raw_gadget: one file.
    (mods / "raw_gadget").mkdir(parents=True)
    shutil.copy(src / "drivers/usb/gadget/legacy/raw_gadget.c", mods / "raw_gadget")
    (mods / "raw_gadget/Kbuild").write_text("obj-m := raw_gadget.o\n")
    # vimc: its folder, built as the kernel's own Makefile says.
    shutil.copytree(src / "drivers/media/test-drivers/vimc", mods / "vimc")
    (mods / "vimc/Kbuild").write_text((mods / "vimc/Makefile").read_text().replace("$(CONFIG_VIDEO_VIMC)", "m"))
    # gpio-sim: irq_sim is not built into Debian's kernel; compile it into the module. irq_sim.c calls
    # handle_simple_irq(irq_to_desc(irq)), and irq_to_desc() is not exported to modules; generic_handle_irq(irq)
    # runs the same flow handler (irq_sim's domain installs handle_simple_irq).
    (mods / "gpio-sim").mkdir()
    shutil.copy(src / "drivers/gpio/gpio-sim.c", mods / "gpio-sim")
    shutil.copy(src / "drivers/gpio/gpiolib.h", mods / "gpio-sim")
    irq_sim = (src / "kernel/irq/irq_sim.c").read_text()
    irq_sim = irq_sim.replace("handle_simple_irq(irq_to_desc(irqnum));", "generic_handle_irq(irqnum);")
    if "irq_to_desc" in irq_sim:
        raise SystemExit("vm-image: irq_sim.c changed: irq_to_desc() still used after the substitution")
    (mods / "gpio-sim/irq_sim.c").write_text(irq_sim)
    (mods / "gpio-sim/Kbuild").write_text("obj-m := gpio-sim.o\ngpio-sim-y := gpio-sim-main.o irq_sim.o\n")
    (mods / "gpio-sim/gpio-sim.c").rename(mods / "gpio-sim/gpio-sim-main.c")
    # v4l2loopback: the DKMS source.
    dkms = next((root / "usr/src").glob("v4l2loopback-*"))
    shutil.copytree(dkms, mods / "v4l2loopback")
    (mods / "v4l2loopback/Kbuild").write_text("obj-m := v4l2loopback.o\n")

    built = []
    with open(log_path, "a") as lf:
        for m in ("raw_gadget", "vimc", "gpio-sim", "v4l2loopback"):
            log(f"building {m}.ko")
            r = subprocess.run(["nice", "make", "-j", jobs, "-C", str(kdir), f"M={mods / m}", "modules"],
                               stdout=lf, stderr=subprocess.STDOUT, env=env)
            if r.returncode != 0:
                raise SystemExit(f"vm-image: building {m} failed; see {log_path}")
            built += sorted((mods / m).glob("*.ko"))
    return built


def resolve(moddir: Path, names: list[str]) -> list[str]:
    """Module files (relative to moddir) for `names` and their dependencies, dependencies first."""
    deps: dict[str, list[str]] = {}
    for line in (moddir / "modules.dep").read_text().splitlines():
        mod, _, rest = line.partition(":")
        deps[mod] = rest.split()
    by_name = {Path(p).name.split(".ko")[0].replace("-", "_"): p for p in deps}
    builtin = {Path(p).name.split(".ko")[0].replace("-", "_")
               for p in (moddir / "modules.builtin").read_text().split()}
    order: list[str] = []

    def visit(path: str) -> None:
        if path in order:
            return
        for d in deps[path]:
            visit(d)
        order.append(path)

    for n in names:
        key = n.replace("-", "_")
        if key in builtin:
            continue
        if key not in by_name:
            raise SystemExit(f"vm-image: module {n} is neither built in nor in modules.dep")
        visit(by_name[key])
    return order


def write_cpio(tree: Path, out: Path) -> None:
    files = subprocess.run(["find", "."], cwd=tree, capture_output=True, check=True).stdout
    with open(out, "wb") as f:
        run(["cpio", "--quiet", "-o", "-H", "newc", "--owner", "0:0"], cwd=tree, input=files, stdout=f)


def build_kernel(pkgs: dict[str, str], dest: Path) -> None:
    """dest/: vmlinux, and lib/modules/ABI with the modules the VM uses (Debian's and the out-of-tree ones)."""
    cache = cache_root()
    debs = download(pkgs, cache / "debs")
    abi = next(n for n in pkgs if n.startswith("linux-image-"))[len("linux-image-"):]
    series = ".".join(abi.split(".")[:2])
    tmp = Path(tempfile.mkdtemp(prefix="build-", dir=cache))
    try:
        root = tmp / "root"
        for deb in debs.values():
            log(f"unpacking {deb.name}")
            run(["dpkg-deb", "-x", str(deb), str(root)])
        build_log = cache / "modules-build.log"  # kept when a build fails
        build_log.unlink(missing_ok=True)
        built = build_modules(tmp, root, abi, series, build_log)
        moddir = root / "lib/modules" / abi
        (moddir / "extra").mkdir(exist_ok=True)
        for ko in built:
            shutil.copy(ko, moddir / "extra")
        run(["depmod", "-b", str(root), abi])

        staging = dest.with_name(dest.name + ".tmp")
        shutil.rmtree(staging, ignore_errors=True)
        kept = staging / "lib/modules" / abi
        wanted = resolve(moddir, BOOT_MODULES + PEER_MODULES)
        for rel in wanted:
            (kept / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy(moddir / rel, kept / rel)
        for f in ("modules.builtin", "modules.builtin.modinfo", "modules.order"):
            shutil.copy(moddir / f, kept / f)
        run(["depmod", "-b", str(staging), abi])  # modules.dep of what is kept, so modprobe works in the guest
        extract_vmlinux(root / "boot" / f"vmlinuz-{abi}", staging / "vmlinux")
        shutil.copy(build_log, staging / "modules-build.log")
        (staging / "manifest.json").write_text(json.dumps(
            {"kernel": abi, "packages": pkgs, "modules": wanted}, indent=1) + "\n")
        os.rename(staging, dest)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def build_initramfs(kernel: Path, abi: str, busybox: dict[str, str], dest: Path) -> None:
    """dest/initramfs.cpio: busybox, init.sh as /init, the kept modules; dest/vmlinux links to the kernel's."""
    debs = download(busybox, cache_root() / "debs")
    tmp = Path(tempfile.mkdtemp(prefix="initramfs-", dir=cache_root()))
    try:
        run(["dpkg-deb", "-x", str(debs["busybox-static"]), str(tmp / "bb")])
        init = tmp / "initramfs"
        for d in ("bin", "dev", "proc", "sys", "lower", "upper", "newroot"):
            (init / d).mkdir(parents=True)
        shutil.copy(tmp / "bb/bin/busybox", init / "bin/busybox")
        shutil.copy(HERE / "init.sh", init / "init")
        os.chmod(init / "init", 0o755)
        shutil.copytree(kernel / "lib", init / "lib")
        moddir = kernel / "lib/modules" / abi
        # The boot modules in load order, for busybox insmod before the 9p root exists.
        (init / "boot-modules").write_text("".join(f"/lib/modules/{abi}/{rel}\n"
                                                   for rel in resolve(moddir, BOOT_MODULES)))
        staging = dest.with_name(dest.name + ".tmp")
        shutil.rmtree(staging, ignore_errors=True)
        staging.mkdir(parents=True)
        write_cpio(init, staging / "initramfs.cpio")
        os.symlink(kernel / "vmlinux", staging / "vmlinux")
        shutil.copy(kernel / "manifest.json", staging / "manifest.json")
        os.rename(staging, dest)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def ensure_image() -> Path:
    """The image folder (vmlinux, initramfs.cpio, manifest.json), built if the cache has none for the current
    package versions and recipe."""
    pkgs = packages()
    kernel = cache_root() / "kernel" / recipe_key(pkgs, "image.py")
    if not (kernel / "manifest.json").exists():
        kernel.parent.mkdir(parents=True, exist_ok=True)
        build_kernel(pkgs, kernel)
    abi = json.loads((kernel / "manifest.json").read_text())["kernel"]
    busybox = {"busybox-static": candidate("busybox-static")}
    dest = cache_root() / "images" / recipe_key({**pkgs, **busybox}, "image.py", "init.sh")
    if not (dest / "manifest.json").exists():
        dest.parent.mkdir(parents=True, exist_ok=True)
        build_initramfs(kernel, abi, busybox, dest)
    return dest


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.parse_args()
    print(ensure_image())
    return 0


if __name__ == "__main__":
    sys.exit(main())
