"""Toy package shipped by two FMUs under the same name (module-clash test)."""
