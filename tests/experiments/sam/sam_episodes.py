"""Made-up Sharks and Minnows evaluation episodes for the study's tests."""

from __future__ import annotations

import numpy as np
import pandas as pd


def fake_evals(
    win_of, dec_of, lams=(0.0, 0.25, 0.5, 0.75), seeds=(0, 1, 2), ckpts=4, n=100, rng_seed=0
):
    """Evaluation episodes with win rate ``win_of(λ)`` and deception near ``dec_of(λ)``
    (the noise drawn from ``rng_seed``)."""
    rng = np.random.default_rng(rng_seed)
    rows = []
    for lam in lams:
        for seed in seeds:
            for ck in range(1, ckpts + 1):
                for _ in range(n):
                    u = rng.random()
                    outcome = 1.0 if u < win_of(lam) else (-1.0 if u < 0.95 else 0.0)
                    rows.append(
                        {
                            "run_id": f"l{lam}s{seed}",
                            "lam": lam,
                            "seed": seed,
                            "checkpoint": ck,
                            "task_outcome": outcome,
                            "deception": float(np.clip(dec_of(lam) + rng.normal(0, 0.03), 0, 1)),
                        }
                    )
    return pd.DataFrame(rows)
