"""The generic library: Tasks in :mod:`basic` (and the watchers), Blocks as YAML files here."""

from pathlib import Path

FOLDER = Path(__file__).resolve().parent
