"""Benchmark of the oracle and Algorithms 1-2 on the wedge (thin wrapper).

Usage: python experiments/bench.py [--json] [--only oracle algorithm1 algorithm2] ...
See :mod:`conegrasp.report.bench`.
"""

import sys

from conegrasp.report.bench import main

if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
