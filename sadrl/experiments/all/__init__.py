"""``sadrl reproduce all``: the grid world (paper path), Sharks and Minnows and the
opponents study in one invocation, every run trained once.

Each part is a reproduction of its own in a subfolder (``OUT/agw``, ``OUT/sam``,
``OUT/opponents``: its own ``reproduce.json``, report and figures; ``sadrl report
OUT/agw`` re-renders it), and the opponents study finds the other two's runs through
``OUT/opponents/agw`` and ``OUT/opponents/sam`` (links to them), so it trains only its
co-adaptive agents. ``OUT/report.md`` lists the parts with their wall times.
"""

from __future__ import annotations

import os
import shlex
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from sadrl.errors import OutputError
from sadrl.experiments.base import Experiment
from sadrl.experiments.presets import StudyPreset
from sadrl.report import machine_line, markdown_table
from sadrl.runtime.executors import Executor
from sadrl.runtime.storage import atomic_write_text, read_json

__all__ = ["EXPERIMENT", "PARTS", "PRESETS", "AllPreset"]

#: the parts, in the order they run (the opponents study reuses the first two)
PARTS: tuple[str, ...] = ("agw", "sam", "opponents")
#: the parts the opponents study reuses, linked into its folder
REUSED: tuple[str, ...] = ("agw", "sam")


@dataclass(frozen=True, kw_only=True)
class AllPreset(StudyPreset):
    """The preset of each part (by name)."""

    agw: str
    sam: str
    opponents: str

    def parts(self) -> dict[str, str]:
        """Part -> its preset name."""
        return {name: getattr(self, name) for name in PARTS}


PRESETS: dict[str, AllPreset] = {
    name: AllPreset(
        name=name, note=f"each part at its {name} preset", agw=name, sam=name, opponents=name
    )
    for name in ("smoke", "quick", "paper")
}


def _link(out: Path) -> None:
    """``OUT/opponents/<part>`` -> ``OUT/<part>`` for the reused parts."""
    folder = out / "opponents"
    folder.mkdir(parents=True, exist_ok=True)
    for name in REUSED:
        link = folder / name
        if link.is_symlink() or link.exists():
            if not (link.is_symlink() and link.resolve() == (out / name).resolve()):
                raise OutputError(f"{link} exists and is not a link to {out / name}")
            continue
        os.symlink(Path("..") / name, link, target_is_directory=True)


def _part_command(name: str, preset: str, out: Path) -> str:
    return shlex.join(["sadrl", "reproduce", name, "--preset", preset, "--out", str(out / name)])


def run(out: Path, preset: AllPreset, *, executor: Executor, progress: bool = True) -> int:
    """Reproduce every part that is not finished, in order."""
    from sadrl.reproduce import reproduce_part

    done = 0
    for name, part in preset.parts().items():
        if name == "opponents":
            _link(out)
        done += reproduce_part(
            name,
            part,
            out / name,
            executor=executor,
            progress=progress,
            command=_part_command(name, part, out),
        )
    return done


def missing(out: Path, preset: AllPreset) -> list[str]:
    """What each part still lacks, prefixed by the part."""
    from sadrl.reproduce import experiment

    result = []
    for name, part in preset.parts().items():
        exp = experiment(name)
        result += [f"{name}/{m}" for m in exp.missing(out / name, exp.presets[part])]
    return result


def write_report(out: Path, preset: AllPreset, seconds: float, command: str) -> Path:
    """``OUT/report.md``: each part's preset, wall time, load and report."""
    rows = []
    for name, part in preset.parts().items():
        meta = read_json(out / name / "reproduce.json")
        runs = meta["invocations"]
        rows.append(
            {
                "part": name,
                "preset": part,
                "wall time (min)": f"{sum(i['seconds'] for i in runs) / 60:.1f}",
                "highest load": f"{max((i.get('load_max') or 0) for i in runs):.1f}",
                "report": f"[{name}/report.md]({name}/report.md)",
            }
        )
    lines = [
        "# All three reproductions in one invocation",
        "",
        f"- Command: `{command}`",
        machine_line(out, seconds),
        "- The opponents study reuses the grid-world and SaM runs (`opponents/agw`, "
        "`opponents/sam` link to them): every run is trained once.",
        "",
        markdown_table(pd.DataFrame(rows)),
        "",
    ]
    path = out / "report.md"
    atomic_write_text(path, "\n".join(lines))
    return path


#: what ``sadrl reproduce all`` runs
EXPERIMENT = Experiment(PRESETS, run, missing, write_report)
