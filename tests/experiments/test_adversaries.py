"""The adversaries experiment: exploitability and comparisons on fixtures, and the smoke preset."""

from __future__ import annotations

import shutil

import numpy as np
import pandas as pd
from conftest import run_sadrl

from sadrl.experiments.adversaries import (
    EXPLOITING,
    PRESETS,
    analyze,
    coadaptive_configs,
    per_seed_outcomes,
)


def _episodes(success_of, lams=(0.0, 0.5), seeds=(0, 1, 2), n=50):
    rows = []
    for training in ("static", "learning"):
        for lam in lams:
            for seed in seeds:
                for opponent in ("static", "learning"):
                    p = success_of(training, lam, opponent)
                    k = round(p * n)
                    for i in range(n):
                        rows.append(
                            {
                                "domain": "agw",
                                "training": training,
                                "lam": lam,
                                "seed": seed,
                                "opponent": opponent,
                                "success": i < k,
                                "opponent_fallback": False if opponent == "learning" else None,
                            }
                        )
    return pd.DataFrame(rows)


def _suite(accuracy_of, lams=(0.0, 0.5), seeds=(0, 1, 2)):
    rng = np.random.default_rng(0)
    rows = [
        {
            "domain": "agw",
            "training": training,
            "lam": lam,
            "seed": seed,
            "adversary": adv,
            "accuracy": accuracy_of(lam) + rng.normal(0, 0.01),
        }
        for training in ("static", "learning")
        for lam in lams
        for seed in seeds
        for adv in ("tree-3", "forest", "per-episode surrogate")
    ]
    return pd.DataFrame(rows)


def test_exploitability_is_static_minus_learning_success():
    frame = per_seed_outcomes(_episodes(lambda t, lam, o: 0.9 if o == "static" else 0.6))
    np.testing.assert_allclose(frame["exploitability"], 0.3)


def test_claims_hold_when_sad_agents_are_opaque_and_robust():
    def success(training, lam, opponent):
        return 0.9 if opponent == "static" or lam > 0 else 0.5  # the baseline gets exploited

    result = analyze(_episodes(success), _suite(lambda lam: 0.9 - 0.5 * lam))
    assert [c.supported for c in result["claims"]] == [True] * 4


def test_claims_fail_when_lambda_changes_nothing():
    result = analyze(
        _episodes(lambda t, lam, o: 0.8 if o == "static" else 0.6), _suite(lambda lam: 0.7)
    )
    assert not any(c.supported for c in result["claims"])


def test_coadaptive_configs_switch_on_the_learning_opponent(tmp_path):
    cfgs = coadaptive_configs("sam", PRESETS["paper"], tmp_path)
    assert sorted({c.lam for c in cfgs}) == [0.0, 0.5]
    assert all(c.env_kwargs == EXPLOITING[c.env] for c in cfgs)
    assert all(c.init_model.startswith(str(tmp_path / "sam" / "base")) for c in cfgs)


def test_reproduce_smoke_reuses_the_domain_runs(tmp_path, agw_smoke, sam_smoke):
    out = tmp_path / "adv"
    shutil.copytree(agw_smoke, out / "agw")
    shutil.copytree(sam_smoke, out / "sam")
    trained = sorted(p.name for p in (out / "agw" / "runs").iterdir())
    result = run_sadrl(
        "reproduce",
        "adversaries",
        "--preset",
        "smoke",
        "--out",
        str(out),
        "--no-progress",
        timeout=900,
    )
    assert result.returncode == 0, result.stderr
    assert sorted(p.name for p in (out / "agw" / "runs").iterdir()) == trained  # not retrained
    report = (out / "report.md").read_text()
    for needle in ("## The adversary suite", "## Exploitability", "Less exploitable?", "sequence"):
        assert needle in report
    for fig in ("suite_agw.png", "suite_sam.png", "exploitability.png"):
        assert (out / "figures" / fig).stat().st_size > 10_000
    suite = pd.read_csv(out / "suite_summary.csv")
    assert {"static", "learning"} == set(suite["training"])
    assert set(suite["adversary"]) >= {"tree-3", "tree-7", "tree-full", "knn", "mlp", "sequence"}
    assert ((suite["accuracy"] >= 0) & (suite["accuracy"] <= 1)).all()
    exploit = pd.read_csv(out / "exploitability.csv")
    assert set(exploit["measure"]) == {"static", "learning", "lead", "exploitability", "model_gain"}
    lead = exploit[exploit["measure"] == "lead"]  # the model-free control: SaM only
    assert lead.loc[lead["domain"] == "sam", "value"].notna().all()
    assert lead.loc[lead["domain"] == "agw", "value"].isna().all()


def test_an_agent_that_gave_up_is_not_counted_as_robust():
    def success(training, lam, opponent):  # SAD agents fail against both opponents alike
        return 0.1 if lam > 0 else (0.9 if opponent == "static" else 0.5)

    result = analyze(_episodes(success), _suite(lambda lam: 0.9 - 0.5 * lam))
    assert not any(c.supported for c in result["claims"])
    assert "success 0.10" in result["claims"][-1].evidence
