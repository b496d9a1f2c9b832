"""The prepares graph (Definition 2) over instantiated policies, and the order-based planner of
Table 6.2 that backchains from the global goal by cost."""
