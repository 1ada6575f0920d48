"""The command line: the parser, what each command does, and the benchmarks."""
