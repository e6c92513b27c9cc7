"""Helpers shared by every service: errors, rigid transforms, validation."""
