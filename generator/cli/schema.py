"""`flexarm schema`: print the JSON Schema of the spec language."""
from __future__ import annotations

import sys

from .common import EXIT_OK, add_verbose, progress


def register(subparsers):
    schema = subparsers.add_parser("schema", help="print the JSON Schema of the spec language")
    add_verbose(schema)
    schema.set_defaults(run=run)
    return schema


def run(args) -> int:
    from ..spec import json_schema_text

    stages = progress(args)
    sys.stdout.write(json_schema_text())
    stages.stage("schema written")
    return EXIT_OK
