"""Executors: the reactive one (at every apex, the first policy of the order whose domain holds
the state acts) and the open-loop replay of a plan, for comparison."""
