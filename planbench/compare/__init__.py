"""`planbench compare`: paired, per-problem comparison of two stores (base, new) or two entries of one store.

matching (entries, problems, seeds; final-path values), stats (signed-rank test, Hodges-Lehmann shift, McNemar
mid-p), verdicts (Holm-corrected verdicts per metric), output (terminal, CSV, Markdown), report (a report's
"since base" section)."""
