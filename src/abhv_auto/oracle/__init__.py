"""The stock AUTO-07p as test oracle and benchmark opponent: running it, label-by-label
comparison, and the benchmark."""
