"""Tests of the sdk part."""
