"""Import heavy modules in the background while the main thread waits for worker processes.

Tuning spends its time waiting for rollouts in other processes; the tables and figures written
at the end need pandas and matplotlib, whose imports (about 0.25 s and 0.45 s here) would
otherwise follow the last rollout. A daemon thread imports them during the wait, so that the
imports at the end find them loaded. Start it only after worker processes have been forked:
forking while another thread holds import locks is unsafe.
"""

from __future__ import annotations

import importlib
import threading


def prefetch(*modules: str) -> threading.Thread:
    """Import ``modules`` on a daemon thread (errors are left for the real import to raise)."""

    def load() -> None:
        for name in modules:
            try:
                importlib.import_module(name)
            except Exception:  # noqa: BLE001 - the import where it is needed reports it
                return

    thread = threading.Thread(target=load, name="robotctl-prefetch", daemon=True)
    thread.start()
    return thread
