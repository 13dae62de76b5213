"""`python -m mlrt_design.magnetics --write-package-data`: regenerate mlrt_design/data/*.npz."""

import argparse

from mlrt_design.magnetics.shipped import write_package_data


def main() -> None:
    """Fit the default geometry's field model, surrogate and Γ tables afresh and write them."""
    parser = argparse.ArgumentParser(description="Regenerate mlrt_design/data/*.npz (fitted magnetic data).")
    parser.add_argument("--write-package-data", action="store_true", help="write mlrt_design/data/*.npz")
    if not parser.parse_args().write_package_data:
        parser.print_help()
        return
    for path in write_package_data():
        print(f"wrote {path} ({path.stat().st_size / 1e3:.0f} kB)")


if __name__ == "__main__":
    main()
