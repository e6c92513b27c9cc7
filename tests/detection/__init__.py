"""Tests of the detection part."""
