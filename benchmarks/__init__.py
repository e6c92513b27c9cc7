"""Benchmarks that print their figures (never pass/fail: these machines are shared and noisy)."""
