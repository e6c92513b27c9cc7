"""graspd Python client package: the ``graspd`` command (and, later, the service SDK)."""

__version__ = "0.1.0"
