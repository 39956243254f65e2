"""`make bench` (python -m benchmarks.run): mission speed, co-simulation overhead, where the
time goes, libcosim as a peer, synthesis time, memory. See docs/benchmarks.md."""
