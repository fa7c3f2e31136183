"""Where the bundled data folders (``library/``, ``demos/``) are found."""

from __future__ import annotations

import os
import sys
from pathlib import Path


def data_dir(name: str, env: str) -> Path:
    """The bundled folder ``name``: ``$env`` if set, else the one beside the package in a
    source checkout or editable install, else ``<prefix>/share/sctlearn/<name>`` of a wheel
    install (the checkout path when neither exists, so errors name it)."""
    override = os.environ.get(env)
    if override:
        return Path(override)
    checkout = Path(__file__).resolve().parent.parent / name
    if checkout.is_dir():
        return checkout
    for prefix in (sys.prefix, sys.base_prefix):
        installed = Path(prefix) / "share" / "sctlearn" / name
        if installed.is_dir():
            return installed
    return checkout
