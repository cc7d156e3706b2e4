"""Stage 1: the spec language. Knows YAML and dataclasses, nothing of sympy or code."""
from .loader import identifier_problem, load_spec, load_spec_text
from .schema import json_schema, json_schema_text
from .types import (SHAPES, EndEffector, Flexible, FlexibleBody, Joint, Payload, RigidBody,
                    Spec)

__all__ = ["load_spec", "load_spec_text", "identifier_problem", "json_schema", "json_schema_text",
           "SHAPES", "Spec", "Joint", "RigidBody", "FlexibleBody", "Flexible", "Payload",
           "EndEffector"]
