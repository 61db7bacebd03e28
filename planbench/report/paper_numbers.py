"""The NMS-EACO paper's published numbers (Tables 3, 6-9), to print beside ours."""
from __future__ import annotations

# Table 3 (ablation, 40x40, 10 runs): best, mean, turns, mean convergence generation.
TABLE3 = {
    "ACO": (78.43, 88.44, 51, 41),
    "ACO1": (62.08, 66.04, 23, 34),
    "ACO2": (70.67, 79.22, 39, 33),
    "ACO3": (69.5, 73.53, 37, 38),
    "ACO4": (65.01, 67.59, 17, 36),
}
TABLE3_COLUMNS = ("best_length", "mean_length", "mean_turns", "mean_convergence_generation")

# Tables 6-8 (30 runs): best, mean, mean turns, mean convergence generation, std dev.
TABLES_6_8 = {
    "Map-1": {
        "Alg.1": (49.94, 56.52, 32.27, 29.03, 4.11),
        "Alg.2": (44.52, 45.02, 23.00, 21.00, 0.74),
        "Alg.3": (47.70, 48.39, 16.53, 34.50, 0.67),
        "Alg.4": (43.94, 45.11, 18.50, 25.30, 0.93),
        "Alg.5": (43.94, 44.46, 16.87, 17.53, 0.63),
    },
    "Map-2": {
        "Alg.1": (78.67, 86.81, 50.93, 35.36, 11.16),
        "Alg.2": (58.66, 60.85, 20.40, 23.63, 1.92),
        "Alg.3": (61.01, 64.77, 17.33, 27.36, 2.24),
        "Alg.4": (58.66, 61.10, 21.53, 21.53, 1.54),
        "Alg.5": (58.66, 59.98, 12.50, 19.40, 1.00),
    },
    "Map-3": {
        "Alg.1": (88.81, 106.85, 64.50, 38.83, 11.26),
        "Alg.2": (75.39, 77.58, 30.36, 29.20, 1.29),
        "Alg.3": (75.44, 77.70, 22.43, 26.30, 1.74),
        "Alg.4": (73.98, 76.81, 19.50, 26.33, 1.88),
        "Alg.5": (73.39, 74.01, 13.33, 20.46, 0.61),
    },
}
TABLES_6_8_COLUMNS = ("best_length", "mean_length", "mean_turns", "mean_convergence_generation", "std_length")
TABLE_OF_MAP = {"Map-1": "Table 6", "Map-2": "Table 7", "Map-3": "Table 8"}

# Table 9: mean over the three maps of (Alg.4 - Alg.5) in the five metrics, as printed. Checked against the paper's
# own Tables 6-8 (table9_from_tables_6_8): mean, turns, convergence and std agree (1.52, 5.61, 5.26, 0.70); the best
# length does not (0.20), because Table 8 prints Alg.5's best as 73.39 where the text beside it says 73.89, which
# gives 0.03. The transcription here is the paper's; the disagreement is the paper's own.
TABLE9 = (0.02, 1.53, 5.61, 5.25, 0.70)
TABLE8_ALG5_BEST_IN_TEXT = 73.89


def table9_from_tables_6_8() -> tuple[float, ...]:
    """Table 9 recomputed from Tables 6-8 as printed: the mean over the maps of Alg.4 - Alg.5 per metric."""
    return tuple(sum(TABLES_6_8[m]["Alg.4"][k] - TABLES_6_8[m]["Alg.5"][k] for m in TABLES_6_8) / len(TABLES_6_8)
                 for k in range(len(TABLES_6_8_COLUMNS)))


def paper_key(label: str) -> str | None:
    """'Alg.5 NMS-EACO' -> 'Alg.5', 'ACO3' -> 'ACO3'; labels that the paper has no row for give None."""
    head = label.split()[0] if label else ""
    if head in TABLE3 or head.startswith("Alg."):
        return head
    return None
