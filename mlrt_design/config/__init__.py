"""The toolkit's single configuration: frozen, validated, SI units, TOML in and out.

>>> from mlrt_design.config import Config, load_config
>>> cfg = Config()                       # the embedded defaults
>>> cfg = load_config("my_table.toml")   # only the keys you change
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, get_type_hints

import tomli_w

from mlrt_design._validate import fail
from mlrt_design.config._io import from_dict, to_dict
from mlrt_design.config.control import CheckLimits, IlcSettings, ObserverSettings, PidSettings
from mlrt_design.config.dataset import DatasetSettings
from mlrt_design.config.machine import (
    COIL_PITCH,
    COILS_PER_PHASE,
    N_PHASES,
    PHASE_PITCH,
    Actuation,
    CoilSet,
    MagnetRing,
    MassProperties,
    Quadrature,
    WorkingRange,
)
from mlrt_design.config.simulation import SimulationSettings
from mlrt_design.config.tolerances import Tolerances
from mlrt_design.errors import ConfigError

__all__ = [
    "Config",
    "load_config",
    "MAX_CONFIG_BYTES",
    "MagnetRing",
    "CoilSet",
    "MassProperties",
    "Actuation",
    "Quadrature",
    "WorkingRange",
    "PidSettings",
    "ObserverSettings",
    "IlcSettings",
    "CheckLimits",
    "SimulationSettings",
    "DatasetSettings",
    "Tolerances",
    "N_PHASES",
    "COILS_PER_PHASE",
    "COIL_PITCH",
    "PHASE_PITCH",
]


@dataclass(frozen=True)
class Config:
    """Every parameter of the toolkit; each section is its own frozen dataclass."""

    magnets: MagnetRing = field(default_factory=MagnetRing)
    coils: CoilSet = field(default_factory=CoilSet)
    mass: MassProperties = field(default_factory=MassProperties)
    actuation: Actuation = field(default_factory=Actuation)
    quadrature: Quadrature = field(default_factory=Quadrature)
    working_range: WorkingRange = field(default_factory=WorkingRange)
    pid: PidSettings = field(default_factory=PidSettings)
    observer: ObserverSettings = field(default_factory=ObserverSettings)
    ilc: IlcSettings = field(default_factory=IlcSettings)
    checks: CheckLimits = field(default_factory=CheckLimits)
    simulation: SimulationSettings = field(default_factory=SimulationSettings)
    tolerances: Tolerances = field(default_factory=Tolerances)
    dataset: DatasetSettings = field(default_factory=DatasetSettings)

    def __post_init__(self):
        for name, section_type in get_type_hints(Config).items():
            if not isinstance(getattr(self, name), section_type):
                fail(name, f"a {section_type.__name__} section", getattr(self, name))
        p = self.magnets.pole_pairs
        if p % N_PHASES not in (2, 6):
            fail(
                "magnets.pole_pairs",
                "≡ 2 or 6 (mod 8)",
                p,
                "with 8 equally spaced phases the phases' force patterns are linearly "
                "dependent at every γ otherwise, so Γ cannot reach rank 6",
            )
        if self.coils.r_inner < self.magnets.r_inner - self.magnets.height or self.coils.r_outer > (
            self.magnets.r_outer + self.magnets.height
        ):
            fail(
                "coils.r_inner/r_outer",
                "under the magnet ring (within one magnet height of its radii)",
                (self.coils.r_inner, self.coils.r_outer),
            )
        # frequencies of the sampled controller: a discrete-time filter or loop has no meaning at
        # or above the Nyquist frequency (Tustin's prewarping of Q breaks down there, the observer's
        # pole-matched filters alias, the PID tuner cannot place a crossover there)
        nyquist = 0.5 * self.actuation.sample_rate
        frequencies = [
            ("pid.crossover_hz", self.pid.crossover_hz),
            ("observer.velocity_filter_hz", self.observer.velocity_filter_hz),
            ("observer.lowpass_study_hz", self.observer.lowpass_study_hz),
            ("ilc.q_cutoff_hz", self.ilc.q_cutoff_hz),
        ]
        if self.observer.lowpass_hz > 0:
            frequencies.append(("observer.lowpass_hz", self.observer.lowpass_hz))
        if self.ilc.band_hz > 0:
            frequencies.append(("ilc.band_hz", self.ilc.band_hz))
        for key, value in frequencies:
            if not value < nyquist:
                fail(
                    key,
                    f"below the Nyquist frequency actuation.sample_rate/2 = {nyquist:g} Hz"
                    + (" (or 0 = off)" if key == "observer.lowpass_hz" else ""),
                    value,
                )

    # -- TOML in and out ---------------------------------------------------------
    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Config:
        """Build from a nested dict (a parsed TOML document); missing keys keep defaults."""
        ilc = data.get("ilc") if isinstance(data, dict) else None
        if isinstance(ilc, dict) and "trial_period" in ilc:
            raise ConfigError(
                "`ilc.trial_period` is not a setting (removed): an ILC trial is one period of the "
                "experiment's reference, 2 s for Track1/Track2 and 0.4 s for the circle "
                "(mlrt_design.config.experiments.TRIAL_PERIODS), and the design check covers both; "
                "delete the key"
            )
        return from_dict(cls, data)

    def to_dict(self) -> dict[str, Any]:
        """Nested dict of every parameter (SI units)."""
        return to_dict(self)

    def to_toml(self) -> str:
        """The full configuration as a TOML document."""
        header = (
            "# mlrt-design configuration. SI units: m, rad, s, kg, A, T, Hz where named *_hz.\n"
            "# Every key is optional in a file you load; missing keys take these defaults.\n\n"
        )
        from mlrt_design.config._docs import commented_toml

        return header + commented_toml(Config, tomli_w.dumps(self.to_dict()))

    def replace(self, **sections: Any) -> Config:
        """A copy with whole sections or `section={"key": value}` updates replaced."""
        data = self.to_dict()
        for name, update in sections.items():
            if name not in data:
                raise ConfigError(f"unknown section `{name}`; allowed: " + ", ".join(data))
            if dataclasses.is_dataclass(update):
                data[name] = to_dict(update)
            else:
                data[name].update(update)
        return Config.from_dict(data)

    def digest(self) -> str:
        """SHA-256 of the canonical JSON of every parameter (traces a report to its config)."""
        text = json.dumps(self.to_dict(), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()


#: largest configuration file read [bytes]; the full configuration with its comments is ~14 kB
MAX_CONFIG_BYTES = 4 * 2**20


def load_config(path: str | Path | None = None) -> Config:
    """Load a TOML configuration file; `None` gives the embedded defaults.

    Parameters
    ----------
    path : str or Path, optional
        A UTF-8 TOML file; only the keys it sets differ from the defaults.

    Returns
    -------
    config : Config
        The validated configuration.

    Raises
    ------
    ConfigError
        The file cannot be read, is not UTF-8 text or not TOML, or a value is invalid; the message
        names the file or the dotted key.
    """
    if path is None:
        return Config()
    path = Path(path)
    try:
        with path.open("rb") as file:
            # bounded: `--config /dev/zero` or a log file by mistake must not fill the memory
            raw = file.read(MAX_CONFIG_BYTES + 1)
    except OSError as exc:
        reason = exc.strerror or type(exc).__name__
        raise ConfigError(f"`--config` must be a readable TOML file; got {str(path)!r} ({reason})") from None
    if len(raw) > MAX_CONFIG_BYTES:
        raise ConfigError(
            f"`--config` must be a TOML file of at most {MAX_CONFIG_BYTES // 2**20} MiB; got {str(path)!r}, "
            "which is larger (the full configuration, `mlrt-design config`, is about 14 kB)"
        )
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        # TOML is UTF-8 by definition (TOML 1.0, "Spec"); a UTF-16 or Latin-1 file is a saving mistake
        raise ConfigError(
            f"`--config` must be a UTF-8 text file; got {str(path)!r} (byte {raw[exc.start]:#04x} at "
            f"offset {exc.start} is not UTF-8; save the file as UTF-8)"
        ) from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"`--config` must be valid TOML; {path}: {exc}") from None
    except ValueError as exc:
        # tomllib lets int() reject an integer literal of more than 4300 digits (CPython's limit)
        raise ConfigError(f"`--config` must be valid TOML; {path}: {exc}") from None
    except RecursionError:
        # tomllib parses nested arrays and inline tables recursively; no setting nests deeper than 1
        raise ConfigError(
            f"`--config` must be valid TOML of this toolkit's shape; {path}: arrays or tables nested too deeply"
        ) from None
    return Config.from_dict(data)
