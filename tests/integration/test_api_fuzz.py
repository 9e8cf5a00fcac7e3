"""schemathesis against the API's own OpenAPI schema, authenticated as an operator: a bounded
number of generated requests per operation (``FUZZ_EXAMPLES``), over a real station runtime on a
real bus.  No request may get a 5xx, and every refusal is fleetd's JSON error."""
import pytest
import schemathesis
from hypothesis import HealthCheck, given, settings

from fleetd.api.app import create_app
from fleetd.config import StationConfig
from fleetd.runtime.station_runtime import StationRuntime
from fleetd.security.api_users import UserStore

FUZZ_EXAMPLES = 25


@pytest.fixture(scope="module")
def station(tmp_path_factory):
    from tests.conftest import BusMesh

    mesh = BusMesh()
    data = tmp_path_factory.mktemp("fuzz")
    # the ASGI test client names itself "testserver"
    cfg = StationConfig.model_validate({"bus": mesh.config().model_dump(), "data_dir": str(data),
                                        "api": {"allowed_hosts": ["testserver"]}})
    rt = StationRuntime(cfg)
    rt.start()
    token = UserStore(data).add("fuzz", "operator")
    yield create_app(rt), token
    rt.close()
    mesh.close()


def test_no_generated_request_gets_a_server_error(station):
    app, token = station
    schema = schemathesis.openapi.from_asgi("/openapi.json", app)
    headers = {"Authorization": f"Bearer {token}", "Content-Type": "application/json"}
    tried, codes = [], {}
    for result in schema.get_all_operations():
        operation = result.ok()

        @settings(max_examples=FUZZ_EXAMPLES, deadline=None, database=None,
                  suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
        @given(case=operation.as_strategy())
        def run(case):
            response = case.call(headers=headers)
            where = f"{case.method} {case.formatted_path}"
            assert response.status_code < 500, f"{where}: {response.status_code} {response.text[:300]}"
            ctype = response.headers.get("content-type") or [""]
            if response.status_code >= 400 and ctype[0].startswith("application/json"):
                assert "error" in response.json(), f"{where}: {response.text[:300]}"
            tried.append(where)
            # POST /session checks the token in its body: a generated one is refused (401), as it should be
            if not (response.status_code == 401 and case.method == "POST" and case.path == "/api/v1/session"):
                codes[response.status_code] = codes.get(response.status_code, 0) + 1

        run()
    print(f"{len(tried)} requests, by status: {dict(sorted(codes.items()))}")
    assert len(tried) >= 100 and codes.get(200, 0) >= 20, codes     # authenticated: they reach the routes
    assert not set(codes) & {401, 403, 415}, codes
