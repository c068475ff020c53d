from .local import *  # noqa  (temporary during the move)
from .local import Problem1Result, solve_problem1  # noqa
