"""The paper's experiments: presets, pipelines and the claims they test."""

from __future__ import annotations

__all__: list[str] = []
