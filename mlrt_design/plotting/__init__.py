"""Every figure of the toolkit, drawn from result objects (analysis code never imports matplotlib).

One module per topic: `geometry` (ring, coils, phases), `design` (Bode, Nyquist,
sensitivity, learning factor), `simulation` (errors, convergence curves), `measured`,
`calibration`, `montecarlo`, `sweep` and `deployment` (the exported controller's timing).
Result objects' `.plot()` methods delegate here.

Plotting is a leaf: the functions take result objects by duck type, or plain arrays, and import
only numpy, matplotlib and the package's base helpers (`mlrt_design._display` for the display
units), never a domain package, so any layer may call them (the import-linter contracts in
pyproject.toml hold this).
"""
