"""Reference values for amrlab's planner comparisons (Welch's t, Mann-Whitney U, Cohen's d,
Cliff's delta), computed with SciPy and NumPy on fixed samples. Run it to remake
scipy.json: `python3 tests/data/stats/make.py > tests/data/stats/scipy.json`. The test that
reads it (experiment::metrics::compare) needs no Python."""
import json

import numpy as np
import scipy
from scipy import stats

rng = np.random.default_rng(20261221)
cases = [
    # Small samples without ties: the exact distribution of U.
    ("small_exact", [1.1, 2.3, 0.7, 4.2, 3.3], [2.9, 5.1, 4.4, 6.0, 3.8, 5.5]),
    ("tiny", [0.5, 1.5], [2.5, 3.5, 4.5]),
    # Ties: the normal approximation with the tie correction.
    ("ties", [3, 3, 4, 5, 5, 5, 6, 7, 7, 8], [4, 4, 5, 6, 6, 7, 8, 8, 9, 9, 9]),
    ("rates", [1, 1, 0, 1, 1, 1, 0, 1, 1, 1], [1, 1, 1, 1, 1, 1, 1, 1, 1, 0]),
    # Larger samples of planning-like values: asymptotic.
    ("path_lengths", list(rng.normal(34.0, 1.5, 30)), list(rng.normal(28.14, 0.4, 30))),
    ("times", list(rng.lognormal(-4.6, 0.3, 25)), list(rng.lognormal(-10.3, 0.2, 12))),
    ("unequal", list(rng.normal(5.0, 3.0, 9)), list(rng.normal(4.0, 0.5, 40))),
    # One sample of at most 8 values, no ties: exact again.
    ("one_small", list(rng.normal(1.0, 1.0, 6)), list(rng.normal(0.0, 1.0, 30))),
]

out = []
for name, x, y in cases:
    x, y = np.asarray(x, float), np.asarray(y, float)
    t = stats.ttest_ind(x, y, equal_var=False)
    u = stats.mannwhitneyu(x, y, alternative="two-sided")
    nx, ny = len(x), len(y)
    pooled = np.sqrt(((nx - 1) * x.var(ddof=1) + (ny - 1) * y.var(ddof=1)) / (nx + ny - 2))
    d = (x.mean() - y.mean()) / pooled
    diff = np.sign(x[:, None] - y[None, :])
    out.append(
        {
            "name": name,
            "x": x.tolist(),
            "y": y.tolist(),
            "welch_t": float(t.statistic),
            "welch_df": float(t.df),
            "welch_p": float(t.pvalue),
            "mann_whitney_u": float(u.statistic),
            "mann_whitney_p": float(u.pvalue),
            "cohens_d": float(d),
            "cliffs_delta": float(diff.mean()),
        }
    )
print(json.dumps({"scipy": scipy.__version__, "numpy": np.__version__, "cases": out}, indent=1))
