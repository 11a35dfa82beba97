"""The service's /metrics endpoint: prometheus-client's HTTP server in its own thread, serving a
MetricsBook (gateway.monitoring.metrics) from its own registry."""

from __future__ import annotations

from prometheus_client import CollectorRegistry, start_http_server


class MetricsOpenError(RuntimeError):
    pass


class MetricsServer:
    def __init__(self, book, host: str, port: int):
        self.registry = CollectorRegistry(auto_describe=False)
        self.registry.register(book)
        try:
            self._server, self._thread = start_http_server(port, addr=host, registry=self.registry)
        except OSError as exc:
            raise MetricsOpenError(f"cannot serve metrics on {host}:{port}: {exc}") from exc
        self.address = self._server.server_address[:2]

    def close(self) -> None:
        self._server.shutdown()
        self._server.server_close()
        self._thread.join(timeout=2.0)
