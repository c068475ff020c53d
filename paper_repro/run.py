"""Regenerate the paper's figures, tables and report (thin wrapper).

    python paper_repro/run.py [--out DIR] [--quick] [--jobs N] [--quiet]

Same as ``conegrasp reproduce``; see :mod:`conegrasp.report.reproduce`. The paper's
printed numbers it compares against are in ``conegrasp/data/paper.py``
(:mod:`conegrasp.data.paper`).
"""

import sys

from conegrasp.report.reproduce import main

if __name__ == "__main__":
    sys.exit(main())
