"""benchmarks.tree_fits: it collects the real episodes of both domains, every tree path
predicts them alike, the one compiled call counts the same hits, and the scorer is left
as it was."""

from __future__ import annotations

import sadrl.deception as deception
from benchmarks.tree_fits import main
from sadrl import fast_tree, surrogates


def test_every_path_predicts_both_domains_fits_the_same(capsys):
    main(1_200, 600, 1)
    out = capsys.readouterr().out
    assert "sam: 0 fits" not in out and "agw: 0 fits" not in out
    assert out.count("identical predictions on every path: True") == 2
    assert out.count("the one call counts the same accuracy: True") == 2
    assert deception.fit_predict is surrogates.fit_predict
    assert deception.fit_score is surrogates.fit_score
    assert fast_tree.enabled() and fast_tree.compiled_enabled()
