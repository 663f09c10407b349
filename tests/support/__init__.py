"""Helpers of the tests: hosts, memcheck, test-only FMUs, paths."""
