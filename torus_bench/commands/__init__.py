"""One module per `torus-bench` subcommand; see `torus_bench.cli`."""
