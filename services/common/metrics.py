"""Prometheus metrics with base-unit names, one registry per server (tests run several)."""

from __future__ import annotations

from prometheus_client import CollectorRegistry, Counter, Gauge, Histogram


class ServiceMetrics:
    def __init__(self, service: str) -> None:
        self.registry = CollectorRegistry()
        self.requests = Counter(
            "graspd_requests_total",
            "Requests answered, by method, transport and status code.",
            ["service", "method", "transport", "code"],
            registry=self.registry,
        )
        self.latency = Histogram(
            "graspd_request_duration_seconds",
            "Wall time of a request inside the server.",
            ["service", "method", "transport"],
            buckets=(0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1.0, 2.5, 5.0, 10.0, 30.0),
            registry=self.registry,
        )
        self.in_flight = Gauge(
            "graspd_requests_in_flight",
            "Requests being worked on.",
            ["service"],
            registry=self.registry,
        )
        self.ready = Gauge(
            "graspd_ready", "1 when the service is ready.", ["service"], registry=self.registry
        )
        self.service = service

    def observe(self, method: str, transport: str, code: str, seconds: float) -> None:
        self.requests.labels(self.service, method, transport, code).inc()
        self.latency.labels(self.service, method, transport).observe(seconds)
