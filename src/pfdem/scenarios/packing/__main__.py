"""``python -m pfdem.scenarios.packing RUN_DIR ...``: the creep-law fits of packing runs
(:mod:`.creep_fits`), one JSON line per run folder."""

import sys

from pfdem.scenarios.packing.creep_fits import main

sys.exit(main(sys.argv[1:]))
