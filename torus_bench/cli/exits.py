"""One module per `torus-bench` subcommand; see `torus_bench.cli.main`."""

# Exit status of every subcommand: 0 ok, 1 bad input; 2 and 3 are answers (infeasible,
# planners disagree).
EXIT_OK, EXIT_BAD_INPUT, EXIT_INFEASIBLE, EXIT_DISAGREE = 0, 1, 2, 3
