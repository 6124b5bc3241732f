"""Plot order: OR-Tools routing (an open path from the start) on the planned path costs."""
from __future__ import annotations

import logging

import numpy as np

logger = logging.getLogger(__name__)

UNREACHABLE = 10 ** 7  # a cost no route takes where another exists


def shortest_order(costs: np.ndarray, time_limit_s: float = 2.0) -> list[int]:
    """Visit order of nodes 1..n-1 from node 0 (the start), not returning: OR-Tools routing with
    guided local search, its first solution kept when the time is up."""
    from ortools.constraint_solver import pywrapcp, routing_enums_pb2

    n = len(costs)
    if n <= 2:
        return list(range(1, n))
    scaled = np.where(np.isfinite(costs), np.round(costs * 100), UNREACHABLE).astype(np.int64)
    scaled[:, 0] = 0  # the route ends anywhere: going "back" to the start costs nothing
    manager = pywrapcp.RoutingIndexManager(n, 1, 0)
    routing = pywrapcp.RoutingModel(manager)
    matrix = scaled.tolist()

    def cost(i, j):
        return matrix[manager.IndexToNode(i)][manager.IndexToNode(j)]

    routing.SetArcCostEvaluatorOfAllVehicles(routing.RegisterTransitCallback(cost))
    params = pywrapcp.DefaultRoutingSearchParameters()
    params.first_solution_strategy = routing_enums_pb2.FirstSolutionStrategy.PATH_CHEAPEST_ARC
    params.local_search_metaheuristic = routing_enums_pb2.LocalSearchMetaheuristic.GUIDED_LOCAL_SEARCH
    params.time_limit.FromMilliseconds(int(time_limit_s * 1000))
    params.solution_limit = 200  # with the time limit: the same order on a fast or a slow machine, mostly
    solution = routing.SolveWithParameters(params)
    if solution is None:
        logger.warning("OR-Tools found no route: the plots as given")
        return list(range(1, n))
    order, index = [], routing.Start(0)
    while not routing.IsEnd(index):
        node = manager.IndexToNode(index)
        if node != 0:
            order.append(node)
        index = solution.Value(routing.NextVar(index))
    return order


def route_length(costs: np.ndarray, order: list[int]) -> float:
    nodes = [0] + list(order)
    return float(sum(costs[a, b] for a, b in zip(nodes, nodes[1:])))


__all__ = ["shortest_order", "route_length"]
