"""Schemathesis against the service's OpenAPI schema, with the stub runner:
generated valid and invalid requests must get documented, schema-conforming
answers and never a server error.

The cases come from schemathesis's strategies and are run by Hypothesis
directly (not through schemathesis's pytest plugin, whose hooks depend on
pytest internals)."""

from __future__ import annotations

import tempfile
from pathlib import Path

import pytest
import schemathesis
from hypothesis import HealthCheck, given, settings
from schemathesis import GenerationMode
from schemathesis.specs.openapi.checks import positive_data_acceptance
from stz_service import Settings, create_app

#: The operations of the schema, read once at collection (building an app starts nothing), with
#: whether they take any input that a negative case could get wrong.
_PATHS = create_app(Settings(data_dir=tempfile.gettempdir())).openapi()["paths"]
OPERATIONS = [(method.upper(), path) for path, item in _PATHS.items() for method in item]
TAKES_INPUT = {
    (method.upper(), path)
    for path, item in _PATHS.items()
    for method, op in item.items()
    if op.get("parameters") or op.get("requestBody")
}
EXAMPLES = 25
#: Every operation with valid inputs, and those that take input with invalid ones too.
CASES = [(m, p, GenerationMode.POSITIVE) for m, p in OPERATIONS] + [
    (m, p, GenerationMode.NEGATIVE) for m, p in OPERATIONS if (m, p) in TAKES_INPUT
]


def _fake_curves(params, rates, cases):
    from stz_core.steady import SteadyState

    return [SteadyState(case, float(r), 0.2, 0.1) for case in cases for r in rates]


def _fake_figure(path, rows, title=""):
    for p in [path] if isinstance(path, Path) else path:  # one file or one per format
        p.write_bytes(b"\x89PNG fake")


@pytest.fixture(scope="module")
def api_schema(tmp_path_factory):
    # the steady-state maths and figures are stubbed like the runner: this test is about the HTTP layer
    patch = pytest.MonkeyPatch()
    patch.setattr("stz_service.services.steady.steady_curves", _fake_curves)
    patch.setattr("stz_core.plotting.steady_figure", _fake_figure)
    app = create_app(
        Settings(data_dir=tmp_path_factory.mktemp("schema"), workers=1, runner="stub", max_queue=10_000)
    )
    # schemathesis runs the app's lifespan (store, pool, dispatcher) itself on the first call
    yield schemathesis.openapi.from_asgi("/openapi.json", app)
    try:
        from schemathesis.python import asgi

        asgi.shutdown_lifespans()
    finally:
        patch.undo()


def _check(case) -> None:
    excluded = []
    if case.method == "POST":
        # Cross-parameter rules (mu0 = A - B chi_hat > 0, output count, a reachable strain) are checked
        # after the schema and answered 422 naming the fields: schema-valid bodies may be refused.
        excluded.append(positive_data_acceptance)
    case.call_and_validate(excluded_checks=excluded)


@pytest.mark.parametrize(
    ("method", "path", "mode"), CASES, ids=[f"{m} {p} {g.value}" for m, p, g in CASES]
)
def test_api_conforms_to_its_schema(api_schema, method, path, mode):
    operation = api_schema[path][method]

    @given(case=operation.as_strategy(generation_mode=mode))
    @settings(max_examples=EXAMPLES, deadline=None, database=None, suppress_health_check=list(HealthCheck))
    def run(case):
        _check(case)

    run()
