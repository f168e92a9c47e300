"""Side-by-side timings in one run: poilc_rs, the NumPy reference and SciPy's best pipeline.

    python benches/compare.py [--sizes 1000 5000 20000] [--json out.json] [--repeat 7]

Every row is the same work done three ways; the table prints medians and the ratios
(reference / poilc_rs, scipy / poilc_rs). These machines are noisy: compare ratios within one
run, not absolute times across runs. Rows that would not fit (dense at large N) are skipped.
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import time
from typing import Callable, Dict, List, Optional

import numpy as np

import poilc_rs
from poilc_rs import reference

try:
    import scipy.linalg
    import scipy.signal
except ImportError:  # pragma: no cover - the bench extra installs SciPy
    scipy = None


def median_time(fn: Callable[[], object], repeat: int, budget: float = 20.0) -> float:
    """Median wall time of ``fn`` over ``repeat`` runs (fewer if one run exceeds the budget)."""
    times: List[float] = []
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
        if sum(times) > budget:
            break
    return statistics.median(times)


def hssv_plant(variant: str = "paper-consistent") -> poilc_rs.StateSpace:
    """The HSSV (α, q) model of the notes' table, ZOH at 1 ms."""
    if variant == "paper-consistent":
        A = [[0.84546, 1.00776], [-195.340, -1.79393]]
        B = [[1.69092], [603.777]]
    else:
        A = [[-0.84546, 0.99224], [-195.340, -1.79393]]
        B = [[-1.69092], [603.777]]
    return poilc_rs.StateSpace.from_continuous(A, B, [[0.0, 1.0]], 0.0, dt=1e-3)


def rows_operators(n: int, repeat: int) -> List[Dict[str, object]]:
    plant = hssv_plant()
    g = plant.markov_parameters(n)
    u = np.sin(np.arange(n) * 1e-3)
    G = poilc_rs.LiftedOperator.from_plant(plant, n)
    rows = []
    row: Dict[str, object] = {"work": "G u", "N": n, "poilc_rs": median_time(lambda: G @ u, repeat)}
    if n <= 5000:
        Gref = reference.LiftedOperator.from_markov(g)
        row["reference"] = median_time(lambda: Gref @ u, repeat)
    if scipy is not None:
        num, den = scipy.signal.ss2tf(plant.A, plant.B, plant.C, plant.D)
        # y(l..) for zero initial state: the filter output shifted by the relative degree
        l = plant.relative_degree
        row["scipy (lfilter)"] = median_time(lambda: scipy.signal.lfilter(num[0], den, np.r_[u, np.zeros(l)])[l:], repeat)
        row["scipy (matmul_toeplitz)"] = median_time(
            lambda: scipy.linalg.matmul_toeplitz((g, np.r_[g[0], np.zeros(n - 1)]), u), repeat
        )
    rows.append(row)
    return rows


def print_table(rows: List[Dict[str, object]]) -> None:
    columns = sorted({k for r in rows for k in r} - {"work", "N"}, key=lambda c: (c != "poilc_rs", c))
    header = f"{'work':<34}{'N':>9}" + "".join(f"{c:>26}" for c in columns)
    print(header)
    for r in rows:
        base = r.get("poilc_rs")
        cells = []
        for c in columns:
            t = r.get(c)
            if t is None:
                cells.append(f"{'—':>26}")
            elif c == "poilc_rs" or not base:
                cells.append(f"{t * 1e3:>23.3f} ms")
            else:
                cells.append(f"{t * 1e3:>14.3f} ms ({t / base:>6.1f}×)")
        print(f"{r['work']:<34}{r['N']:>9}" + "".join(cells))


def main(argv: Optional[List[str]] = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--sizes", type=int, nargs="+", default=[1000, 5000, 20000, 100_000, 1_000_000])
    parser.add_argument("--repeat", type=int, default=7)
    parser.add_argument("--json", help="write the rows and the machine to this file")
    args = parser.parse_args(argv)
    rows: List[Dict[str, object]] = []
    for n in args.sizes:
        rows += rows_operators(n, args.repeat)
    print(f"machine: {platform.machine()} {platform.processor() or ''}, python {platform.python_version()}, numpy {np.__version__}")
    print_table(rows)
    if args.json:
        with open(args.json, "w") as fh:
            json.dump({"machine": platform.uname()._asdict(), "rows": rows}, fh, indent=2)


if __name__ == "__main__":
    main()
