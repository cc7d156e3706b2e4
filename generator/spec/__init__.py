"""Stage 1: the spec language. Knows YAML and dataclasses, nothing of sympy or code."""
from .loader import identifier_problem, load_spec, load_spec_text
from .schema import json_schema, json_schema_text
from .types import (SHAPES, Bending, EndEffector, Flexible, FlexibleBody, Inertia, Joint, Payload,
                    RigidBody, Spec, Torsion)

__all__ = ["load_spec", "load_spec_text", "identifier_problem", "json_schema", "json_schema_text",
           "SHAPES", "Spec", "Joint", "RigidBody", "FlexibleBody", "Flexible", "Bending", "Torsion",
           "Inertia", "Payload", "EndEffector"]
