"""SimpleController: the worked example of docs/develop.md "Adding a component"."""
