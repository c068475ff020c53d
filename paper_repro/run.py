"""Regenerate the paper's figures, tables and report (thin wrapper).

    python paper_repro/run.py [--out DIR] [--quick] [--jobs N] [--quiet]

Same as ``conegrasp reproduce``; see :mod:`conegrasp.report.reproduce`. The paper's
printed numbers it compares against are in ``paper_repro/expected.py``.
"""

import sys

from conegrasp.report.reproduce import main

if __name__ == "__main__":
    sys.exit(main())
