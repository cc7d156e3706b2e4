"""Variants of an arm's spec that the tuning, the simulation and the verification all build: the
same arm with its payload scaled (the payload range a certificate covers, a plant heavier than
its controller's model)."""
from __future__ import annotations

import dataclasses


def plant_variant(spec, payload_scale=1.0, name=None):
    """The same arm with its payload scaled, by default under its own name (NAME_plant) so that
    its emitted model links beside the controller's."""
    return dataclasses.replace(spec, name=name or f"{spec.name}_plant",
                               payload=spec.payload.scaled(payload_scale))
