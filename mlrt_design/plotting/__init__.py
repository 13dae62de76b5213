"""Every figure of the toolkit, drawn from result objects (analysis code never imports matplotlib).

One module per topic: `geometry` (ring, coils, phases), `design` (Bode, Nyquist,
sensitivity, learning factor), `simulation` (errors, convergence curves). Result
objects' `.plot()` methods delegate here.
"""
