"""Accuracy studies of the stance maps against the exact simulator (sections 3.2.2, 3.3.3)."""
