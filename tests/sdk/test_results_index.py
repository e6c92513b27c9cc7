"""results/index.md is the one benchmarks.results_index writes from the records themselves."""

from __future__ import annotations

from benchmarks import results_index


def test_the_committed_index_lists_every_record_as_the_records_say():
    assert results_index.main(["--check"]) == 0, "run: python -m benchmarks.results_index"


def test_a_record_without_machine_fields_is_legacy_and_one_with_them_is_not():
    assert results_index._made_by({"accuracy": 0.9}) is None
    made = results_index._made_by({"commit": "0123456789abcdef", "cpu": {"model": "X", "isa": []}})
    assert made == "0123456789ab, X"
    nested = results_index._made_by({"manifest": {"commit": "abc", "cpu": {"model": "Y"}}})
    assert nested == "abc, Y"
