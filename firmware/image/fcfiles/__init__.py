# SPDX-License-Identifier: MIT
"""filtercam's file formats and file output, standard library only: the layer below both the firmware build's
tools (firmware/tools/*.py) and the host package (filtercam), which both import it.

  errors        the root of filtercam's exception hierarchy (FiltercamError, InputError) and the file-format errors
  image_header  the firmware image header: layout and CRC rule (the C side is firmware/ports/stm32f411/image_header.h)
  dfuse_file    the DfuSe (.dfu) file format, reader and writer
  atomic        atomic file output (temporary file, fsync, rename)
"""
