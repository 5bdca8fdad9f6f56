"""What the figure modules share: pyplot, imported only when a figure is drawn, and the
colour of each λ."""

from __future__ import annotations

from collections.abc import Sequence


def _pyplot():
    import matplotlib.pyplot as plt

    return plt


def _lam_colours(lams: Sequence[float]) -> dict[float, tuple]:
    plt = _pyplot()
    cmap = plt.get_cmap("viridis")
    span = max(lams) - min(lams) or 1.0
    return {lam: cmap((lam - min(lams)) / span) for lam in lams}
