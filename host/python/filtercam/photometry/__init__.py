# SPDX-License-Identifier: MIT
"""filtercam.photometry: what a lighting engineer or a renderer needs out of a measured light field.

Far field I(C, γ) with flux, beam/field angles and the photometric distance (:mod:`.farfield`), written as IES
LM-63-2019 (:mod:`.lm63`) and EULUMDAT (:mod:`.eulumdat`); TM-25 ray files (:mod:`.tm25`); near-field
illuminance on a plane and the luminance image of a pinhole camera (:mod:`.nearfield`), written as OpenEXR and
false-colour PNG (:mod:`.images`);
the usual plots (:mod:`.plots`). All work on a :class:`.lightfield.SampledLightField`.
Derivations: docs/photometry.md. Submodules are imported explicitly.
"""
