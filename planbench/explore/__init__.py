"""``planbench explore``: a store in a web browser, read-only, every path one click away, the view in the URL.

Framework: Dash with Plotly. Plotly figures are plain data that Dash serves live and ``Figure.to_html`` writes to a
static page with the same behaviour (legend toggles, hover, zoom), so the live app and the offline export share every
figure; Dash gives the URL-driven callbacks and sortable, filterable tables without hand-written JavaScript, and
serves its scripts from the installed package (nothing from a CDN). Both are maintained by Plotly with regular
releases. Modules: ``data`` (read-only store, paths on demand), ``state`` (URL), ``tables`` and ``figures``
(content), ``views`` (content per view), ``app`` (Dash), ``server`` (serving and stopping), ``export`` (static pages).
"""
from planbench.explore.data import ExploreData, ProblemRef, open_store
from planbench.explore.state import ViewState, parse

__all__ = ["ExploreData", "ProblemRef", "ViewState", "open_store", "parse"]
