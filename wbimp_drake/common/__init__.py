"""Helpers every room uses: the error type, input validation, scalar-type helpers."""
