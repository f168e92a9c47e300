"""The ``poilc-rs`` command (also ``python -m poilc_rs``).

Subcommands:
    reproduce   rerun the paper's section 5 and write results.json, REPORT.md and figures
                (:mod:`poilc_rs.hssv.reproduce`).
    sweep       a robustness sweep of the vehicle over the eq. 65 box: table, summary, figure
                (:func:`poilc_rs.sweep`, :mod:`poilc_rs.hssv.robustness`).

``poilc-rs sweep`` runs every (law, perturbed vehicle, noise seed) combination (all cores, or a
Dask cluster with ``--dask``), with a progress bar per chunk, and writes to ``--out``:
``sweep.parquet`` (when pyarrow is installed, else ``sweep.npz``) — one row a run, see
:class:`poilc_rs.SweepResult` —, ``summary.json`` (the options, per-law success rates and error
quantiles, μ statistics, the wall time and the machine) and ``sweep.png`` (matplotlib
optional). Bad options end with exit status 2 and a message naming the option.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .hssv import reproduce, robustness, vehicle
from .hssv.experiments import ReproduceConfig
from .laws import AdaptiveWeightPOILC, GradientPOILC, NormOptimalILC, OwensFengPOILC
from .noise import GaussianNoise
from .sweeps import sweep
from .uncertainty import PERTURBATION_DOMAINS, box_vertices, grid, random_box

#: ``--preset all``: every preset of :data:`poilc_rs.hssv.PRESETS`.
ALL_PRESETS = "all"

#: Named bound triples (δ̄_a, δ̄_b, δ̄_c) of ``--bounds``: eqs. 66 and 67.
NAMED_BOUNDS = {"eq66": vehicle.UNCERTAINTY_BOUNDS_EQ66, "eq67": vehicle.UNCERTAINTY_BOUNDS_EQ67}

#: The laws of ``--laws`` by their command-line names, each a function of the weight w.
LAWS: dict[str, Callable[[float], Any]] = {
    "adaptive": lambda w: AdaptiveWeightPOILC(w=w),
    "owens-feng": lambda w: OwensFengPOILC(w=w),
    "gradient": lambda w: GradientPOILC(w=w),
    "noilc": lambda w: NormOptimalILC(w=w),
}


# --- argument types shared by the commands ---------------------------------------------------


def _integer(text: str, kind: str, low: int) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a {kind} integer, got {text!r}") from None
    if value < low:
        raise argparse.ArgumentTypeError(f"must be a {kind} integer, got {value}")
    return value


def positive_int(text: str) -> int:
    """An integer ≥ 1."""
    return _integer(text, "positive", 1)


def non_negative_int(text: str) -> int:
    """An integer ≥ 0."""
    return _integer(text, "non-negative", 0)


def bounds_triple(text: str) -> tuple[float, float, float]:
    """``eq66``, ``eq67`` or three numbers ``a,b,c`` ≥ 0: the box of eq. 65."""
    if text in NAMED_BOUNDS:
        return NAMED_BOUNDS[text]
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected eq66, eq67 or three numbers a,b,c; got {text!r}") from None
    if len(values) != 3 or not all(math.isfinite(v) and v >= 0 for v in values):
        raise argparse.ArgumentTypeError(f"expected three finite numbers >= 0, got {text!r}")
    return values


def law_names(text: str) -> list[str]:
    """A comma-separated list of names of :data:`LAWS`."""
    names = [t.strip() for t in text.split(",") if t.strip()]
    for name in names:
        if name not in LAWS:
            raise argparse.ArgumentTypeError(f"unknown law {name!r}; choose from {', '.join(LAWS)}")
    if not names:
        raise argparse.ArgumentTypeError("give at least one law")
    return names


# --- poilc-rs reproduce ----------------------------------------------------------------------


def add_reproduce_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``poilc-rs reproduce``."""
    parser.add_argument(
        "--out",
        type=Path,
        default=Path("reproduction"),
        metavar="DIR",
        help="output directory for results.json, REPORT.md and figures/ (default: %(default)s)",
    )
    parser.add_argument(
        "--preset",
        choices=(*vehicle.PRESETS, ALL_PRESETS),
        default=ALL_PRESETS,
        help="vehicle model preset (default: %(default)s)",
    )
    parser.add_argument(
        "--trials",
        type=positive_int,
        default=300,
        metavar="J",
        help="ILC trials per run (default: %(default)s, as in the paper)",
    )
    parser.add_argument(
        "--horizon",
        type=positive_int,
        default=5000,
        metavar="N",
        help="samples per trial, the lifted dimension (default: %(default)s = 5 s at 1 ms)",
    )
    parser.add_argument("--seed", type=non_negative_int, default=0, help="noise seed (default: %(default)s)")
    parser.add_argument("--no-figures", action="store_true", help="do not draw PNG figures (no matplotlib needed)")
    parser.add_argument(
        "--store-outputs", action="store_true", help="save every trial's output of Case 1 to outputs/case1-<preset>.npz"
    )
    parser.add_argument(
        "--box-samples",
        type=non_negative_int,
        default=0,
        metavar="M",
        help="random samples of the eq. 66/67 box the tracking study runs besides its 8 vertices "
        "(default: %(default)s; the full study: 1000)",
    )
    parser.add_argument("--no-progress", action="store_true", help="no progress bar (default: one on a terminal)")


def _check_writable(directory: Path) -> str | None:
    """None if ``directory`` can be created and written to, else the reason."""
    try:
        directory.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=directory, prefix=".poilc-rs-probe-"):
            pass
    except OSError as exc:
        return exc.strerror or str(exc)
    return None


def reproduce_command(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    """Run ``poilc-rs reproduce`` for parsed ``args``; bad options end via ``parser.error`` (2)."""
    reason = _check_writable(args.out)
    if reason is not None:
        parser.error(f"argument --out: cannot write to {str(args.out)!r}: {reason}")
    presets = vehicle.PRESETS if args.preset == ALL_PRESETS else (args.preset,)
    config = ReproduceConfig(
        out=args.out,
        presets=presets,
        trials=args.trials,
        horizon=args.horizon,
        seed=args.seed,
        figures=not args.no_figures,
        store_outputs=args.store_outputs,
        box_samples=args.box_samples,
    )
    try:
        results = reproduce.run(config, progress=False if args.no_progress else None)
    except ImportError as exc:
        print(f"poilc-rs reproduce: error: {exc}", file=sys.stderr)
        return 1
    _report_files(config.out, reproduce.files_written(results))
    return 0


def _report_files(out: Path, files: Sequence[str]) -> None:
    """Tell the user every file a command wrote (stderr, one a line)."""
    print(f"wrote {len(files)} files to {out}:", file=sys.stderr)
    for name in files:
        print(f"  {out / name}", file=sys.stderr)


# --- poilc-rs sweep --------------------------------------------------------------------------


def add_sweep_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``poilc-rs sweep``."""
    parser.add_argument(
        "--out", type=Path, default=Path("sweep"), metavar="DIR", help="output directory (default: %(default)s)"
    )
    parser.add_argument(
        "--preset", choices=vehicle.PRESETS, default="physical", help="vehicle model (default: %(default)s)"
    )
    parser.add_argument(
        "--bounds",
        type=bounds_triple,
        default=vehicle.UNCERTAINTY_BOUNDS_EQ66,
        metavar="eq66|eq67|A,B,C",
        help="the box |δ_a| ≤ A, |δ_b| ≤ B, |δ_c| ≤ C of eq. 65 (default: eq66 = 0.21,0.13,0.11)",
    )
    parser.add_argument(
        "--sample",
        choices=("random", "grid", "vertices"),
        default="random",
        help="how to sample the box (default: %(default)s)",
    )
    parser.add_argument(
        "--count",
        type=positive_int,
        default=100,
        metavar="K",
        help="random: K samples; grid: K points per axis; vertices: ignored (default: %(default)s)",
    )
    parser.add_argument(
        "--sample-seed", type=non_negative_int, default=0, help="seed of --sample random (default: %(default)s)"
    )
    parser.add_argument(
        "--domain",
        choices=PERTURBATION_DOMAINS,
        default="continuous",
        help="perturb the continuous (then ZOH) or the discrete matrices (default: %(default)s)",
    )
    parser.add_argument(
        "--laws",
        type=law_names,
        default=["adaptive", "noilc"],
        metavar="L1,L2",
        help="laws among adaptive, owens-feng, gradient, noilc (default: adaptive,noilc)",
    )
    parser.add_argument("--w", type=float, default=1.0, help="the laws' weight w (default: %(default)s)")
    parser.add_argument(
        "--trials", type=positive_int, default=300, metavar="J", help="updates per run (default: %(default)s)"
    )
    parser.add_argument(
        "--horizon", type=positive_int, default=5000, metavar="N", help="samples per trial (default: %(default)s)"
    )
    parser.add_argument(
        "--noise-variance",
        type=float,
        default=0.0,
        help="Gaussian measurement noise variance, 0 for none (Case 3: 0.005; default: %(default)s)",
    )
    parser.add_argument(
        "--seeds",
        type=positive_int,
        default=1,
        metavar="S",
        help="noise seeds 0 … S−1 per (law, perturbation); needs --noise-variance > 0 (default: 1)",
    )
    parser.add_argument(
        "--rtol",
        type=float,
        default=1e-3,
        help="success: ‖E_j‖ ≤ rtol·‖E_0‖ (nominal) for some j; runs stop there (default: %(default)s)",
    )
    parser.add_argument(
        "--no-mu", action="store_true", help="skip μ of eq. 55 (23–36 ms a perturbation at N = 5000, HSSV)"
    )
    parser.add_argument("--threads", type=positive_int, default=None, help="Rust threads (default: all cores)")
    parser.add_argument(
        "--chunk-size",
        type=positive_int,
        default=None,
        help="rows per chunk (default: about rows/100, at least four batches a core: sweeps.default_chunk_size)",
    )
    parser.add_argument(
        "--dask",
        default=None,
        metavar="ADDRESS",
        help="run on a Dask scheduler at ADDRESS, or 'local' for a LocalCluster (needs the dask extra)",
    )
    parser.add_argument(
        "--format", choices=("auto", "parquet", "npz"), default="auto", help="table format (default: %(default)s)"
    )
    parser.add_argument("--no-figures", action="store_true", help="do not draw sweep.png (no matplotlib needed)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def _perturbations(args: argparse.Namespace) -> Any:
    if args.sample == "random":
        return random_box(args.bounds, args.count, args.sample_seed, domain=args.domain)
    if args.sample == "grid":
        return grid(args.bounds, args.count, domain=args.domain)
    return box_vertices(args.bounds, domain=args.domain)


def _client(address: str | None) -> Any:
    if address is None:
        return None
    from distributed import Client, LocalCluster

    if address == "local":
        return Client(
            LocalCluster(n_workers=os.cpu_count() or 1, threads_per_worker=1, processes=True, dashboard_address=None)
        )
    return Client(address)


def sweep_command(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    """Runs ``poilc-rs sweep`` for parsed ``args``."""
    try:
        args.out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        parser.error(f"argument --out: cannot create {str(args.out)!r}: {exc.strerror or exc}")
    if args.seeds > 1 and args.noise_variance <= 0:
        parser.error("argument --seeds: more than one seed needs --noise-variance > 0")
    if not (math.isfinite(args.rtol) and args.rtol > 0):
        parser.error("argument --rtol: must be > 0")
    if args.noise_variance < 0 or not math.isfinite(args.noise_variance):
        parser.error("argument --noise-variance: must be >= 0")
    model = vehicle.model(args.preset)
    times = vehicle.time_grid(args.horizon, vehicle.SAMPLING_TIME, model.relative_degree)
    reference = vehicle.pitch_rate_command(times)
    nominal_e0 = float(np.linalg.norm(reference - model.free_response(vehicle.INITIAL_STATE, args.horizon)))
    laws = [LAWS[name](args.w) for name in args.laws]
    perturbations = _perturbations(args)
    noise = GaussianNoise(args.noise_variance) if args.noise_variance > 0 else None
    client = _client(args.dask)
    started = time.perf_counter()
    try:
        result = sweep(
            model,
            reference,
            laws,
            perturbations,
            args.trials,
            x0=vehicle.INITIAL_STATE,
            noise=noise,
            seeds=tuple(range(args.seeds)),
            tol=args.rtol * nominal_e0,
            mu=not args.no_mu,
            continuous_model=vehicle.continuous_matrices(None, args.preset),
            threads=args.threads,
            chunk_size=args.chunk_size,
            progress=not args.no_progress,
            client=client,
        )
    finally:
        if client is not None:
            cluster = client.cluster if args.dask == "local" else None
            client.close()
            if cluster is not None:
                cluster.close()
    elapsed = time.perf_counter() - started
    fmt = None if args.format == "auto" else args.format
    table = result.save(args.out / "sweep", format=fmt)
    summary = robustness.summarise(result, args.laws, elapsed)
    summary["options"] = {
        "preset": args.preset,
        "bounds": list(args.bounds),
        "sample": args.sample,
        "count": args.count,
        "sample_seed": args.sample_seed,
        "domain": args.domain,
        "laws": args.laws,
        "w": args.w,
        "trials": args.trials,
        "horizon": args.horizon,
        "noise_variance": args.noise_variance,
        "seeds": args.seeds,
        "rtol": args.rtol,
        "tol": args.rtol * nominal_e0,
        "mu": not args.no_mu,
        "threads": args.threads,
        "dask": args.dask,
    }
    summary["machine"] = {"cores": os.cpu_count(), "platform": platform.platform(), "python": sys.version.split()[0]}
    summary["table"] = os.path.basename(table)
    if not args.no_figures:
        robustness.draw(result, args.laws, args.bounds, args.out / "sweep.png")
        summary["figure"] = "sweep.png"
    (args.out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    print(f"{len(result)} runs in {elapsed:.1f} s", file=sys.stderr)
    _report_files(args.out, [os.path.basename(table), "summary.json", *(["sweep.png"] if not args.no_figures else [])])
    return 0


# --- the parser ------------------------------------------------------------------------------


def build_parser() -> argparse.ArgumentParser:
    """The parser of ``poilc-rs`` with its two subcommands."""
    parser = argparse.ArgumentParser(
        prog="poilc-rs", description="Parameter-optimal iterative learning control on lifted linear systems."
    )
    from . import __version__

    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    subcommands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    commands = (
        (
            "reproduce",
            "rerun the paper's section 5 (supercavitating vehicle) and report which claims hold",
            "rerun the paper's section 5 and say which claims hold",
            add_reproduce_arguments,
            reproduce_command,
        ),
        (
            "sweep",
            "robustness sweep of the vehicle over the uncertainty box of eq. 65",
            "a robustness sweep of the HSSV case over the uncertainty box of eq. 65",
            add_sweep_arguments,
            sweep_command,
        ),
    )
    for name, help_text, description, add_arguments, handler in commands:
        subparser = subcommands.add_parser(name, help=help_text, description=description)
        add_arguments(subparser)
        subparser.set_defaults(handler=handler, subparser=subparser)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``poilc-rs`` console script; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    return int(args.handler(args, args.subparser))


__all__ = [
    "LAWS",
    "NAMED_BOUNDS",
    "bounds_triple",
    "build_parser",
    "law_names",
    "main",
    "non_negative_int",
    "positive_int",
]
