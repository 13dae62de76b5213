"""`python -m mlrt_design.magnetics --write-package-data`: regenerate mlrt_design/data/*.npz."""

import argparse
from pathlib import Path

from mlrt_design.config import Config
from mlrt_design.magnetics import conditioning, field, surrogate, tables
from mlrt_design.magnetics.imperfections import simulated_table_imperfections


def write_package_data(config: Config | None = None) -> list[Path]:
    """Fit the default geometry's field model, surrogate and Γ tables afresh and ship them
    (`magnetics.shipped`); returns the files written."""
    config = Config() if config is None else config
    rings = (None, simulated_table_imperfections(config))  # the ideal and the simulated true table
    paths = [field.write_shipped_field_model(config, tuple(r for r in dict.fromkeys(rings)))]
    field.field_model.cache_clear()  # what follows builds on the model just written
    paths.append(surrogate.write_shipped_surrogate(config))
    pose_sets = [
        conditioning.working_range_poses(config),
        conditioning.turn_sweep_poses(config)[2],
        conditioning.force_constant_poses(config),
    ]
    paths.append(tables.write_shipped_tables(config, pose_sets))
    return paths


def main() -> None:
    """The command line (module docstring)."""
    parser = argparse.ArgumentParser(description="Regenerate mlrt_design/data/*.npz (fitted magnetic data).")
    parser.add_argument("--write-package-data", action="store_true", help="write mlrt_design/data/*.npz")
    if not parser.parse_args().write_package_data:
        parser.print_help()
        return
    for path in write_package_data():
        print(f"wrote {path} ({path.stat().st_size / 1e3:.0f} kB)")


if __name__ == "__main__":
    main()
