# SPDX-License-Identifier: MIT
"""Host tests of the firmware image tools: DfuSe writer/parser, image header CRC rule and stamping, size budget.

The end-to-end cases link a small image with arm-none-eabi-gcc and the port's real linker script and header
source; they are skipped when the cross compiler is absent.
"""
from __future__ import annotations

import os
import shutil
import struct
import subprocess
import tempfile
import unittest

import fcdfuse
import fcelf
import fcimage
import fcsize

PORT = os.environ.get("FC_PORT_DIR", os.path.join(os.path.dirname(__file__), "../../firmware/ports/stm32f411"))
ROOT = os.path.abspath(os.path.join(PORT, "../../.."))
GCC = shutil.which("arm-none-eabi-gcc")
OBJCOPY = shutil.which("arm-none-eabi-objcopy")


def crc32_bitwise(data: bytes, crc: int = 0xFFFFFFFF) -> int:
    """Reflected CRC-32 (poly 0xEDB88320), register form without the final inversion: independent of zlib."""
    for b in data:
        crc ^= b
        for _ in range(8):
            crc = (crc >> 1) ^ (0xEDB88320 if crc & 1 else 0)
    return crc


class DfuseTest(unittest.TestCase):
    def sample(self) -> fcdfuse.DfuseFile:
        return fcdfuse.DfuseFile([
            fcdfuse.Target(0, "Internal Flash", [(0x08000000, bytes(range(256)) * 3), (0x0800C000, b"\x01\x02\x03")]),
            fcdfuse.Target(1, "Option Bytes", [(0x1FFFC000, b"\xaa\x55\xaa\x55")]),
        ], vid=0x0483, pid=0xDF11, bcd_device=0x2200)

    def test_crc_definition(self):
        self.assertEqual(crc32_bitwise(b"123456789") ^ 0xFFFFFFFF, 0xCBF43926)  # the CRC-32 check value
        self.assertEqual(fcdfuse.dfu_crc(b"123456789"), crc32_bitwise(b"123456789"))

    def test_layout_and_round_trip(self):
        f = self.sample()
        data = fcdfuse.build(f)
        elems0 = 8 + 768 + 8 + 3
        self.assertEqual(len(data), 11 + 274 + elems0 + 274 + 8 + 4 + 16)
        sig, ver, size, ntargets = struct.unpack_from("<5sBIB", data, 0)
        self.assertEqual((sig, ver, size, ntargets), (b"DfuSe", 1, len(data) - 16, 2))
        tsig, alt, named, _name, tsize, nel = struct.unpack_from("<6sBI255sII", data, 11)
        self.assertEqual((tsig, alt, named, tsize, nel), (b"Target", 0, 1, elems0, 2))
        self.assertEqual(struct.unpack_from("<II", data, 11 + 274), (0x08000000, 768))
        dev, pid, vid, bcd, ufd, blen, crc = struct.unpack_from("<HHHH3sBI", data, len(data) - 16)
        self.assertEqual((dev, pid, vid, bcd, ufd, blen), (0x2200, 0xDF11, 0x0483, 0x011A, b"UFD", 16))
        self.assertEqual(crc, crc32_bitwise(data[:-4]))
        back = fcdfuse.parse(data)
        self.assertEqual(back, f)

    def test_corruption_is_detected(self):
        data = bytearray(fcdfuse.build(self.sample()))
        for pos in (0, 7, 11, 300, len(data) // 2, len(data) - 5):
            bad = bytearray(data)
            bad[pos] ^= 0x40
            with self.assertRaises(fcdfuse.DfuseError, msg=f"flip at {pos}"):
                fcdfuse.parse(bytes(bad))
        for cut in (1, 16, 100):
            with self.assertRaises(fcdfuse.DfuseError):
                fcdfuse.parse(bytes(data[:-cut]))

    def test_inconsistent_sizes_with_valid_crc(self):
        data = bytearray(fcdfuse.build(self.sample()))

        def refix(b: bytearray) -> bytes:
            b[-4:] = struct.pack("<I", fcdfuse.dfu_crc(bytes(b[:-4])))
            return bytes(b)

        bad = bytearray(data)
        struct.pack_into("<I", bad, 6, len(data))  # DFUImageSize including the suffix
        with self.assertRaisesRegex(fcdfuse.DfuseError, "DFUImageSize"):
            fcdfuse.parse(refix(bad))
        bad = bytearray(data)
        struct.pack_into("<I", bad, 11 + 274 + 4, 100000)  # element larger than its target
        with self.assertRaisesRegex(fcdfuse.DfuseError, "element"):
            fcdfuse.parse(refix(bad))
        bad = bytearray(data)
        bad[10] = 3  # one target more than present
        with self.assertRaises(fcdfuse.DfuseError):
            fcdfuse.parse(refix(bad))

    @unittest.skipUnless(shutil.which("dfu-suffix"), "dfu-suffix (dfu-util) not installed")
    def test_dfu_util_accepts_the_suffix(self):
        data = fcdfuse.build(self.sample())
        with tempfile.TemporaryDirectory() as d:
            p = os.path.join(d, "x.dfu")
            with open(p, "wb") as fh:
                fh.write(data)
            out = subprocess.run(["dfu-suffix", "-c", p], capture_output=True, text=True, check=True).stdout
        self.assertIn("contains a DFU suffix", out)
        self.assertIn(f"CRC:\t\t0x{struct.unpack_from('<I', data, len(data) - 4)[0]:08X}", out)


def make_image(size: int, hole: tuple, seed: int = 1) -> bytearray:
    """A flat image with a valid header at 0x200, pseudo-random body, the hole filled with 0xFF."""
    img = bytearray((i * 131 + seed) & 0xFF for i in range(size))
    img[hole[0]:hole[0] + hole[1]] = b"\xff" * hole[1]
    h = fcimage.Header(fcimage.MAGIC, 1, fcimage.HDR_SIZE, 1, 0, 0x000102, 0x08000000, size, hole[0], hole[1], 0)
    img[0x200:0x200 + fcimage.HDR_SIZE] = h.pack()
    body = bytes(img[:0x200 + fcimage.CRC_FIELD]) + b"\0\0\0\0" + bytes(img[0x200 + fcimage.HDR_SIZE:hole[0]]) + \
        bytes(img[hole[0] + hole[1]:])
    h.crc32 = crc32_bitwise(body) ^ 0xFFFFFFFF
    img[0x200:0x200 + fcimage.HDR_SIZE] = h.pack()
    return img


class HeaderTest(unittest.TestCase):
    def test_crc_rule(self):
        img = make_image(0xD000, (0x4000, 0x8000))
        h = fcimage.verify(bytes(img))
        self.assertEqual((h.image_size, h.version_str), (0xD000, "0.1.2"))
        # The configuration hole is not part of the image: what the device stored there does not matter ...
        img2 = bytearray(img)
        img2[0x4000:0xC000] = bytes(range(256)) * 128
        fcimage.verify(bytes(img2))
        # ... every other byte does, the header fields included.
        for pos in (0, 0x1FF, 0x204, 0x214, 0x3FFF, 0xC000, 0xCFFF):
            bad = bytearray(img)
            bad[pos] ^= 1
            with self.assertRaises(fcimage.ImageError, msg=f"flip at 0x{pos:x}"):
                fcimage.verify(bytes(bad))
        with self.assertRaises(fcimage.ImageError):
            fcimage.verify(bytes(img[:-1]))

    def test_bad_headers(self):
        with self.assertRaisesRegex(fcimage.ImageError, "magic"):
            fcimage.parse_header(bytes(0x400))
        with self.assertRaisesRegex(fcimage.ImageError, "too short"):
            fcimage.parse_header(b"\0" * 0x210)
        img = make_image(0x1000, (0x800, 0x1000))  # hole runs past the image end
        with self.assertRaisesRegex(fcimage.ImageError, "hole"):
            fcimage.parse_header(bytes(img))


SOURCE = r"""
#include <stdint.h>
void reset_handler(void);
void reset_handler(void) { for (;;) { } }
__attribute__((section(".isr_vector"), used)) const uintptr_t vectors[2] = {0x20001000u, (uintptr_t)reset_handler};
/* 20 KiB of constants: more than sector 0 can take after the vectors, so the image spills past the hole. */
__attribute__((used)) const uint8_t big[20480] = {1, 2, 3};
volatile uint32_t counter = 0x11223344u;
#ifdef INTRUDE
__attribute__((section(".intrude"), used)) const uint32_t intruder = 5u;
#endif
"""


@unittest.skipUnless(GCC and OBJCOPY, "arm-none-eabi toolchain not installed")
class LinkedImageTest(unittest.TestCase):
    def link(self, d: str, extra: list, script: str = os.path.join(PORT, "stm32f411ce.ld")) -> str:
        src = os.path.join(d, "t.c")
        with open(src, "w") as fh:
            fh.write(SOURCE)
        elf = os.path.join(d, "t.elf")
        cmd = [GCC, "-mcpu=cortex-m4", "-mthumb", "-Os", "-nostdlib", "-nostartfiles",
               "-DFC_FW_VERSION_MAJOR=3", "-DFC_FW_VERSION_MINOR=4", "-DFC_FW_VERSION_PATCH=5",
               "-I" + PORT, "-I" + os.path.join(ROOT, "protocol/include"),
               src, os.path.join(PORT, "image_header.c"),
               "-T" + script, "-Wl,--enable-non-contiguous-regions",
               "-o", elf] + extra
        subprocess.run(cmd, check=True, capture_output=True)
        return elf

    def test_stamp_bin_and_dfu(self):
        with tempfile.TemporaryDirectory() as d:
            elf = self.link(d, [])
            self.assertEqual(fcimage.main(["stamp", elf]), 0)
            bin_path = os.path.join(d, "t.bin")
            subprocess.run([OBJCOPY, "-O", "binary", "--gap-fill", "0xFF", elf, bin_path], check=True)
            with open(bin_path, "rb") as fh:
                flat = fh.read()
            h = fcimage.verify(flat)
            self.assertEqual((h.version_str, h.board_id, h.load_addr), ("3.4.5", 1, 0x08000000))
            self.assertEqual((h.hole_offset, h.hole_size), (0x4000, 0x8000))
            self.assertEqual(h.image_size, len(flat))
            self.assertGreater(h.image_size, 0xC000)  # spilled past the hole
            self.assertEqual(flat[0x4000:0xC000], b"\xff" * 0x8000)
            # The stamped .elf reads back the same (debuggers flash the .elf).
            self.assertEqual(fcimage.verify(fcimage.load_image(elf)), h)
            # Stamping twice changes nothing.
            self.assertEqual(fcimage.main(["stamp", elf]), 0)
            self.assertEqual(fcimage.verify(fcimage.load_image(elf)).crc32, h.crc32)

            dfu = os.path.join(d, "t.dfu")
            self.assertEqual(fcdfuse.main(["make", elf, dfu]), 0)
            with open(dfu, "rb") as fh:
                f = fcdfuse.parse(fh.read())
            els = f.targets[0].elements
            self.assertEqual([a for a, _ in els][0], 0x08000000)
            for a, data in els:  # nothing the ROM bootloader would write into the configuration sectors
                self.assertTrue(a + len(data) <= 0x08004000 or a >= 0x0800C000, hex(a))
            self.assertEqual(fcdfuse.flat_image(f), flat)
            self.assertEqual(fcimage.verify(fcimage.load_image(dfu)), h)

    def test_section_in_the_hole_is_refused(self):
        with tempfile.TemporaryDirectory() as d:
            elf = self.link(d, ["-DINTRUDE", "-Wl,--section-start=.intrude=0x08006000"])
            with open(elf, "rb") as fh:
                e = fcelf.Elf32(fh.read())
            with self.assertRaisesRegex(fcimage.ImageError, "overlap the configuration hole"):
                fcimage.stamp_elf(e, 0x08000000)
            self.assertEqual(fcimage.main(["stamp", elf]), 1)

    def test_header_and_linker_script_must_agree(self):
        with tempfile.TemporaryDirectory() as d:
            with open(os.path.join(PORT, "stm32f411ce.ld")) as fh:
                text = fh.read()
            moved = text.replace("__fc_cfg_end = ORIGIN(FLASH_CFG) + LENGTH(FLASH_CFG);",
                                 "__fc_cfg_end = ORIGIN(FLASH_CFG) + LENGTH(FLASH_CFG) + 0x4000;")
            self.assertNotEqual(moved, text)
            script = os.path.join(d, "moved.ld")
            with open(script, "w") as fh:
                fh.write(moved)
            elf = self.link(d, [], script)
            with open(elf, "rb") as fh:
                e = fcelf.Elf32(fh.read())
            with self.assertRaisesRegex(fcimage.ImageError, "configuration region"):
                fcimage.stamp_elf(e, 0x08000000)

    def test_size_budget(self):
        with tempfile.TemporaryDirectory() as d:
            elf = self.link(d, [])
            with open(elf, "rb") as fh:
                flash, ram, per = fcsize.usage(fcelf.Elf32(fh.read()))
            self.assertGreaterEqual(flash, 20480)
            self.assertEqual(per[".data"], (4, 4))
            self.assertEqual(per[".stack"], (0, 4096))
            self.assertEqual(ram, sum(r for _, r in per.values()))
            self.assertEqual(fcsize.main([elf, "--flash-max", str(flash), "--ram-max", str(ram)]), 0)
            self.assertEqual(fcsize.main([elf, "--flash-max", str(flash - 1), "--ram-max", "65536"]), 1)
            self.assertEqual(fcsize.main([elf, "--flash-max", "65536", "--ram-max", str(ram - 1)]), 1)


class ElfErrorsTest(unittest.TestCase):
    def test_not_elf(self):
        for blob in (b"", b"\x7fELF", b"\x7fELF\x02\x01" + bytes(60), b"hello world" * 10):
            with self.assertRaises(fcelf.ElfError):
                fcelf.Elf32(blob)

    def test_truncated_tables(self):
        hdr = bytearray(52)
        hdr[:6] = b"\x7fELF\x01\x01"
        struct.pack_into("<IIIHHHHHH", hdr, 28, 0, 1000, 0, 52, 32, 0, 40, 3, 0)  # sections at 1000: beyond EOF
        with self.assertRaises(fcelf.ElfError):
            fcelf.Elf32(bytes(hdr))


if __name__ == "__main__":
    unittest.main()
