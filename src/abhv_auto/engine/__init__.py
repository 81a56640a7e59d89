"""The generic AUTO-style engine: constants files, the build of user files against
the bundled kernel, the kernel call, the runner, result objects and the b./s./d.
readers and writers.  Knows nothing of the vehicle (models plug in through
`engine.models`)."""
