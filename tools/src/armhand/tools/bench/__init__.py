"""The parts of `armhand bench` (`command` is the subcommand), one module per thing measured."""
