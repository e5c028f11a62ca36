"""marsmarket: market-based multi-robot planning that can prove how good its plans are.

After Goldberg, Cicirello, Dias, Simmons, Smith and Stentz, "Market-Based
Multi-Robot Planning in a Distributed Layered Architecture" (CMU, 2003).
"""

from marsmarket.errors import InfeasibleError, InputError, MarsmarketError, PlanError
from marsmarket.plan import Plan, PlanCost
from marsmarket.problem import Problem, Rover, Task

__all__ = [
    "InfeasibleError",
    "InputError",
    "MarsmarketError",
    "Plan",
    "PlanCost",
    "PlanError",
    "Problem",
    "Rover",
    "Task",
]

__version__ = "0.1.0"
