"""Benchmarks (`make bench`): print speed and accuracy figures; not part of the tests."""
