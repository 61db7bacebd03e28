"""Issue 12's figures on map_base_40 (corner cut, (0,0)->(39,39), 30 seeds): nf-aco with and without extended ants
and negative feedback (Mann-Whitney U), Eq. 6 isolation (u_mode) and deadlock rates. Needs ../shared/maps/iqaco."""
from __future__ import annotations

import pathlib
import sys

import numpy as np
from scipy.stats import mannwhitneyu

from planbench import Problem, read_map, registry

MAPS = pathlib.Path(__file__).resolve().parents[1].parent / "shared" / "maps" / "iqaco"


def runs(problem: Problem, name: str, **params) -> tuple[np.ndarray, float]:
    """Lengths over seeds 0-29 (inf = no path) and the mean deadlock rate."""
    planner = registry().planner(name).configure(params)
    out, dead = [], []
    for seed in range(30):
        r = planner.plan(problem, seed=seed)
        out.append(r.path.length if r.path is not None else np.inf)
        dead.append(r.info["deadlock_rate"])
    return np.array(out), float(np.mean(dead))


def line(label: str, lengths: np.ndarray, dead: float) -> str:
    ok = np.isfinite(lengths)
    return f"{label:<42} mean {lengths[ok].mean():7.2f}  sd {lengths[ok].std(ddof=1):6.2f}  solved {ok.sum():2d}/30  deadlocks {dead:.3f}"


def main() -> None:
    if not MAPS.is_dir():
        sys.exit(f"skipped: {MAPS} is absent")
    grid = read_map(MAPS / "map_base_40.txt", registry().formats, diagonal="cut")
    p = Problem(grid, (0, 0), (39, 39))
    full, d_full = runs(p, "nf-aco")
    no_ext, d_no_ext = runs(p, "nf-aco", extended_fraction=0.0)
    no_nf, d_no_nf = runs(p, "nf-aco", extended_fraction=0.0, sigma=0.0)
    print(line("nf-aco (defaults)", full, d_full))
    print(line("nf-aco extended_fraction=0", no_ext, d_no_ext))
    print(line("nf-aco extended_fraction=0, sigma=0", no_nf, d_no_nf))
    print(f"extended ants: Mann-Whitney U one-sided p = {mannwhitneyu(full, no_ext, alternative='less').pvalue:.2g}")
    print(f"negative feedback: Mann-Whitney U one-sided p = {mannwhitneyu(no_ext, no_nf, alternative='less').pvalue:.2g}")
    for name in ("aco", "aco3", "aco4", "nms-eaco"):
        a, da = runs(p, name)
        b, db = runs(p, name, u_mode="factor")
        same = "identical" if np.array_equal(a, b) else "differ"
        print(line(f"{name} (u_mode exponent)", a, da) + f"   u_mode=factor: mean {b[np.isfinite(b)].mean():.2f} ({same})")


if __name__ == "__main__":
    main()
