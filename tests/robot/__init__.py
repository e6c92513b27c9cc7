"""Tests of the robot part."""
