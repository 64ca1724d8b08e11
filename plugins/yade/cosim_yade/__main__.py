"""Entry point: ``python -m cosim_yade --run ID --role dem --config SCENARIO.toml --out DIR``."""

import sys

from .participant import main

sys.exit(main(sys.argv[1:]))
