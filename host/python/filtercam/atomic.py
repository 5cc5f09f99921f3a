# SPDX-License-Identifier: MIT
"""Atomic file output for the host package: the one implementation is fcfiles.atomic (the layer below, which the
firmware build's tools share); this module is its name inside filtercam."""
from __future__ import annotations

from fcfiles.atomic import SET_MARKER as SET_MARKER
from fcfiles.atomic import OutputSet as OutputSet
from fcfiles.atomic import atomic_write_bytes as atomic_write_bytes
from fcfiles.atomic import atomic_write_files as atomic_write_files
from fcfiles.atomic import atomic_write_text as atomic_write_text
