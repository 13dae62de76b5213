"""Robustness studies: Monte-Carlo tolerance analysis of built tables (`montecarlo`)."""

from mlrt_design.robustness.montecarlo import MonteCarloResult, run_montecarlo

__all__ = ["MonteCarloResult", "run_montecarlo"]
