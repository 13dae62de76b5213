"""Robustness studies: Monte-Carlo tolerance analysis of built tables (`montecarlo`).

The controller is designed once on the nominal configuration; each sample is one built table
drawn from ``config.tolerances`` (`table`), and evaluates the design conditions on it
(`conditions`) and, optionally, simulated experiments.
"""

from mlrt_design.robustness.montecarlo import (
    MonteCarloResult,
    montecarlo_study,
    resume_montecarlo,
    run_montecarlo,
    summarize_montecarlo,
)

__all__ = [
    "MonteCarloResult",
    "montecarlo_study",
    "resume_montecarlo",
    "run_montecarlo",
    "summarize_montecarlo",
]
