"""The shipped worlds (``morphogen run --environment``), package data."""
