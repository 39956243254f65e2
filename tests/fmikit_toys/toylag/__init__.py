"""Toy first-order lag FMU (test fixture for fmikit)."""
