"""Time-triggered plans (the plan value type), re-timing, plan graphs, adaptable
partially-ordered plans, STNs and total-order extraction."""

from .graph import CAUSAL, DURATION, INTERFERENCE, Edge, PlanContext, PlanGraph, build_plan_graph
from .orders import (BestOrder, Order, OrderProblem, OrderSet, OrderState, argmax_order,
                     best_order, generate_plans)
from .retiming import retime
from .stn import STN, floyd_warshall
from .time_triggered import TIME_TOLERANCE, PlanStep, TimeTriggeredPlan

__all__ = ["BestOrder", "CAUSAL", "DURATION", "Edge", "INTERFERENCE", "Order", "OrderProblem",
           "OrderSet", "OrderState", "PlanContext", "PlanGraph", "PlanStep", "STN",
           "TIME_TOLERANCE", "TimeTriggeredPlan", "argmax_order", "best_order",
           "build_plan_graph", "floyd_warshall", "generate_plans", "retime"]
