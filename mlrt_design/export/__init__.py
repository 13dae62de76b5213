"""Export the designed controller as C99: generated from the CasADi graph the simulation runs."""
