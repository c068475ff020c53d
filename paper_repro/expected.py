"""The paper's printed numbers now live in :mod:`conegrasp.data.paper` (this name is kept as an alias)."""

from conegrasp.data.paper import *  # noqa: F401,F403
