"""The conventional separated guidance-and-control baseline controller (issue 19)."""
