"""The Sharks and Minnows figures: covariance ellipses and Figure 7."""

from __future__ import annotations

import numpy as np
import pytest
from sam_episodes import fake_evals

from sadrl.experiments.sam import outcome_shares
from sadrl.experiments.sam.figures import covariance_ellipse, win_deception_figure


def test_covariance_ellipse_axes():
    rng = np.random.default_rng(0)
    pts = np.column_stack([rng.normal(0, 2.0, 5000), rng.normal(0, 0.5, 5000)])
    width, height, angle = covariance_ellipse(pts, 1)
    assert width == pytest.approx(4.0, rel=0.05) and height == pytest.approx(1.0, rel=0.05)
    assert abs(abs(angle) % 180) == pytest.approx(0, abs=3) or abs(angle) == pytest.approx(
        180, abs=3
    )
    points = outcome_shares(fake_evals(lambda lam: 0.5, lambda lam: 0.4))
    fig = win_deception_figure(points, (0.5, 0.4))
    assert len(fig.axes[0].patches) == 4 * 3  # three ellipses per λ
