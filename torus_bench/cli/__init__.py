"""Layer 6, the `torus-bench` command: argument parsing and one module per subcommand
(`main.COMMAND_MODULES`); the only place that prints or reads sys.argv. A handler parses, calls
studies/planning, hands results to report/ for files, prints a table or JSON and returns an exit
status (`exits`). Bad input is one line on stderr and exit 1 (`main`). Entry point:
`torus_bench.cli.main:main` (also `python -m torus_bench`).

May import: every layer (studies, report, sim, planning, paths, model) and the foundation modules.
"""
