"""GetServerInfo: every service says what it is (version, commit, settings, model) over both
transports, with its secrets left out; a clutter run records it in its manifest."""

from __future__ import annotations

import httpx

from graspd.client import PlannerClient
from graspd.rpc import GraspdError
from services.planner.api import PlannerSettings, build_server


def test_a_service_describes_itself_over_grpc_and_http_without_its_token():
    settings = PlannerSettings(grpc_port=0, http_port=0, token="s3cret", max_grasps=1234)
    srv = build_server(settings).start(wait_ready=True)
    try:
        infos = []
        for address in (srv.grpc_address, srv.http_url):
            with PlannerClient(address, token="s3cret") as client:
                infos.append(client.server_info())
        for info in infos:
            assert info.service == "planner"
            assert info.version  # graspd-services' version
            assert info.settings["max_grasps"] == 1234
            assert info.settings["token"] == "(set)"
            assert "s3cret" not in str(info)
        assert infos[0] == infos[1]
        # Like every method, it needs the token where the service has one.
        with PlannerClient(srv.grpc_address) as anonymous:
            try:
                anonymous.server_info()
            except GraspdError as exc:
                assert exc.code == "UNAUTHENTICATED"
            else:
                raise AssertionError("answered without the token")
        doc = httpx.get(
            srv.http_url + "/v1/info", headers={"authorization": "Bearer s3cret"}, trust_env=False
        ).json()
        assert doc["service"] == "planner" and doc["settings"]["token"] == "(set)"
    finally:
        srv.stop(1.0)
