"""`mlrt-design config`: print the configuration as TOML."""

from __future__ import annotations

import argparse


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from mlrt_design.cli import add_config_option

    add_config_option(parser)


def run(args: argparse.Namespace) -> int:
    from mlrt_design.config import load_config

    print(load_config(args.config).to_toml(), end="")
    return 0
