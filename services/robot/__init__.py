"""robot service."""
