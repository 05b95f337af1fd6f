"""Where the built-in robots and experiments live: ``mjcf/`` and ``configs/`` beside the package."""

from __future__ import annotations

from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
MJCF_DIR = ROOT / "mjcf"
"""Folder of the built-in models, one Menagerie-style folder each."""

CONFIGS_DIR = ROOT / "configs"
"""The built-in experiment specs and target files."""
