"""Shared fixtures (helpers live in tests/helpers.py)."""
