"""Developer tools, installed from the workspace only (never on a lab host): the benchmarks
behind `armhand bench`, the load runner, the simulated-cell harness the tests and benchmarks
share, and the comparison with peer kinematics libraries (extra `peers`)."""
