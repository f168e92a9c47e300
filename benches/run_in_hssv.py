"""Where a run-in window changes the HSSV results (issue 15, item 5).

For both presets of :mod:`poilc_rs.hssv` (``physical``: minimum phase; ``paper-consistent``:
q/δ_c non-minimum phase, zero at +1.39 rad/s), the nominal plant, the command of eq. 63 over
N = 5000 samples, x0 = 0 and 300 updates: ‖E_300‖/‖E_0‖ over the command samples (eq. T1 of
``rust/trials.rs``) for norm-optimal ILC and gradient POILC, without and with run-ins of a few
hundred to a few thousand samples (``poilc_rs.with_run_in``; the error weight is 0 over the
run-in). Prints a Markdown table.

    PYTHONPATH=python python benches/run_in_hssv.py [--trials 300] [--run-ins 0,300,1000,2500]
"""

from __future__ import annotations

import argparse
import sys
import time

import poilc_rs
from poilc_rs import hssv


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=300)
    parser.add_argument("--horizon", type=int, default=5000)
    parser.add_argument("--run-ins", default="0,300,1000,2500")
    args = parser.parse_args()
    run_ins = [int(s) for s in args.run_ins.split(",")]
    n = args.horizon
    laws = {
        "NormOptimalILC(w=1e-4)": poilc_rs.NormOptimalILC(w=1e-4),
        "NormOptimalILC(w=1e-2)": poilc_rs.NormOptimalILC(w=1e-2),
        "NormOptimalILC(w=1)": poilc_rs.NormOptimalILC(w=1.0),
        "GradientPOILC(w=0)": poilc_rs.GradientPOILC(w=0.0),
    }
    print(f"| preset | law | {' | '.join(f'run-in {s}' if s else 'no run-in' for s in run_ins)} |")
    print(f"|---|---|{'---|' * len(run_ins)}")
    for preset in hssv.PRESETS:
        plant = hssv.model(preset)
        command = hssv.pitch_rate_command(hssv.time_grid(n, relative_degree=plant.relative_degree))
        for name, law in laws.items():
            cells = []
            for s in run_ins:
                reference = command if s == 0 else poilc_rs.with_run_in(command, s)
                start = time.perf_counter()
                h = poilc_rs.run_trials(plant, reference, law, args.trials)
                elapsed = time.perf_counter() - start
                ratio = h.error_norm[-1] / h.error_norm[0]
                cells.append(f"{ratio:.3g}" + ("" if h.stop_reason == "trials" else f" ({h.stop_reason})"))
                print(f"  {preset} {name} run-in {s}: {ratio:.4g} in {elapsed:.2f} s", flush=True, file=sys.stderr)
            print(f"| {preset} | {name} | {' | '.join(cells)} |", flush=True)


if __name__ == "__main__":
    main()
