"""Package data: fitted magnetic data of the default geometry (see `mlrt_design.magnetics.shipped`)."""
