"""Applications: the command line, benchmarks, keyboard play, the viewer checks."""
