"""Stance phase: the exact dynamics and (in later modules) analytic stance maps."""
