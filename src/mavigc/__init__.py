"""mav-igc: integrated guidance and control for a 150 mm MAV as FMI co-simulation components.

One namespace for everything installed: `mavigc.components` (the components, one folder
each), `mavigc.fmi` (the FMI plumbing shipped inside every FMU), `mavigc.cosim` (the
co-simulation engine), `mavigc.mission` (scenarios, runs, campaigns, the command line) and
`mavigc.registry` (the list of components). Nothing is imported here: every FMU vendors this
file as the parent of its packages.
"""
