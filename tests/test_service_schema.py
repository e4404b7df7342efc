"""Schemathesis against the service's OpenAPI schema, with the stub runner:
generated valid and invalid requests must get documented, schema-conforming
answers and never a server error."""

from __future__ import annotations

import pytest

schemathesis = pytest.importorskip("schemathesis")
from hypothesis import HealthCheck, settings  # noqa: E402
from schemathesis.specs.openapi.checks import positive_data_acceptance  # noqa: E402

from service import Settings, create_app  # noqa: E402


def _fake_curves(params, rates, cases):
    from stz_core.steady import SteadyState

    return [SteadyState(case, float(r), 0.2, 0.1) for case in cases for r in rates]


def _fake_figure(path, rows, title=""):
    path.write_bytes(b"\x89PNG fake")


@pytest.fixture(scope="module")
def app(tmp_path_factory):
    # the steady-state maths and figures are stubbed like the runner: this test is about the HTTP layer
    patch = pytest.MonkeyPatch()
    patch.setattr("service.services.steady.steady_curves", _fake_curves)
    patch.setattr("stz_core.plotting.steady_figure", _fake_figure)
    # schemathesis runs the app's lifespan (store, pool, dispatcher) itself, once, for the test
    yield create_app(
        Settings(data_dir=tmp_path_factory.mktemp("schema"), workers=1, runner="stub", max_queue=10_000)
    )
    patch.undo()


@pytest.fixture(scope="module")
def api_schema(app):
    return schemathesis.openapi.from_asgi("/openapi.json", app)


schema = schemathesis.pytest.from_fixture("api_schema")


def _check(case):
    excluded = []
    if case.method == "POST":
        # Cross-parameter rules (mu0 = A - B chi_hat > 0, output count, a reachable strain) are checked
        # after the schema and answered 422 naming the fields: schema-valid bodies may be refused.
        excluded.append(positive_data_acceptance)
    case.call_and_validate(excluded_checks=excluded)


@schema.parametrize()
@settings(max_examples=25, deadline=None, database=None, suppress_health_check=list(HealthCheck))
def test_api_conforms_to_its_schema(case):
    _check(case)
