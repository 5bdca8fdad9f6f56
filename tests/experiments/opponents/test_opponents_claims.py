"""The opponents study's claims: which cases are claimed, and how a missing p reads."""

from __future__ import annotations

import pandas as pd

from sadrl.experiments.opponents.claims import claim_cases, p_text


def test_p_text_reads_n_a_where_there_is_no_p():
    assert p_text(float("nan")) == "n/a"
    assert p_text(0.01234) == "0.012"
    assert p_text(float("nan"), "too few seeds") == "too few seeds"


def test_claims_are_made_at_the_lambdas_also_trained_co_adaptively():
    comp = pd.DataFrame(
        [
            {"domain": "agw", "training": training, "lam": lam}
            for training, lams in (("static", (0.5, 0.8)), ("learning", (0.8,)))
            for lam in lams
        ]
    )
    assert claim_cases(comp) == [("agw", "static", 0.8), ("agw", "learning", 0.8)]
