"""Reports: paper-shaped tables, statistics and figures from a result store."""
from planbench.report.build import build_report

__all__ = ["build_report"]
