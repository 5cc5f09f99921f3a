# SPDX-License-Identifier: MIT
"""Scans (docs/scans.md): the scan plan, the sequencer that runs it into a crash-safe OpenEXR data set with a
journal, resume, the data set's manifest and checks, and the light field reconstructed from a data set."""
