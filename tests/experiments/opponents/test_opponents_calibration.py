"""The opponents study's calibration: which opponent strength each domain is studied at."""

from __future__ import annotations

import pandas as pd

from sadrl.experiments.opponents import choose_strength


def test_choose_strength_takes_the_weakest_that_reaches_the_target():
    rows = pd.DataFrame(
        [
            {"level": [p, k], "seed": s, "exploitability": e}
            for (p, k), e in (((0.15, 1), 0.05), ((0.5, 1), 0.3), ((1.0, 1), 0.5))
            for s in range(3)
        ]
    )
    assert choose_strength(rows, "agw") == ((0.5, 1), choose_strength(rows, "agw")[1], True)
    weak = rows.assign(exploitability=rows["exploitability"] / 10)
    level, _, met = choose_strength(weak, "agw")
    assert level == (1.0, 1) and not met  # none reaches it: the largest, said so
    sharks = pd.DataFrame(
        [{"level": [v], "seed": 0, "lead": w} for v, w in ((0.6, 0.9), (0.8, 0.45), (1.0, 0.0))]
    )
    assert choose_strength(sharks, "sam")[0] == (0.8,) and choose_strength(sharks, "sam")[2]
