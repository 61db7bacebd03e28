"""Campaign commands of the CLI (run, results, report, export); filled in by the harness."""
from __future__ import annotations


def add_commands(sub) -> None:
    """Register the campaign sub-commands on the ``planbench`` parser."""
