"""The measured plant FRF in the report (``mlrt-design report --frf FILE``): collected once, then shown.

`collect_frf` evaluates `design.frf_checks.frf_checks` on the measurement (the rows of
``check --frf``) and keeps the model's nominal response and the family's envelope on the used
points (`family_envelope`) for the figure; `frf_section` shows the rows, the figure and the
notes; nothing is computed there.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from mlrt_design._json import json_safe
from mlrt_design.report.document import Paragraph, Section, Table, Text
from mlrt_design.report.sections_checks import check_view

__all__ = ["FrfData", "collect_frf", "frf_section"]


@dataclass(frozen=True)
class FrfData:
    """measured: the `MeasuredFrf` as given; used: its points the checks use (coherence, Nyquist);
    report: the `FrfCheckReport`; envelope: `family_envelope` on the used points (with "nominal",
    the model's complex response)."""

    measured: Any
    used: Any
    report: Any
    envelope: dict

    @property
    def ok(self) -> bool:
        return bool(self.report.ok)

    def radius(self) -> np.ndarray:
        """95 % confidence radius of the used points, simultaneous over them (as the coverage check)."""
        from mlrt_design.design.frf import CONFIDENCE

        n = self.used.frequencies_hz.size
        return self.used.radius(1.0 - (1.0 - CONFIDENCE) / n)

    def plot(self, fig=None):
        from mlrt_design.plotting.frf import plot_frf_envelope

        return plot_frf_envelope(
            self.used.frequencies_hz,
            self.used.response,
            self.envelope["nominal"],
            self.envelope,
            radius=self.radius(),
            outside_hz=self.report.outside_hz,
            fig=fig,
        )

    def to_dict(self) -> dict:
        return json_safe(
            {**self.report.to_dict(), "source": self.measured.source, "quantity": self.measured.quantity}
        )


def collect_frf(config, frf) -> FrfData:
    """`FrfData` of `config`'s design on the measured FRF `frf` (`design.frf.MeasuredFrf`)."""
    from mlrt_design.design.frf_checks import family_envelope, frf_checks, usable_points

    used = usable_points(config, frf)
    return FrfData(frf, used, frf_checks(config, frf), family_envelope(config, used))


def frf_section(data, figures: dict) -> Section | None:
    """The section, or None when the report was collected without a measured FRF."""
    d = getattr(data, "frf", None)
    if d is None:
        return None
    sec = Section("The design on the measured frequency response", "frf")
    f = d.used.frequencies_hz
    sec.add(
        Paragraph(
            f"The design's conditions on the measured plant of axis {d.report.axis} (`{d.measured.source}`; "
            f"{f.size} points with coherence ≥ 0.9 between {f[0]:.3g} and {f[-1]:.3g} Hz), as "
            "`mlrt-design check --frf` evaluates them: the measured P in place of the model's sampled plant "
            "in every loop, at the measured frequencies only."
        )
    )
    views = [check_view(c) for c in d.report.checks]
    sec.add(
        Table(
            ("check", "value", "limit", "what it checks"),
            tuple((Text(v.name), v.value, v.limit, Text(v.description)) for v in views),
            caption="The checks on the measured response (`check --frf`).",
            status=tuple(v.passed for v in views),
        ),
        figures.get("frf"),
    )
    for note in d.report.notes:
        sec.add(Paragraph(f"Note: {note}"))
    return sec
