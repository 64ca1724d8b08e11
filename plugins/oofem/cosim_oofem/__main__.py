"""Entry point: ``python -m cosim_oofem --run ID --role fem --config SCENARIO.toml --out DIR``."""

import sys

from .participant import main

sys.exit(main(sys.argv[1:]))
