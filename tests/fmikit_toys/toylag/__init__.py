"""Toy first-order lag FMU (test fixture for mavigc.fmi)."""
