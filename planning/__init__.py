"""Planning: candidate grid, mutual-information DP planner, open-path TSP, and the baselines.

Coordinates are local ENU metres. ``planning`` computes with numpy only (and may
use ``learning`` models, which it reaches only through the ``predict_cov``
protocol). See docs/planning.md for the derivations. Importing it limits BLAS to one
thread for the process, through ``learning._threads`` (so it imports ``learning``).
"""

from learning._threads import limit_blas_threads

from .area import Area
from .dp import DPCost, DPResult, dp_cost, informative_dp
from .grid import CandidateGrid, grid_memory_bytes
from .informative import InformativePlanner
from .informative_path import InformativePathPlanner
from .lawnmower import PRESET_SAMPLES, LawnmowerPlanner, NoSweepError
from .legs import LegBuilder, Legs
from .mi import measurement_cov, mutual_information
from .monte_carlo import RandomPlanner
from .protocol import CovarianceModel, Planner
from .registry import PLANNERS, make_planner
from .route_dp import OBJECTIVES, RouteResult, route_dp, route_objective
from .tsp import EXACT_LIMIT, open_tsp, path_length, polyline_length

limit_blas_threads()  # once per process: importing learning (above) has already done it

__all__ = [
    "EXACT_LIMIT",
    "OBJECTIVES",
    "PLANNERS",
    "PRESET_SAMPLES",
    "Area",
    "CandidateGrid",
    "CovarianceModel",
    "DPCost",
    "DPResult",
    "InformativePathPlanner",
    "InformativePlanner",
    "LawnmowerPlanner",
    "LegBuilder",
    "Legs",
    "NoSweepError",
    "Planner",
    "RandomPlanner",
    "RouteResult",
    "dp_cost",
    "grid_memory_bytes",
    "informative_dp",
    "make_planner",
    "measurement_cov",
    "mutual_information",
    "open_tsp",
    "path_length",
    "polyline_length",
    "route_dp",
    "route_objective",
]
