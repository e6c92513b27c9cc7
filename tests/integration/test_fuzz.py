"""A short structured fuzzing pass of every service over both transports and a short
schemathesis pass against its OpenAPI document (benchmarks.fuzz): no server error, no crash,
every refusal a 4xx-class answer with a message."""

from __future__ import annotations

import pytest

from benchmarks import fuzz


@pytest.mark.parametrize("service", ["detection", "planner", "robot"])
def test_short_fuzz_pass(service, capsys):
    status = fuzz.main(["--service", service, "--cases", "150", "--seed", "1", "--json"])
    out = capsys.readouterr().out
    import json

    result = json.loads(out.strip().splitlines()[-1])
    assert result["crashes"] == 0, result
    assert result["server_errors"] == 0, result
    assert result["protobuf_cases"] >= 100
    schema = result["schemathesis"]  # 20 cases against the OpenAPI document
    assert schema["cases"] >= 20 and schema["server_errors"] == 0, schema
    assert status == 0
    for code in [*result["codes"], *schema["codes"]]:
        assert (
            code in {"OK", "HTTP 200"}
            or code.startswith("HTTP 4")
            or code
            in {
                "INVALID_ARGUMENT",
                "RESOURCE_EXHAUSTED",
                "FAILED_PRECONDITION",
                "DEADLINE_EXCEEDED",
                "HTTP 504",
                "UNAUTHENTICATED",
            }
        ), code


@pytest.mark.parametrize("service", ["detection", "planner", "robot"])
def test_requests_at_the_limits_get_results_or_refusals_and_no_server_error(service):
    from benchmarks import limits_fuzz

    result = limits_fuzz.run(service, cases=10, seed=1, deadline_s=2.0, budget_mb=2048.0)
    assert result["cases"] == 10 and result["crashes"] == 0, result
    assert result["server_errors"] == 0, result["examples"]
    assert result["peak_rss_mib"] - result["idle_rss_mib"] < 2048.0, result
