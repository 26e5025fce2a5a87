"""`python -m torus_bench ...` is the `torus-bench` command."""

import sys

from torus_bench.cli.main import main

sys.exit(main())
