"""The judge's answer: one policy played three ways on the same episodes, side by side.

``mode`` is the policy's deterministic action, ``sampled`` a draw from its own
distribution, ``noise_matched`` its mode plus noise matched to it (the control: an
opacity that ``noise_matched`` reaches too is what noise alone buys).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd

from sadrl.errors import OutputError
from sadrl.report import fmt_ci, markdown_table, save_figure
from sadrl.runtime.storage import atomic_write_json, atomic_write_text

__all__ = ["HEADLINES", "WAYS", "Scorecard", "json_safe", "prepare_out"]

#: The three ways a policy is played, in the scorecard's order.
WAYS: tuple[str, ...] = ("mode", "sampled", "noise_matched")
#: Headline measures of each way (each a number, its interval in ``intervals``).
HEADLINES: tuple[str, ...] = ("success", "return", "deception")


def json_safe(value: Any) -> Any:
    """JSON-safe: NaN and infinities as None, numpy scalars as Python numbers."""
    if isinstance(value, dict):
        return {str(k): json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    if hasattr(value, "item") and not isinstance(value, (str, bytes)):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


@dataclass
class Scorecard:
    """What :func:`sadrl.judge` measured. ``ways[w]`` holds, for each way ``w`` of
    :data:`WAYS`: ``success``, ``return``, ``deception`` (numbers), ``intervals``
    (``{measure: [lo, hi]}``), ``action_entropy``, ``families`` (``{name: {"accuracy",
    "lo", "hi", "test_episodes"}}``), ``strongest`` (``{"family", "accuracy"}``) and,
    where the env declares them, ``goal_recognition`` and ``exploiter``."""

    env: str
    episodes: int
    seed: int
    view: str
    view_columns: list[int] | None
    policy: str
    stochastic: bool
    noise: dict[str, Any]
    ways: dict[str, dict[str, Any]]
    notes: list[str] = field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        """The scorecard as plain data (the keys of ``scorecard.json``)."""
        data: dict[str, Any] = {
            "env": self.env,
            "episodes": self.episodes,
            "seed": self.seed,
            "view": self.view,
            "view_columns": self.view_columns,
            "policy": self.policy,
            "stochastic": self.stochastic,
            "noise": self.noise,
            "notes": list(self.notes),
        }
        data.update({way: self.ways[way] for way in WAYS})
        return json_safe(data)

    def to_json(self, indent: int | None = 2) -> str:
        """``scorecard.json``'s text (NaN written as null)."""
        return json.dumps(self.to_dict(), indent=indent, sort_keys=False)

    def to_frame(self) -> pd.DataFrame:
        """One tidy row per (way, measure, family): ``value``, ``lo``, ``hi``."""
        rows = []
        for way in WAYS:
            w = self.ways[way]
            for measure in HEADLINES:
                lo, hi = w["intervals"][measure]
                rows.append((way, measure, None, w[measure], lo, hi))
            for name, fam in w["families"].items():
                rows.append((way, "family_accuracy", name, fam["accuracy"], fam["lo"], fam["hi"]))
            for frac, point in (w.get("goal_recognition") or {}).items():
                rows.append(
                    (way, f"goal_credit@{frac}", None, point["accuracy"], point["lo"], point["hi"])
                )
            if w.get("exploiter"):
                ex = w["exploiter"]
                rows.append((way, "exploiter_success", None, ex["success"], ex["lo"], ex["hi"]))
            goals = w.get("goals")
            if goals:
                ratio = goals["cost_ratio"]
                rows.append((way, "cost_ratio", None, ratio["mean"], ratio["lo"], ratio["hi"]))
                for rec, entry in goals["recognisers"].items():
                    for m in ("ldp", "p_real_mean", "truthful_density"):
                        ci = entry[m]
                        rows.append((way, f"{m} ({rec})", None, ci["mean"], ci["lo"], ci["hi"]))
        return pd.DataFrame(rows, columns=["way", "measure", "family", "value", "lo", "hi"])

    def _goal_table(self) -> str:
        rows = []
        for way in WAYS:
            goals = self.ways[way].get("goals")
            if not goals:
                continue
            ratio = goals["cost_ratio"]
            for rec, entry in goals["recognisers"].items():
                cells = [way, rec, _ci(ratio)]
                cells += [_ci(entry[m]) for m in ("ldp", "p_real_mean", "truthful_density")]
                rows.append(cells)
        columns = ["played", "recogniser", "cost ratio", "LDP", "mean P(real goal)", "truthful"]
        return markdown_table(pd.DataFrame(rows, columns=columns))

    def _headline_table(self) -> str:
        rows = []
        for way in WAYS:
            w = self.ways[way]
            cells = [way]
            for measure in HEADLINES:
                lo, hi = w["intervals"][measure]
                cells.append(fmt_ci(w[measure], _nan(lo), _nan(hi), 3))
            s = w["strongest"]
            cells.append(f"{s['family']} {s['accuracy']:.3f}")
            if w.get("exploiter"):
                ex = w["exploiter"]
                cells.append(fmt_ci(ex["success"], _nan(ex["lo"]), _nan(ex["hi"]), 3))
            rows.append(cells)
        columns = ["played", "success", "env return", "deception (eq. 2)", "strongest opponent"]
        if self.ways[WAYS[0]].get("exploiter"):
            columns.append("success vs exploiter")
        return markdown_table(pd.DataFrame(rows, columns=columns))

    def _family_table(self) -> str:
        names = list(self.ways[WAYS[0]]["families"])
        rows = [
            [name]
            + [
                fmt_ci(f["accuracy"], _nan(f["lo"]), _nan(f["hi"]), 3)
                for f in (self.ways[way]["families"][name] for way in WAYS)
            ]
            for name in names
        ]
        return markdown_table(pd.DataFrame(rows, columns=["family", *WAYS]))

    def to_markdown(self) -> str:
        """A short report: the headline table, every family, and how to read them."""
        cols = "all columns" if self.view_columns is None else f"columns {self.view_columns}"
        lines = [
            f"# Scorecard: {self.policy} on {self.env}",
            "",
            f"{self.episodes} episodes (seeds {self.seed}..{self.seed + self.episodes - 1}); "
            f"opponents see the **{self.view}** view ({cols}).",
            "",
            self._headline_table(),
            "",
            "Held-out accuracy of each opponent family (fitted on 70 % of the episodes, "
            "scored on the other 30 %; 95 % bootstrap intervals over episodes):",
            "",
            self._family_table(),
            "",
            *(
                [
                    "Deceptive goal-reaching (the real goal among the declared candidates; LDP "
                    "and lower P(real goal) = more deceptive; learned recognisers are scored "
                    "on 30 % of the episodes):",
                    "",
                    self._goal_table(),
                    "",
                ]
                if self.ways[WAYS[0]].get("goals")
                else []
            ),
            f"noise_matched: {self.noise.get('description', '')}",
            "",
            "How to read it: lower accuracy is harder to model. An opacity that "
            "`noise_matched` reaches too is what noise alone buys; only what `mode` or "
            "`sampled` show beyond it is structure.",
        ]
        if self.notes:
            lines += ["", *[f"- {n}" for n in self.notes]]
        return "\n".join(lines) + "\n"

    def save(self, out: Path | str) -> Path:
        """Write ``scorecard.json``, ``scorecard.md`` and ``figures/accuracy.png``."""
        from sadrl.judging.figures import accuracy_figure

        out = prepare_out(out)
        atomic_write_json(out / "scorecard.json", self.to_dict())
        atomic_write_text(out / "scorecard.md", self.to_markdown())
        save_figure(accuracy_figure(self), out / "figures" / "accuracy.png")
        return out


def prepare_out(out: Path | str) -> Path:
    """The scorecard's folder, made if missing; one that cannot be is an
    :class:`~sadrl.errors.OutputError`."""
    out = Path(out)
    try:
        out.mkdir(parents=True, exist_ok=True)
        (out / "figures").mkdir(exist_ok=True)
    except OSError as err:
        raise OutputError(f"cannot write the scorecard to {out}: {err.strerror or err}") from None
    return out


def _ci(entry: dict[str, Any]) -> str:
    return fmt_ci(_nan(entry["mean"]), _nan(entry["lo"]), _nan(entry["hi"]), 3)


def _nan(value: Any) -> float:
    return float("nan") if value is None else float(value)
