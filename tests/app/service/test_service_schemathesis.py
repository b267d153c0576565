"""Property tests of the live service against its own OpenAPI document (schemathesis, bounded).

Every operation gets a bounded number of generated requests, with a valid API
key, sent to a real server; every answer must be documented (status, content
type, headers) and match its schema, and none may be a 5xx. (schemathesis'
own pytest plugin does not run on pytest 9, so each operation's hypothesis
strategy is driven here.)
"""

from __future__ import annotations

import pytest
import schemathesis
from conftest import KEYS
from hypothesis import HealthCheck, given, settings
from schemathesis.checks import (
    content_type_conformance,
    not_a_server_error,
    response_headers_conformance,
    response_schema_conformance,
    status_code_conformance,
)

from delineate.app.openapi import openapi_document

CHECKS = [
    not_a_server_error,
    status_code_conformance,
    content_type_conformance,
    response_headers_conformance,
    response_schema_conformance,
]
SCHEMA = schemathesis.openapi.from_dict(openapi_document())
OPERATIONS = {op.label: op for op in (r.ok() for r in SCHEMA.get_all_operations())}


@pytest.mark.parametrize("label", sorted(OPERATIONS))
def test_every_answer_is_documented_and_never_a_5xx(server, label):
    operation = OPERATIONS[label]

    @given(case=operation.as_strategy())
    @settings(
        max_examples=15,
        deadline=None,
        suppress_health_check=list(HealthCheck),
        derandomize=True,
        database=None,
    )
    def run(case):
        case.call_and_validate(base_url=server.base, headers={"X-API-Key": KEYS[0]}, checks=CHECKS)

    run()
