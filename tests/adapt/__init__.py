"""Tests of evogait.adapt (a package: its test_ranges.py shares a name with tests/robust/)."""
