//! Spectral bounds of the lifted plant G (eq. 14) that the paper's laws need:
//!
//! * S² = λ_max(GᵀG), the largest singular value of G squared (eq. 28);
//! * λ_max and λ_min of the symmetric Toeplitz matrix G + Gᵀ (for F_j of eq. 28, and for the
//!   sign-definiteness that decides whether the Owens–Feng POILC of eq. 25 reaches zero error).
//!
//! Each quantity comes as an estimate with a [`Bracket`] `[lower, upper]` that contains it.
//! The pieces, one module each, combined by [`spectral_bounds`]:
//!
//! * [`lanczos`]: Lanczos over the O(N) operator, three-term recurrence without a stored basis
//!   (O(N) memory at any N). Its extreme Ritz values are *inner* bounds (λ_min ≤ θ_min,
//!   θ_max ≤ λ_max up to rounding, see [`RITZ_ROUNDING_FACTOR`]).
//! * [`symbol`]: with ĝ(ω) = Σ_k g_k e^{−ikω} over the N Markov parameters in use, every
//!   eigenvalue of G + Gᵀ lies in [min 2 Re ĝ, max 2 Re ĝ] and σ_max(G) ≤ max |ĝ|, made
//!   rigorous on an FFT grid. Cheap at any N, loose on lightly damped plants.
//! * [`inertia`]: exact inertia counts. By Sylvester's law of inertia the number of negative
//!   LDLᵀ pivots of M − σI is the number of eigenvalues of M below σ. A count certifies
//!   definiteness (one count at σ = 0), turns a Ritz value into a bracket as tight as asked
//!   (one count just beyond it), and finds an extreme eigenvalue to any tolerance (counts split
//!   by the square-root law, then Laguerre's method on det(M − σI)) where Lanczos stalls. Two
//!   kinds ([`InertiaMethod`]):
//!   - **state space** ([`inertia::state_space`]), for a plant given by (A, B, C, D) with
//!     n ≤ 8 states: G + Gᵀ and [I G; Gᵀ γ²I] are semiseparable, their pivots come from an
//!     n×n Riccati-like recursion, O(N n³) a count. It brackets λ_min, λ_max *and* S² at any
//!     N, so Lanczos only supplies 20-step starting values;
//!   - **Levinson–Durbin** ([`inertia::levinson`]), for Markov parameters alone: G + Gᵀ − σI
//!     is symmetric Toeplitz, its pivots are the prediction errors; O(N²) a count, so run for
//!     N ≤ `inertia_max_dim`. S² is certified by the block (Whittle) Levinson count of the
//!     symmetric block Toeplitz K = [I G; Gᵀ γ²I] ordered per sample.
//!
//! **Several inputs and outputs, time-varying plants.** G is then N·p × N·m block
//! lower-triangular (time-major). S² = σ_max(G)² is defined for every G ([`s2_bounds`],
//! returning [`NormBounds`]); λ(G + Gᵀ) only for m = p ([`spectral_bounds`] refuses a non-square
//! G naming m and p, so [`SpectralBounds`] keeps plain brackets). Both kinds of count generalise:
//! the state-space recursion to p (G + Gᵀ) or p + m (K) scalar pivots a sample with per-sample
//! coefficients, Levinson to blocks (Whittle). No symbol is used for them: Lanczos starts from
//! the noise vector, the probes' floors are ±Σ‖g_k‖_F (≥ ‖G‖₂) for a time-invariant G and
//! absent for a time-varying one (the counts probe down until one finds no eigenvalue), and
//! without counts (Markov parameters, N > `inertia_max_dim`) Σ‖g_k‖_F is the outer side. A
//! time-varying G needs a realisation with at most [`MAX_COUNTED_ORDER`] states matrix-free.
//! * [`dense`]: faer's dense eigenvalues and singular values, kept for checks and small N.
//!
//! This module holds the types (brackets, options, the result), the step budgets and the
//! driver. The driver runs its independent parts side by side (`side_by_side`): S² beside
//! λ(G + Gᵀ), and within the latter the counts below λ_min beside those above λ_max
//! (`certify_extremes`, for one input and output and for the block path alike). Each part
//! has its own Lanczos run or counter, so the bits do not depend on the number of threads
//! (measured on the HSSV at N = 5000, two cores: 6.4 → 3.8 ms on the physical model,
//! 6.4 → 5.0 ms on the paper-consistent one, whose λ_min takes 20 counts in sequence after
//! its Lanczos run).

use crate::error::{ensure_finite, Error, Result};
use crate::lifted::{fast_even_len, LiftedOperator, LinearOperator};
use crate::plant::LiftedRealization;

pub mod dense;
pub mod inertia;
pub mod lanczos;
pub mod symbol;

pub use dense::{dense_norm_squared, dense_spectral_bounds};
pub use inertia::levinson::{
    toeplitz_inertia, toeplitz_min_eigenvalue, BlockToeplitzCount, BlockToeplitzMatrix, ToeplitzCount,
    BLOCK_LEVINSON_MAX_WIDTH,
};
pub use inertia::state_space::{block_norm_bound, CountedMatrix, StateSpaceCount, MAX_COUNTED_ORDER};
pub use inertia::{Inertia, InertiaCount};
pub use lanczos::{lanczos_extremes, start_vector, LanczosExtremes, RITZ_ROUNDING_FACTOR};
pub use symbol::{default_symbol_grid, symbol_bounds, SymbolBounds, STATE_SPACE_SYMBOL_GRID_MIN};

use inertia::certify_min_eigenvalue;
use inertia::state_space::{has_state_space_count, not_square};

/// `"auto"` uses the dense route up to this N (exact and fast there), matrix-free beyond.
pub const AUTO_DENSE_MAX_DIM: usize = 256;

/// Default largest N for which the O(N²) Levinson inertia counts are run (about 2N² flops a
/// count: 0.8 Gflop at this limit). Beyond it the outer bounds come from the symbol only.
pub const DEFAULT_INERTIA_MAX_DIM: usize = 20_000;

/// Default cap on Lanczos steps per run (each step applies G + Gᵀ or GᵀG, two operator
/// applications). With the symbol-frequency start vectors, λ_max and S² of the HSSV models
/// settle within 20 steps; an eigenvalue at the bottom of a tight cluster (the physical model's
/// λ_min) would need thousands, and is bracketed by inertia counts instead, or (beyond
/// `inertia_max_dim`) by the symbol. At N = 10⁶ a step costs about 10 ms.
pub const DEFAULT_MAX_ITERATIONS: usize = 400;

/// Default relative tolerance of the brackets (see [`SpectralOptions::tol`]).
pub const DEFAULT_TOL: f64 = 1e-10;

/// Without state-space counts, Lanczos on GᵀG runs at least min(2N + 10, S2_MIN_STEPS) steps
/// before its stagnation test may stop it: S² then has no inertia certificate, and a
/// near-degenerate top pair of singular values (gap ~1e−6 relative) could let the Ritz value
/// settle on the second one for a while. It starts
/// on the wave at the frequency of max |ĝ| ([`start_vector`]), where the top singular vectors
/// live; measured on both HSSV models at N = 5000: 14 digits within 20 steps.
pub const S2_MIN_STEPS: usize = 100;

/// With Levinson counts to follow, Lanczos on G + Gᵀ stops after max(this, N/8) steps (about
/// the cost of three counts) even if unsettled: an extreme eigenvalue at the bottom of a tight
/// cluster (the physical HSSV's λ_min, at ω = π) would take it thousands of steps, while the
/// counts bracket it from any Ritz value.
pub const CERTIFIED_LANCZOS_MIN_CAP: usize = 300;

/// With O(N) state-space counts to follow, each Lanczos run (on G + Gᵀ and on GᵀG) stops
/// after this many steps: a step (G v and Gᵀ v) costs about as much as a count, and past the
/// first steps a count narrows a bracket faster than Lanczos does (measured on the HSSV models:
/// 5–6 ms at N = 5000 with 20 steps, 6–8 ms with 30–70; 2.0 s at N = 10⁶ against 2.6 s with 40).
pub const STATE_SPACE_LANCZOS_STEPS: usize = 20;

/// A value with a bracket that contains the exact value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bracket {
    pub estimate: f64,
    pub lower: f64,
    pub upper: f64,
}

impl Bracket {
    /// Width `upper − lower`.
    pub fn width(&self) -> f64 {
        self.upper - self.lower
    }
    /// Whether `value` lies in `[lower, upper]`.
    pub fn contains(&self, value: f64) -> bool {
        self.lower <= value && value <= self.upper
    }
    /// The bracket of −x from that of x (λ_max of M is −λ_min of −M).
    pub fn negated(self) -> Bracket {
        Bracket { estimate: -self.estimate, lower: -self.upper, upper: -self.lower }
    }
}

/// Sign-definiteness of G + Gᵀ (the condition under eq. 25).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Definiteness {
    Positive,
    Negative,
    Indefinite,
    /// The brackets straddle zero and no inertia count was allowed.
    Undetermined,
}

impl Definiteness {
    /// The name used by the Python API.
    pub fn name(self) -> &'static str {
        match self {
            Definiteness::Positive => "positive",
            Definiteness::Negative => "negative",
            Definiteness::Indefinite => "indefinite",
            Definiteness::Undetermined => "undetermined",
        }
    }
}

/// How [`spectral_bounds`] computes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SpectralMethod {
    /// Dense for N ≤ [`AUTO_DENSE_MAX_DIM`], matrix-free beyond.
    Auto,
    /// faer dense eigenvalues of G + Gᵀ and singular values of G; N ≤ `DENSE_MAX_DIM`.
    Dense,
    /// Lanczos + symbol + inertia counts ([`InertiaMethod`]).
    MatrixFree,
}

/// Which inertia counts certified the matrix-free brackets.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum InertiaMethod {
    /// None: the brackets' outer sides are the symbol's (N > `inertia_max_dim` without a
    /// realisation), or the bounds are dense.
    None,
    /// Levinson–Durbin on the Markov parameters, O(N²) a count ([`inertia::levinson`]): λ_min and
    /// λ_max of G + Gᵀ, and S² by the block count of [I G; Gᵀ γ²I].
    Levinson,
    /// The Riccati-like LDLᵀ recursion on the state-space realisation, O(N n³) a count
    /// ([`inertia::state_space`]): λ_min, λ_max of G + Gᵀ and S², at any N.
    StateSpace,
}

impl InertiaMethod {
    /// The name used by the Python API.
    pub fn name(self) -> &'static str {
        match self {
            InertiaMethod::None => "none",
            InertiaMethod::Levinson => "levinson",
            InertiaMethod::StateSpace => "state-space",
        }
    }
}

impl SpectralMethod {
    /// Parses `"auto"`, `"dense"`, `"matrix-free"`.
    pub fn parse(name: &str) -> Result<Self> {
        match name {
            "auto" => Ok(SpectralMethod::Auto),
            "dense" => Ok(SpectralMethod::Dense),
            "matrix-free" => Ok(SpectralMethod::MatrixFree),
            other => Err(Error::argument(
                "method",
                format!("unknown method {other:?}; expected \"auto\", \"dense\" or \"matrix-free\""),
            )),
        }
    }
    /// The name used by the Python API.
    pub fn name(self) -> &'static str {
        match self {
            SpectralMethod::Auto => "auto",
            SpectralMethod::Dense => "dense",
            SpectralMethod::MatrixFree => "matrix-free",
        }
    }
}

/// Options of [`spectral_bounds`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpectralOptions {
    pub method: SpectralMethod,
    /// Relative tolerance: a bracket certified by inertia counts is at most
    /// `tol · max(|value|, 1e-6 · ρ)` wide, ρ the spectral radius of G + Gᵀ (plus the rounding
    /// allowance of [`inertia::COUNT_ROUNDING_FACTOR`]); Lanczos stops when
    /// its extreme Ritz values move less than a hundredth of that over 10 steps.
    pub tol: f64,
    /// Cap on Lanczos steps per run.
    pub max_iterations: usize,
    /// Largest N for the O(N²) Levinson counts (operators without a realisation, or with more
    /// than [`MAX_COUNTED_ORDER`] states). The O(N) state-space
    /// counts run at any N.
    pub inertia_max_dim: usize,
    /// FFT grid size for the symbol; `None` chooses by [`default_symbol_grid`].
    pub symbol_grid: Option<usize>,
}

impl Default for SpectralOptions {
    fn default() -> Self {
        SpectralOptions {
            method: SpectralMethod::Auto,
            tol: DEFAULT_TOL,
            max_iterations: DEFAULT_MAX_ITERATIONS,
            inertia_max_dim: DEFAULT_INERTIA_MAX_DIM,
            symbol_grid: None,
        }
    }
}

impl SpectralOptions {
    /// Checks the options for an operator of dimension `n`: `tol` in (0, 1), `max_iterations`
    /// positive and a given `symbol_grid` even and ≥ N — whatever the method, so that a bad
    /// value is never silently ignored. The one place these rules are written.
    pub fn check(&self, n: usize) -> Result<()> {
        if !(self.tol.is_finite() && self.tol > 0.0 && self.tol < 1.0) {
            return Err(Error::argument("tol", format!("must be in (0, 1), got {}", self.tol)));
        }
        if self.max_iterations == 0 {
            return Err(Error::argument("max_iterations", "must be positive"));
        }
        match self.symbol_grid {
            Some(grid) if grid < n || grid % 2 == 1 => {
                Err(Error::argument("symbol_grid", format!("must be even and at least N = {n}, got {grid}")))
            }
            _ => Ok(()),
        }
    }

    /// The method used for an operator of dimension `n`: `Auto` is dense for
    /// N ≤ [`AUTO_DENSE_MAX_DIM`], matrix-free beyond (never `Auto`).
    pub fn method_for(&self, n: usize) -> SpectralMethod {
        match self.method {
            SpectralMethod::Auto if n <= AUTO_DENSE_MAX_DIM => SpectralMethod::Dense,
            SpectralMethod::Auto => SpectralMethod::MatrixFree,
            m => m,
        }
    }
}

/// The result of [`spectral_bounds`].
#[derive(Debug, Clone, PartialEq)]
pub struct SpectralBounds {
    /// S² = σ_max(G)² = λ_max(GᵀG) (eq. 28).
    pub s2: Bracket,
    /// λ_max(G + Gᵀ).
    pub lambda_max: Bracket,
    /// λ_min(G + Gᵀ).
    pub lambda_min: Bracket,
    pub definiteness: Definiteness,
    /// The method actually used (never `Auto`).
    pub method: SpectralMethod,
    /// Applications of G or Gᵀ (Lanczos on G + Gᵀ and on GᵀG: two per step).
    pub operator_applications: usize,
    /// Which counts certified the brackets.
    pub inertia: InertiaMethod,
    /// Inertia counts run (and Laguerre sweeps, which cost about three Levinson counts).
    pub inertia_counts: usize,
    /// Number of negative eigenvalues of G + Gᵀ when it was counted (at σ = [`Self::zero_shift`]).
    pub negative_eigenvalues: Option<usize>,
    /// The shift of that count: 0, or 0 nudged down after a near-zero pivot.
    pub zero_shift: f64,
}

// ---------------------------------------------------------------------------------------------
// The driver.

fn check_markov(g: &[f64]) -> Result<()> {
    if g.is_empty() {
        return Err(Error::argument("G", "is empty (N = 0)"));
    }
    ensure_finite("G", g)?;
    if g.iter().all(|&v| v == 0.0) {
        return Err(Error::argument(
            "G",
            "is the zero operator: S² = λ(G + Gᵀ) = 0, so F_j of eq. 28 would be 0, which the \
             law excludes",
        ));
    }
    Ok(())
}

/// First column of G + Gᵀ: 2g_l, g_{l+1}, ….
fn symmetric_part_column(g: &[f64]) -> Vec<f64> {
    let mut t = g.to_vec();
    t[0] *= 2.0;
    t
}

fn definiteness_from(lambda_min: &Bracket, lambda_max: &Bracket) -> Definiteness {
    if lambda_min.lower > 0.0 {
        Definiteness::Positive
    } else if lambda_max.upper < 0.0 {
        Definiteness::Negative
    } else if lambda_min.upper < 0.0 && lambda_max.lower > 0.0 {
        Definiteness::Indefinite
    } else {
        Definiteness::Undetermined
    }
}

/// `(a(), b())`, with `b` on a scoped thread of its own when the core may use more than one
/// (`rayon::current_num_threads`, so `RAYON_NUM_THREADS=1` runs them in turn). The same bits
/// either way, since neither sees the other. Not `rayon::join`: measured on this project's
/// 2-core VM, the pool's second worker, asleep after the single-threaded trials of the paper
/// case (6 ms), joined about 2 ms late, and the bounds at N = 5000 took 5.9 ms instead of 3.9;
/// an OS thread starts within about 50 µs.
fn side_by_side<RA, RB: Send>(a: impl FnOnce() -> RA, b: impl FnOnce() -> RB + Send) -> (RA, RB) {
    if rayon::current_num_threads() < 2 {
        let first = a();
        return (first, b());
    }
    std::thread::scope(|scope| {
        let second = scope.spawn(b);
        let first = a();
        (first, second.join().unwrap_or_else(|panic| std::panic::resume_unwind(panic)))
    })
}

/// S² = λ_max(GᵀG) by Lanczos on GᵀG (inner bound, the estimate) and the symbol (outer).
/// `min_steps`: see [`S2_MIN_STEPS`] (0 when counts will certify the result).
fn s2_from_symbol(
    op: &dyn LinearOperator,
    symbol: &SymbolBounds,
    options: &SpectralOptions,
    min_steps: usize,
) -> Result<(Bracket, usize)> {
    let n = op.cols();
    let mut applications = 0usize;
    let mut gx = vec![0.0; n];
    let upper = symbol.sigma_upper.powi(2);
    let gram = lanczos_extremes(
        n,
        &start_vector(n, &[symbol.omega_abs_max]),
        &mut |x, y| {
            op.apply(x, &mut gx);
            op.apply_transpose(&gx, y);
            applications += 2;
        },
        options.max_iterations,
        0.01 * options.tol * upper,
        false,
        (2 * n + 10).min(min_steps),
    )?;
    let ritz = gram.max.max(0.0);
    let margin = RITZ_ROUNDING_FACTOR * f64::EPSILON * (n as f64).sqrt() * ritz;
    Ok((Bracket { estimate: ritz, lower: (ritz - margin).max(0.0), upper: upper.max(ritz) }, applications))
}

/// ‖G‖² = S² = σ_max(G)² of a lower-triangular Toeplitz operator with first column `g`:
/// dense (faer singular values) or matrix-free (Lanczos on GᵀG, symbol upper bound), by
/// `options.method` (`Auto`: dense for N ≤ [`AUTO_DENSE_MAX_DIM`]). Returns the bracket and the
/// number of operator applications.
pub fn norm_squared_bounds(op: &dyn LinearOperator, g: &[f64], options: &SpectralOptions) -> Result<(Bracket, usize)> {
    if g.is_empty() {
        return Err(Error::argument("G", "is empty (N = 0)"));
    }
    ensure_finite("G", g)?;
    let n = g.len();
    options.check(n)?;
    if options.method_for(n) == SpectralMethod::Dense {
        return Ok((dense::dense_norm_squared(g)?, 0));
    }
    let grid = options.symbol_grid.unwrap_or_else(|| default_symbol_grid(g));
    let symbol = symbol_bounds(g, grid)?;
    s2_from_symbol(op, &symbol, options, S2_MIN_STEPS)
}

/// The choices [`spectral_bounds_of`] makes before any product: the count it can run, the
/// symbol (which aims the start vectors and floors the probes) and the Lanczos budget.
struct MatrixFreeSetup<'a> {
    realization: Option<&'a LiftedRealization>,
    inertia: InertiaMethod,
    symbol: SymbolBounds,
    sym_steps: usize,
    watch_min: bool,
}

impl<'a> MatrixFreeSetup<'a> {
    fn new(g: &[f64], realization: Option<&'a LiftedRealization>, options: &SpectralOptions) -> Result<Self> {
        let n = g.len();
        let realization = realization.filter(|r| has_state_space_count(r));
        let inertia = if realization.is_some() {
            InertiaMethod::StateSpace
        } else if n <= options.inertia_max_dim {
            InertiaMethod::Levinson
        } else {
            InertiaMethod::None
        };
        let grid = match (options.symbol_grid, inertia) {
            (Some(m), _) => m,
            // Counts bracket every quantity: the symbol only aims the start vectors (a grid step
            // of π/N resolves the frequencies of the extreme eigenvectors) and floors the probes.
            (None, InertiaMethod::StateSpace) => fast_even_len((2 * n).max(STATE_SPACE_SYMBOL_GRID_MIN)),
            (None, _) => default_symbol_grid(g),
        };
        let symbol = symbol_bounds(g, grid)?;
        let (sym_steps, watch_min) = match inertia {
            InertiaMethod::StateSpace => (options.max_iterations.min(STATE_SPACE_LANCZOS_STEPS), false),
            InertiaMethod::Levinson => (options.max_iterations.min(CERTIFIED_LANCZOS_MIN_CAP.max(n / 8)), true),
            InertiaMethod::None => (options.max_iterations, true),
        };
        Ok(MatrixFreeSetup { realization, inertia, symbol, sym_steps, watch_min })
    }

    /// S² with its bracket: Lanczos on GᵀG, certified from above by the count of −GᵀG when
    /// there is one. Returns (S², operator applications, counts).
    fn certified_s2(
        &self,
        op: &dyn LinearOperator,
        g: &[f64],
        options: &SpectralOptions,
    ) -> Result<(Bracket, usize, usize)> {
        let n = g.len();
        let inertia = self.inertia;
        let s2_min_steps = if inertia == InertiaMethod::StateSpace { 0 } else { S2_MIN_STEPS };
        // With state-space counts to follow, Lanczos on GᵀG gets the same short budget.
        let gram_options = match inertia {
            InertiaMethod::StateSpace => SpectralOptions { max_iterations: self.sym_steps, ..*options },
            _ => *options,
        };
        let (mut s2, applications) = s2_from_symbol(op, &self.symbol, &gram_options, s2_min_steps)?;
        let mut counts = 0usize;
        let gram: Option<Box<dyn InertiaCount>> = match (inertia, self.realization) {
            (InertiaMethod::StateSpace, Some(r)) => {
                Some(Box::new(StateSpaceCount::new(r, g, CountedMatrix::NegatedGram)?))
            }
            (InertiaMethod::Levinson, _) if block_levinson_within(n, 2, options.inertia_max_dim) => {
                Some(Box::new(BlockToeplitzCount::new(g, 1, 1, BlockToeplitzMatrix::Gram)?))
            }
            _ => None,
        };
        if let Some(mut gram) = gram {
            // S² certified from above: λ_min(−GᵀG) = −S², from the Ritz value −θ (the state-space
            // count of K, or the block Levinson count of K for Markov parameters alone).
            let gram = gram.as_mut();
            let margin = s2.estimate - s2.lower;
            let floor = -s2.upper;
            let (tol, radius) = (options.tol * s2.estimate, s2.estimate);
            s2 = certify_min_eigenvalue(gram, -s2.estimate, margin, floor, tol, radius, &mut counts)?.negated();
            s2.lower = s2.lower.max(0.0);
        }
        Ok((s2, applications, counts))
    }

    /// λ_min and λ_max of G + Gᵀ with their brackets, the operator applications and the counts
    /// run: Lanczos on G + Gᵀ for the Ritz values, then the counts below λ_min and above λ_max
    /// (side by side, each its own counter), and one at σ = 0 when those two leave the sign
    /// open. Without counts the outer sides are the symbol's.
    fn certified_symmetric(
        &self,
        op: &dyn LinearOperator,
        g: &[f64],
        options: &SpectralOptions,
    ) -> Result<(SymmetricBounds, usize, usize)> {
        let n = g.len();
        let symbol = &self.symbol;
        let mut applications = 0usize;
        let mut tmp = vec![0.0; n];
        let radius_guess = symbol.lambda_lower.abs().max(symbol.lambda_upper.abs());
        let sym = lanczos_extremes(
            n,
            &start_vector(n, &[symbol.omega_real_min, symbol.omega_real_max]),
            &mut |x, y| {
                op.apply(x, y);
                op.apply_transpose(x, &mut tmp);
                y.iter_mut().zip(&tmp).for_each(|(a, b)| *a += b);
                applications += 2;
            },
            self.sym_steps,
            0.01 * options.tol * radius_guess,
            self.watch_min,
            0,
        )?;
        let counters: Option<SymmetricCounts> = match (self.inertia, self.realization) {
            (InertiaMethod::StateSpace, Some(r)) => {
                let below = StateSpaceCount::new(r, g, CountedMatrix::SymmetricPart)?;
                let above = StateSpaceCount::new(r, g, CountedMatrix::NegatedSymmetricPart)?;
                Some((Box::new(below), Box::new(above)))
            }
            (InertiaMethod::Levinson, _) => {
                let t = symmetric_part_column(g);
                let neg_t: Vec<f64> = t.iter().map(|v| -v).collect();
                Some((Box::new(ToeplitzCount::new(&t)?), Box::new(ToeplitzCount::new(&neg_t)?)))
            }
            _ => None,
        };
        let floors = (symbol.lambda_lower, symbol.lambda_upper);
        let (bounds, counts) = certify_extremes(counters, &sym, floors, options.tol, n)?;
        Ok((bounds, applications, counts))
    }
}

/// λ_min and λ_max of a symmetric n×n M (G + Gᵀ) from Lanczos' extreme Ritz values `ritz` and
/// rigorous outer bounds `floors` = (below λ_min, above λ_max), with the counts run. With
/// `counters` (of M − σI, and of −M − σI) the counts below λ_min run beside those above λ_max
/// ([`certify_min_eigenvalue`] each, [`side_by_side`]: each its own counter, so the bits do
/// not depend on the threads), then one at σ = 0 when the two brackets leave the sign open;
/// without, the outer sides are the floors. The bracket tolerance is `tol` relative to
/// max(|λ|, 1e-6 ρ), ρ = max |Ritz value|.
fn certify_extremes(
    counters: Option<SymmetricCounts>,
    ritz: &LanczosExtremes,
    floors: (f64, f64),
    tol: f64,
    n: usize,
) -> Result<(SymmetricBounds, usize)> {
    let radius = ritz.min.abs().max(ritz.max.abs());
    let margin = RITZ_ROUNDING_FACTOR * f64::EPSILON * (n as f64).sqrt() * radius;
    let abs_tol = |v: f64| tol * v.abs().max(1e-6 * radius);
    let (floor_min, floor_max) = floors;
    let Some((mut below, mut above)) = counters else {
        let lambda_min = Bracket { estimate: ritz.min, lower: floor_min.min(ritz.min), upper: ritz.min + margin };
        let lambda_max = Bracket { estimate: ritz.max, lower: ritz.max - margin, upper: floor_max.max(ritz.max) };
        let definiteness = definiteness_with_count(&lambda_min, &lambda_max, None, 0.0, n);
        return Ok((SymmetricBounds { lambda_min, lambda_max, definiteness, negative: None, zero_shift: 0.0 }, 0));
    };
    let (mut counts_min, mut counts_max) = (0usize, 0usize);
    let (lambda_min, lambda_max) = side_by_side(
        || {
            let (r, t) = (ritz.min, abs_tol(ritz.min));
            certify_min_eigenvalue(below.as_mut(), r, margin, floor_min, t, radius, &mut counts_min)
        },
        || {
            let (r, t) = (-ritz.max, abs_tol(ritz.max));
            certify_min_eigenvalue(above.as_mut(), r, margin, -floor_max, t, radius, &mut counts_max)
        },
    );
    let (lambda_min, lambda_max) = (lambda_min?, lambda_max?.negated());
    let mut counts = counts_min + counts_max;
    // The count at the (possibly nudged-down) shift s ≤ 0: neg = 0 proves λ_min ≥ s only, so
    // "positive" needs s = 0 exactly; neg = n means every eigenvalue is below s ≤ 0.
    let (negative, zero_shift) = match definiteness_from(&lambda_min, &lambda_max) {
        Definiteness::Positive => (0, 0.0),
        Definiteness::Negative => (n, 0.0),
        _ => {
            let at_zero = below.count(0.0)?;
            counts += 1;
            (at_zero.negative, at_zero.shift)
        }
    };
    let definiteness = definiteness_with_count(&lambda_min, &lambda_max, Some(negative), zero_shift, n);
    Ok((SymmetricBounds { lambda_min, lambda_max, definiteness, negative: Some(negative), zero_shift }, counts))
}

/// The checks of [`spectral_bounds_of`] and [`s2_bounds_of`]: N and the method for it.
fn check_of(op: &dyn LinearOperator, g: &[f64], options: &SpectralOptions) -> Result<(usize, SpectralMethod)> {
    check_markov(g)?;
    let n = g.len();
    if op.cols() != n {
        return Err(Error::argument("G", format!("operator has dimension {}, first column {n}", op.cols())));
    }
    options.check(n)?;
    Ok((n, options.method_for(n)))
}

/// The `s2` of [`spectral_bounds_of`] alone, bit for bit, without the bracket of λ(G + Gᵀ)
/// (its Lanczos run and its counts): for callers that need ‖G‖₂ only.
pub fn s2_bounds_of(
    op: &dyn LinearOperator,
    g: &[f64],
    realization: Option<&LiftedRealization>,
    options: &SpectralOptions,
) -> Result<NormBounds> {
    let (_, method) = check_of(op, g, options)?;
    if method == SpectralMethod::Dense {
        let b = dense_spectral_bounds(g)?;
        return Ok(NormBounds { s2: b.s2, method, operator_applications: 0, inertia: b.inertia, inertia_counts: 0 });
    }
    let setup = MatrixFreeSetup::new(g, realization, options)?;
    let (s2, operator_applications, inertia_counts) = setup.certified_s2(op, g, options)?;
    Ok(NormBounds { s2, method, operator_applications, inertia: setup.inertia, inertia_counts })
}

/// The counts of G + Gᵀ (below λ_min) and of −(G + Gᵀ) (above λ_max) that certify the brackets.
type SymmetricCounts = (Box<dyn InertiaCount>, Box<dyn InertiaCount>);

/// Spectral bounds of G from any operator, its first column `g` (g_l … g_{l+N−1}) and, when
/// it has one, its state-space realisation (for the O(N) counts).
///
/// Matrix-free: Lanczos on G + Gᵀ and on GᵀG gives the estimates (inner bounds); the outer
/// sides come from inertia counts ([`InertiaMethod`]), with the symbol as their floor, or from
/// the symbol alone. With state-space counts Lanczos on G + Gᵀ watches λ_max only: λ_min at
/// the bottom of a tight cluster is found by counts (cheap at O(N)) instead of thousands of
/// Lanczos steps.
pub fn spectral_bounds_of(
    op: &dyn LinearOperator,
    g: &[f64],
    realization: Option<&LiftedRealization>,
    options: &SpectralOptions,
) -> Result<SpectralBounds> {
    let (_, method) = check_of(op, g, options)?;
    if method == SpectralMethod::Dense {
        return dense_spectral_bounds(g);
    }
    let setup = MatrixFreeSetup::new(g, realization, options)?;
    // The two halves share nothing but the setup (each its own Lanczos run and counts), so they
    // run side by side: the same bits on any number of threads, the error of the symmetric
    // half first when both fail.
    let (symmetric, norm) =
        side_by_side(|| setup.certified_symmetric(op, g, options), || setup.certified_s2(op, g, options));
    let (sym, sym_applications, sym_counts) = symmetric?;
    let (s2, gram_applications, gram_counts) = norm?;
    Ok(SpectralBounds {
        s2,
        lambda_max: sym.lambda_max,
        lambda_min: sym.lambda_min,
        definiteness: sym.definiteness,
        method,
        operator_applications: sym_applications + gram_applications,
        inertia: setup.inertia,
        inertia_counts: sym_counts + gram_counts,
        negative_eigenvalues: sym.negative,
        zero_shift: sym.zero_shift,
    })
}

/// Spectral bounds of the lifted operator G (eq. 14): S² of eq. 28 and λ_min, λ_max of G + Gᵀ.
/// A plant given by its realisation (with at most
/// [`MAX_COUNTED_ORDER`] states) is certified by O(N) state-space
/// counts, one given by Markov parameters by Levinson counts (N ≤ `inertia_max_dim`).
pub fn spectral_bounds(g: &LiftedOperator, options: &SpectralOptions) -> Result<SpectralBounds> {
    let Some(markov) = g.markov_blocks().filter(|_| g.is_siso()) else {
        if g.inputs() != g.outputs() {
            return Err(not_square("G", "spectral_bounds (λ of G + Gᵀ)", g.inputs(), g.outputs()));
        }
        let (norm, symmetric) = block_bounds(g, options, true)?;
        let sym = symmetric.expect("asked for");
        return Ok(SpectralBounds {
            s2: norm.s2,
            lambda_max: sym.lambda_max,
            lambda_min: sym.lambda_min,
            definiteness: sym.definiteness,
            method: norm.method,
            operator_applications: norm.operator_applications,
            inertia: norm.inertia,
            inertia_counts: norm.inertia_counts,
            negative_eigenvalues: sym.negative,
            zero_shift: sym.zero_shift,
        });
    };
    ensure_squarable("G", markov)?;
    let bounds = spectral_bounds_of(g, markov, g.realization(), options)?;
    ensure_finite_brackets(&[bounds.s2, bounds.lambda_max, bounds.lambda_min])?;
    Ok(bounds)
}

/// The number of eigenvalues of G + Gᵀ below σ, with the shift used (σ, or σ nudged down
/// after a near-zero pivot) and the count that produced it: state space when G has a
/// realisation with at most [`MAX_COUNTED_ORDER`] states (O(N)),
/// else Levinson on its Markov parameters (O(N²)).
pub fn symmetric_part_inertia(g: &LiftedOperator, sigma: f64) -> Result<(Inertia, InertiaMethod)> {
    let Some(markov) = g.markov_blocks().filter(|_| g.is_siso()) else {
        if g.inputs() != g.outputs() {
            return Err(not_square("G", "symmetric_part_inertia (G + Gᵀ)", g.inputs(), g.outputs()));
        }
        let (mut below, _, method) = block_counters(g, false)?.symmetric.ok_or_else(no_count)?;
        return Ok((below.count(sigma)?, method));
    };
    check_markov(markov)?;
    match g.realization().filter(|r| has_state_space_count(r)) {
        Some(r) => {
            let count = StateSpaceCount::new(r, markov, CountedMatrix::SymmetricPart)?.count(sigma)?;
            Ok((count, InertiaMethod::StateSpace))
        }
        None => Ok((toeplitz_inertia(&symmetric_part_column(markov), sigma)?, InertiaMethod::Levinson)),
    }
}

/// The number of singular values of G above γ ≥ 0 and the γ used (γ, or nudged up after a
/// near-zero pivot), by the state-space count of [I G; Gᵀ γ²I] (needs a realisation with at
/// most [`MAX_COUNTED_ORDER`] states).
pub fn singular_values_above(g: &LiftedOperator, gamma: f64) -> Result<(usize, f64)> {
    if !(gamma.is_finite() && gamma >= 0.0) {
        return Err(Error::argument("gamma", format!("must be finite and ≥ 0, got {gamma}")));
    }
    if !(gamma * gamma).is_finite() {
        return Err(Error::argument("gamma", format!("γ² overflows double precision (γ = {gamma:e})")));
    }
    let Some(markov) = g.markov_blocks().filter(|_| g.is_siso() && g.realization().is_some()) else {
        let (mut gram, _) = block_counters(g, true)?.gram.ok_or_else(no_count)?;
        let inertia = gram.count(-gamma * gamma)?;
        return Ok((inertia.negative, (-inertia.shift).max(0.0).sqrt()));
    };
    check_markov(markov)?;
    let Some(r) = g.realization().filter(|r| has_state_space_count(r)) else {
        return Err(Error::argument(
            "G",
            format!(
                "singular values are counted on a state-space realisation with at most {} states; \
                 build G with LiftedOperator.from_plant",
                MAX_COUNTED_ORDER
            ),
        ));
    };
    let inertia = StateSpaceCount::new(r, markov, CountedMatrix::NegatedGram)?.count(-gamma * gamma)?;
    Ok((inertia.negative, (-inertia.shift).max(0.0).sqrt()))
}

// ---------------------------------------------------------------------------------------------
// Several inputs or outputs, or time-varying: the block counts.

/// The result of [`s2_bounds`]: S² = σ_max(G)² of any lifted G (eq. 28), with how it was
/// computed (fields as in [`SpectralBounds`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NormBounds {
    pub s2: Bracket,
    pub method: SpectralMethod,
    pub operator_applications: usize,
    pub inertia: InertiaMethod,
    pub inertia_counts: usize,
}

/// λ_min, λ_max of G + Gᵀ and what the counts found (the symmetric half of [`SpectralBounds`]).
#[derive(Debug, Clone, Copy, PartialEq)]
struct SymmetricBounds {
    lambda_min: Bracket,
    lambda_max: Bracket,
    definiteness: Definiteness,
    negative: Option<usize>,
    zero_shift: f64,
}

/// S² = σ_max(G)² with its bracket for every lifted G: one input and one output or several
/// (m ≠ p allowed), time-invariant or time-varying. The counterpart of [`spectral_bounds`] for
/// plants where λ(G + Gᵀ) is undefined (m ≠ p); for a single-input single-output G it is the
/// `s2` of [`spectral_bounds`], bit for bit, without the Lanczos run and the counts of
/// λ(G + Gᵀ) ([`s2_bounds_of`]).
pub fn s2_bounds(g: &LiftedOperator, options: &SpectralOptions) -> Result<NormBounds> {
    let Some(markov) = g.markov_blocks().filter(|_| g.is_siso()) else {
        return Ok(block_bounds(g, options, false)?.0);
    };
    ensure_squarable("G", markov)?;
    let bounds = s2_bounds_of(g, markov, g.realization(), options)?;
    ensure_finite_brackets(&[bounds.s2])?;
    Ok(bounds)
}

/// An operator without any exact count (a time-varying G with more than [`MAX_COUNTED_ORDER`]
/// states).
fn no_count() -> Error {
    Error::argument(
        "G",
        format!(
            "a time-varying G is counted on its state-space realisation, which needs at most \
             {MAX_COUNTED_ORDER} states; use method=\"dense\""
        ),
    )
}

/// The counts of G + Gᵀ and of −(G + Gᵀ), and their kind.
type SymmetricPair = (Box<dyn InertiaCount>, Box<dyn InertiaCount>, InertiaMethod);

/// The exact counts of a block G ([`block_counters`]).
struct BlockCounters {
    /// Counts of G + Gᵀ and of −(G + Gᵀ) (m = p only), and their kind.
    symmetric: Option<SymmetricPair>,
    /// The count of −GᵀG (through K = [I G; Gᵀ γ²I]) and its kind.
    gram: Option<(Box<dyn InertiaCount>, InertiaMethod)>,
    /// ‖G‖₂ ≤ this when `rigorous` (Σ‖g_k‖_F), else an estimate (time-varying G).
    g_norm: f64,
    rigorous: bool,
}

/// An estimate of ‖G‖₂ by ten power steps on GᵀG (time-varying G: it only sizes the shift
/// nudges of the counts).
fn norm_estimate(g: &LiftedOperator) -> Result<f64> {
    let mut x = start_vector(g.cols(), &[]);
    let mut y = vec![0.0; g.rows()];
    let mut estimate = 0.0;
    for _ in 0..10 {
        let norm = x.iter().map(|v| v * v).sum::<f64>().sqrt();
        x.iter_mut().for_each(|v| *v /= norm);
        g.apply(&x, &mut y);
        g.apply_transpose(&y, &mut x);
        estimate = y.iter().map(|v| v * v).sum::<f64>().sqrt();
    }
    if estimate.is_finite() && estimate > 0.0 {
        Ok(estimate)
    } else {
        Err(Error::Numerical("the norm estimate of G is not finite and positive".into()))
    }
}

/// The counts of a G with several inputs or outputs, or time-varying: the state-space block
/// recursion on a realisation with at most [`MAX_COUNTED_ORDER`] states (any N), else the block
/// Levinson count on the Markov parameters (within the budget of [`block_levinson_within`]
/// when `max_dim` is given). `gram_only` skips the symmetric counts.
fn block_counters_limited(g: &LiftedOperator, gram_only: bool, max_dim: Option<usize>) -> Result<BlockCounters> {
    let (n, m, p) = (g.horizon(), g.inputs(), g.outputs());
    let square = m == p && !gram_only;
    let realization = g.realization().filter(|r| has_state_space_count(r));
    let (g_norm, rigorous) = match g.markov_blocks() {
        Some(markov) => (block_norm_bound(markov, p, m), true),
        None => (norm_estimate(g)?, false),
    };
    if let Some(r) = realization {
        let ss = |matrix| -> Result<Box<dyn InertiaCount>> {
            Ok(Box::new(match g.markov_blocks() {
                Some(markov) => StateSpaceCount::new(r, markov, matrix)?,
                None => StateSpaceCount::blocks(r, n, g_norm, matrix)?,
            }))
        };
        let symmetric: Option<SymmetricPair> = if square {
            Some((
                ss(CountedMatrix::SymmetricPart)?,
                ss(CountedMatrix::NegatedSymmetricPart)?,
                InertiaMethod::StateSpace,
            ))
        } else {
            None
        };
        let gram = Some((ss(CountedMatrix::NegatedGram)?, InertiaMethod::StateSpace));
        return Ok(BlockCounters { symmetric, gram, g_norm, rigorous });
    }
    match g.markov_blocks() {
        Some(markov) => {
            let within = |q: usize| max_dim.map_or(true, |max| block_levinson_within(n, q, max));
            let lev = |matrix| -> Result<Box<dyn InertiaCount>> {
                Ok(Box::new(BlockToeplitzCount::new(markov, p, m, matrix)?))
            };
            let symmetric: Option<SymmetricPair> = if square && within(p) {
                Some((
                    lev(BlockToeplitzMatrix::SymmetricPart { sign: 1.0 })?,
                    lev(BlockToeplitzMatrix::SymmetricPart { sign: -1.0 })?,
                    InertiaMethod::Levinson,
                ))
            } else {
                None
            };
            let gram =
                if within(p + m) { Some((lev(BlockToeplitzMatrix::Gram)?, InertiaMethod::Levinson)) } else { None };
            Ok(BlockCounters { symmetric, gram, g_norm, rigorous })
        }
        None => Err(no_count()),
    }
}

/// [`block_counters_limited`] without the N limit (the public counts).
fn block_counters(g: &LiftedOperator, gram_only: bool) -> Result<BlockCounters> {
    block_counters_limited(g, gram_only, None)
}

/// Whether a block Levinson count with q×q blocks over N samples fits the flop budget of a
/// scalar Levinson count at N = `max_dim` (about 2 N² flops): it costs about 3 q³ N² flops,
/// so it runs for N ≤ max_dim · √(2/(3q³)) (q = 1: the scalar count's own limit, up to the
/// constant; K of a single-input single-output G, q = 2: N ≤ 0.29 max_dim, 5773 by default),
/// and for q ≤ [`BLOCK_LEVINSON_MAX_WIDTH`].
pub fn block_levinson_within(n: usize, q: usize, max_dim: usize) -> bool {
    let q3 = (q as f64).powi(3);
    q <= BLOCK_LEVINSON_MAX_WIDTH && 3.0 * q3 * (n as f64).powi(2) <= 2.0 * (max_dim as f64).powi(2).max(1.5 * q3)
}

/// The matrix-free or dense bounds of a block G (see [`s2_bounds`]): S², and λ(G + Gᵀ) when
/// `symmetric` (m = p, checked by the caller). The same scheme as [`spectral_bounds_of`]:
/// Lanczos estimates (20 steps with state-space counts to follow), certified from outside by
/// the counts; the outer floors are ±Σ‖g_k‖_F (rigorous) for a time-invariant G, none for a
/// time-varying one (the counts probe downwards until one finds no eigenvalue).
fn block_bounds(
    g: &LiftedOperator,
    options: &SpectralOptions,
    symmetric: bool,
) -> Result<(NormBounds, Option<SymmetricBounds>)> {
    let (n, m, p) = (g.horizon(), g.inputs(), g.outputs());
    let (rows, cols) = (g.rows(), g.cols());
    if let Some(markov) = g.markov_blocks() {
        check_markov(markov)?;
        ensure_squarable("G", markov)?;
    }
    options.check(n)?;
    let method = options.method_for(rows.max(cols));
    if method == SpectralMethod::Dense {
        let gm = g.to_dense()?;
        if g.markov_blocks().is_none() && gm.col_iter().all(|c| c.iter().all(|v| *v == 0.0)) {
            return Err(Error::argument("G", "is the zero operator"));
        }
        let (s2, sym) = dense::dense_matrix_bounds(&gm, symmetric)?;
        ensure_finite_brackets(&[s2])?;
        let norm = NormBounds { s2, method, operator_applications: 0, inertia: InertiaMethod::None, inertia_counts: 0 };
        let sym = sym.map(|(lambda_min, lambda_max, negative)| SymmetricBounds {
            definiteness: definiteness_from(&lambda_min, &lambda_max),
            lambda_min,
            lambda_max,
            negative: Some(negative),
            zero_shift: 0.0,
        });
        return Ok((norm, sym));
    }
    let counters = block_counters_limited(g, !symmetric, Some(options.inertia_max_dim))?;
    let inertia = counters.gram.as_ref().map_or(InertiaMethod::None, |c| c.1);
    let sym_inertia = counters.symmetric.as_ref().map_or(InertiaMethod::None, |c| c.2);
    let floor_scale = if counters.rigorous { counters.g_norm } else { f64::INFINITY };
    let (lanczos_steps, min_steps) = match inertia {
        InertiaMethod::StateSpace => (options.max_iterations.min(STATE_SPACE_LANCZOS_STEPS), 0),
        _ => (options.max_iterations, S2_MIN_STEPS),
    };
    let BlockCounters { symmetric: symmetric_counters, gram, g_norm, rigorous } = counters;

    // S²: Lanczos on GᵀG, certified by the count of −GᵀG (applications, counts).
    let norm = || -> Result<(Bracket, usize, usize)> {
        let (mut applications, mut counts) = (0usize, 0usize);
        let mut gx = vec![0.0; rows];
        let stall_s2 = if rigorous { 0.01 * options.tol * g_norm.powi(2) } else { 0.0 };
        let gram_ritz = lanczos_extremes(
            cols,
            &start_vector(cols, &[]),
            &mut |x, y| {
                g.apply(x, &mut gx);
                g.apply_transpose(&gx, y);
                applications += 2;
            },
            lanczos_steps,
            stall_s2,
            false,
            (2 * cols + 10).min(min_steps),
        )?;
        let ritz = gram_ritz.max.max(0.0);
        let margin = RITZ_ROUNDING_FACTOR * f64::EPSILON * (cols as f64).sqrt() * ritz;
        let s2_upper = floor_scale * floor_scale;
        let mut s2 = Bracket { estimate: ritz, lower: (ritz - margin).max(0.0), upper: s2_upper.max(ritz) };
        if let Some((mut gram, _)) = gram {
            let tol = options.tol * ritz;
            s2 = certify_min_eigenvalue(gram.as_mut(), -ritz, margin, -s2_upper, tol, ritz, &mut counts)?.negated();
            s2.lower = s2.lower.max(0.0);
        }
        ensure_finite_brackets(&[s2])?;
        Ok((s2, applications, counts))
    };

    // λ_min, λ_max of G + Gᵀ (m = p): Lanczos, then the counts (applications, counts).
    let symmetric_part = || -> Result<Option<(SymmetricBounds, usize, usize)>> {
        if !symmetric {
            return Ok(None);
        }
        debug_assert_eq!(m, p);
        let mut applications = 0usize;
        let mut tmp = vec![0.0; cols];
        let (steps, watch_min) = match sym_inertia {
            InertiaMethod::StateSpace => (options.max_iterations.min(STATE_SPACE_LANCZOS_STEPS), false),
            InertiaMethod::Levinson => (options.max_iterations.min(CERTIFIED_LANCZOS_MIN_CAP.max(cols / 8)), true),
            InertiaMethod::None => (options.max_iterations, true),
        };
        let stall = if rigorous { 0.01 * options.tol * 2.0 * g_norm } else { 0.0 };
        let ext = lanczos_extremes(
            cols,
            &start_vector(cols, &[0.0, std::f64::consts::PI]),
            &mut |x, y| {
                g.apply(x, y);
                g.apply_transpose(x, &mut tmp);
                y.iter_mut().zip(&tmp).for_each(|(a, b)| *a += b);
                applications += 2;
            },
            steps,
            stall,
            watch_min,
            0,
        )?;
        let floor = 2.0 * floor_scale;
        let counters = symmetric_counters.map(|(below, above, _)| (below, above));
        let (bounds, counts) = certify_extremes(counters, &ext, (-floor, floor), options.tol, cols)?;
        ensure_finite_brackets(&[bounds.lambda_min, bounds.lambda_max])?;
        Ok(Some((bounds, applications, counts)))
    };

    // The two share nothing (each its own Lanczos run and counters): side by side, the same
    // bits on any number of threads, the error of S² first when both fail.
    let (norm, symmetric_part) = side_by_side(norm, symmetric_part);
    let (s2, mut applications, mut counts) = norm?;
    let sym = symmetric_part?.map(|(bounds, sym_applications, sym_counts)| {
        applications += sym_applications;
        counts += sym_counts;
        bounds
    });
    let norm = NormBounds { s2, method, operator_applications: applications, inertia, inertia_counts: counts };
    Ok((norm, sym))
}

/// The definiteness from the brackets, else from the count at the shift `zero_shift` ≤ 0
/// (`negative` eigenvalues below it, of `n`): 0 below an exact zero shift proves "positive",
/// all n below a shift ≤ 0 "negative".
fn definiteness_with_count(
    lambda_min: &Bracket,
    lambda_max: &Bracket,
    negative: Option<usize>,
    zero_shift: f64,
    n: usize,
) -> Definiteness {
    let mut definiteness = definiteness_from(lambda_min, lambda_max);
    if definiteness == Definiteness::Undetermined {
        if let Some(neg) = negative {
            definiteness = if neg == 0 && zero_shift == 0.0 {
                Definiteness::Positive
            } else if neg == n {
                Definiteness::Negative
            } else if neg > 0 && lambda_max.lower > 0.0 {
                Definiteness::Indefinite
            } else {
                Definiteness::Undetermined
            };
        }
    }
    definiteness
}

/// Refuses a first column so small that S² = ‖G‖² would be subnormal (max |g| < √(smallest
/// normal) ≈ 1.5e-154): there the bracket margins underflow and a bracket could come out with
/// lower > upper or S² = 0 (found by fuzzing with g = [1e-311]). A zero column is left to the
/// callers' own "zero operator" checks.
pub(crate) fn ensure_squarable(argument: &str, g: &[f64]) -> Result<()> {
    let scale = g.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    if scale > 0.0 && scale < f64::MIN_POSITIVE.sqrt() {
        return Err(Error::argument(
            argument,
            format!(
                "the largest Markov parameter is {scale:e}: its square underflows double precision; \
                 rescale (every bound scales with G, S² with its square)"
            ),
        ));
    }
    Ok(())
}

/// An overflow (S² = σ_max² beyond 1.8e308, found by fuzzing with g = [−1.2e190]) is an error,
/// never an infinite bracket.
pub(crate) fn ensure_finite_brackets(brackets: &[Bracket]) -> Result<()> {
    if brackets.iter().all(|b| b.estimate.is_finite() && b.lower.is_finite() && b.upper.is_finite()) {
        Ok(())
    } else {
        Err(Error::Numerical("a bound overflowed: the Markov parameters are too large (S² = ‖G‖² > 1.8e308)".into()))
    }
}

#[cfg(test)]
mod tests {
    use faer::{Mat, Side};

    use super::*;
    use crate::lifted::lower_toeplitz;
    use crate::lifted::Method;
    use crate::plant::StateSpace;

    fn random_stable(order: usize, seed: u64) -> StateSpace {
        crate::plant::random_stable_plant(order, seed, 0.0)
    }

    fn matrix_free() -> SpectralOptions {
        SpectralOptions { method: SpectralMethod::MatrixFree, ..Default::default() }
    }

    #[test]
    fn s2_alone_is_the_s2_of_the_full_bounds_bit_for_bit() {
        // State-space counts (a realisation), Levinson counts (Markov parameters alone) and the
        // dense method, at the default and a loose tolerance.
        for (order, seed, n) in [(2, 1u64, 300), (3, 2, 1000), (4, 3, 60)] {
            let p = random_stable(order, seed);
            let op = LiftedOperator::from_plant(&p, n).unwrap();
            let g = op.markov_blocks().unwrap().to_vec();
            let markov_only = LiftedOperator::from_markov(&g, Method::Fft).unwrap();
            for options in [matrix_free(), SpectralOptions { tol: 1e-6, ..matrix_free() }, SpectralOptions::default()] {
                for (operator, realization) in [(&op, op.realization()), (&markov_only, None)] {
                    let full = spectral_bounds_of(operator, &g, realization, &options).unwrap();
                    let alone = s2_bounds_of(operator, &g, realization, &options).unwrap();
                    let bits = |b: Bracket| [b.estimate, b.lower, b.upper].map(f64::to_bits);
                    assert_eq!(bits(alone.s2), bits(full.s2), "order {order} N = {n} {options:?}");
                    assert_eq!(alone.inertia, full.inertia);
                    assert!(alone.inertia_counts <= full.inertia_counts);
                    // The public entry answers a SISO G with the S² alone.
                    assert_eq!(s2_bounds(operator, &options).unwrap(), alone);
                }
            }
        }
    }

    #[test]
    fn the_bounds_are_the_same_bits_on_one_thread_and_on_several() {
        // The driver's parts run side by side (rayon::join); each has its own Lanczos run or
        // counter, so a pool of one thread, which runs them in turn, gives the same result.
        // One input and one output (state-space and Levinson counts), and 2×2 (the block path).
        for (order, seed, n) in [(2, 4u64, 1500), (3, 5, 700), (3, 6, 400)] {
            let (op, markov_only) = if seed == 6 {
                let p = crate::plant::random_stable_mimo(order, 2, 2, seed, true);
                (LiftedOperator::from_plant(&p, n).unwrap(), None)
            } else {
                let op = LiftedOperator::from_plant(&random_stable(order, seed), n).unwrap();
                let g = op.markov_blocks().unwrap().to_vec();
                (op, Some(LiftedOperator::from_markov(&g, Method::Fft).unwrap()))
            };
            for operator in std::iter::once(&op).chain(markov_only.as_ref()) {
                let on = |threads: usize| {
                    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
                    pool.install(|| spectral_bounds(operator, &matrix_free()).unwrap())
                };
                let (one, several) = (on(1), on(3));
                assert!(one.inertia_counts > 0, "order {order} N = {n}: nothing was counted");
                let bits = |b: &SpectralBounds| {
                    [b.s2, b.lambda_min, b.lambda_max].map(|c| [c.estimate, c.lower, c.upper].map(f64::to_bits))
                };
                assert_eq!(bits(&one), bits(&several), "order {order} N = {n}");
                assert_eq!(one, several, "order {order} N = {n}");
            }
        }
    }

    fn close(a: f64, b: f64, rtol: f64, scale: f64) -> bool {
        (a - b).abs() <= rtol * b.abs().max(1e-6 * scale)
    }

    #[test]
    fn scalar_multiple_of_identity() {
        let mut g = vec![0.0; 40];
        g[0] = -1.5;
        let op = LiftedOperator::from_markov(&g, Method::Fft).unwrap();
        let r = spectral_bounds(&op, &matrix_free()).unwrap();
        assert!(r.lambda_min.contains(-3.0) && r.lambda_max.contains(-3.0), "{r:?}");
        assert!(r.s2.contains(2.25), "{r:?}");
        assert_eq!(r.definiteness, Definiteness::Negative);
    }

    #[test]
    fn inertia_matches_dense_counts() {
        for seed in 0..6 {
            let p = random_stable(1 + seed as usize % 4, seed);
            let g = p.markov_parameters(120).unwrap();
            let t = symmetric_part_column(&g);
            let d = dense_spectral_bounds(&g).unwrap();
            let gm = lower_toeplitz(&g).unwrap();
            let sym = Mat::from_fn(120, 120, |i, j| gm[(i, j)] + gm[(j, i)]);
            let eig = sym.self_adjoint_eigenvalues(Side::Lower).unwrap();
            for sigma in [d.lambda_min.estimate - 0.1, 0.0, 0.5 * (eig[3] + eig[4]), eig[119] + 0.1] {
                let inertia = toeplitz_inertia(&t, sigma).unwrap();
                let expected = eig.iter().filter(|&&v| v < inertia.shift).count();
                assert_eq!(inertia.negative, expected, "seed {seed} sigma {sigma}");
            }
        }
    }

    #[test]
    fn matrix_free_agrees_with_dense_on_random_plants() {
        for seed in 0..12u64 {
            let order = 1 + (seed as usize % 6);
            let n = [300usize, 500, 800][seed as usize % 3];
            let p = random_stable(order, seed + 100);
            let by_plant = LiftedOperator::from_plant(&p, n).unwrap();
            let d = dense_spectral_bounds(by_plant.markov_blocks().unwrap()).unwrap();
            // The realisation gives state-space counts, the Markov parameters Levinson counts.
            let by_markov = LiftedOperator::from_markov(by_plant.markov_blocks().unwrap(), Method::Fft).unwrap();
            for (op, inertia) in [(&by_plant, InertiaMethod::StateSpace), (&by_markov, InertiaMethod::Levinson)] {
                let m = spectral_bounds(op, &matrix_free()).unwrap();
                assert_eq!(m.inertia, inertia, "seed {seed}");
                let radius = d.lambda_max.estimate.abs().max(d.lambda_min.estimate.abs());
                for (name, mb, db, scale) in [
                    ("lambda_min", m.lambda_min, d.lambda_min, radius),
                    ("lambda_max", m.lambda_max, d.lambda_max, radius),
                    ("s2", m.s2, d.s2, d.s2.estimate),
                ] {
                    assert!(mb.contains(db.estimate), "seed {seed} {inertia:?} {name}: {mb:?} vs {}", db.estimate);
                    assert!(
                        close(mb.estimate, db.estimate, 1e-8, scale),
                        "seed {seed} {inertia:?} {name}: {} vs {}",
                        mb.estimate,
                        db.estimate
                    );
                }
                // Both counts certify S² to the tolerance (Levinson: the block count of K).
                {
                    assert!(
                        m.s2.width() <= 1.01e-10 * m.s2.estimate + 1e-13 * m.s2.estimate,
                        "seed {seed}: {:?}",
                        m.s2
                    );
                }
                assert_eq!(m.definiteness, d.definiteness, "seed {seed}");
            }
        }
    }

    #[test]
    fn mimo_and_time_varying_bounds_contain_the_dense_values() {
        use crate::plant::{random_stable_mimo, TimeVaryingStateSpace};
        let mut cases: Vec<(String, LiftedOperator)> = Vec::new();
        for seed in 0..10u64 {
            let (n, m, p) = (1 + seed as usize % 6, 1 + seed as usize % 3, 1 + (seed as usize / 2) % 3);
            let plant = random_stable_mimo(n, m, p, seed + 300, seed % 2 == 0);
            let samples = [60usize, 150, 97][seed as usize % 3];
            let op = LiftedOperator::from_plant(&plant, samples).unwrap();
            let g = op.markov_blocks().unwrap().to_vec();
            cases.push((format!("mimo {seed} ({n}, {m}, {p})"), op));
            cases.push((
                format!("markov {seed} ({m}, {p})"),
                LiftedOperator::from_markov_blocks(&g, p, m, Method::Fft).unwrap(),
            ));
        }
        for seed in 0..6u64 {
            let (n, m, p) = (1 + seed as usize % 4, 1 + seed as usize % 3, 1 + (seed as usize / 2) % 3);
            let ltv = TimeVaryingStateSpace::random_stable(n, m, p, 80 + 13 * seed as usize, seed + 70);
            cases.push((
                format!("ltv {seed} ({n}, {m}, {p})"),
                LiftedOperator::from_time_varying(&ltv, Method::Recursion).unwrap(),
            ));
        }
        for (name, op) in cases {
            let gm = op.to_dense().unwrap();
            let square = op.inputs() == op.outputs();
            let (d_s2, d_sym) = dense::dense_matrix_bounds(&gm, square).unwrap();
            let m = s2_bounds(&op, &matrix_free()).unwrap();
            let expected = if op.realization().is_some() { InertiaMethod::StateSpace } else { InertiaMethod::Levinson };
            assert_eq!(m.inertia, expected, "{name}");
            assert!(m.s2.contains(d_s2.estimate), "{name}: {:?} vs {}", m.s2, d_s2.estimate);
            assert!(close(m.s2.estimate, d_s2.estimate, 1e-10, d_s2.estimate), "{name}: {:?} vs {:?}", m.s2, d_s2);
            assert!(m.s2.width() <= 1.01e-10 * m.s2.estimate + 1e-13 * m.s2.estimate, "{name}: {:?}", m.s2);
            let dense =
                s2_bounds(&op, &SpectralOptions { method: SpectralMethod::Dense, ..Default::default() }).unwrap();
            assert_eq!((dense.method, dense.s2.estimate), (SpectralMethod::Dense, d_s2.estimate), "{name}");
            if !square {
                let err = spectral_bounds(&op, &matrix_free()).unwrap_err().to_string();
                assert!(
                    err.contains(&format!("m = {}", op.inputs())) && err.contains(&format!("p = {}", op.outputs())),
                    "{err}"
                );
                assert!(symmetric_part_inertia(&op, 0.0).is_err());
                continue;
            }
            let (d_min, d_max, d_neg) = d_sym.unwrap();
            let b = spectral_bounds(&op, &matrix_free()).unwrap();
            assert_eq!(b.s2, m.s2, "{name}");
            let radius = d_min.estimate.abs().max(d_max.estimate.abs());
            for (what, got, want) in [("λ_min", b.lambda_min, d_min), ("λ_max", b.lambda_max, d_max)] {
                assert!(got.contains(want.estimate), "{name} {what}: {got:?} vs {}", want.estimate);
                assert!(close(got.estimate, want.estimate, 1e-10, radius), "{name} {what}: {got:?} vs {want:?}");
            }
            let (count, _) = symmetric_part_inertia(&op, 0.0).unwrap();
            assert_eq!(count.negative, d_neg, "{name}");
            let definite = definiteness_from(&d_min, &d_max);
            assert_eq!(b.definiteness, definite, "{name}");
        }
    }

    #[test]
    fn block_levinson_beyond_its_budget_leaves_the_frobenius_bound() {
        let plant = crate::plant::random_stable_mimo(2, 2, 2, 21, false);
        let g = plant.markov_parameters(200).unwrap();
        let op = LiftedOperator::from_markov_blocks(&g, 2, 2, Method::Fft).unwrap();
        let (d_s2, d_sym) = dense::dense_matrix_bounds(&op.to_dense().unwrap(), true).unwrap();
        // q = 4 for K: 3·64·200² > 2·300²; q = 2 for G + Gᵀ: 3·8·200² ≤ 2·1000².
        assert!(!block_levinson_within(200, 4, 300) && block_levinson_within(200, 2, 1000));
        let options = SpectralOptions { inertia_max_dim: 300, ..matrix_free() };
        let r = s2_bounds(&op, &options).unwrap();
        assert_eq!((r.inertia, r.inertia_counts), (InertiaMethod::None, 0));
        assert!(r.s2.contains(d_s2.estimate) && r.s2.upper == block_norm_bound(&g, 2, 2).powi(2), "{r:?}");
        let b = spectral_bounds(&op, &SpectralOptions { inertia_max_dim: 1000, ..options }).unwrap();
        let (lmin, lmax, _) = d_sym.unwrap();
        assert!(b.lambda_min.contains(lmin.estimate) && b.lambda_max.contains(lmax.estimate), "{b:?}");
        assert!(b.lambda_min.width() <= 2e-10 * lmin.estimate.abs().max(lmax.estimate.abs()), "{b:?}");
    }

    #[test]
    fn singular_values_above_counts_block_operators() {
        let plant = crate::plant::random_stable_mimo(3, 2, 3, 11, true);
        let op = LiftedOperator::from_plant(&plant, 40).unwrap();
        let sv = op.to_dense().unwrap().singular_values().unwrap();
        let markov = LiftedOperator::from_markov_blocks(op.markov_blocks().unwrap(), 3, 2, Method::Fft).unwrap();
        for gamma in [0.5 * (sv[2] + sv[3]), 0.5 * sv[0], 1.1 * sv[0]] {
            let expected = sv.iter().filter(|&&s| s > gamma).count();
            assert_eq!(singular_values_above(&op, gamma).unwrap().0, expected);
            assert_eq!(singular_values_above(&markov, gamma).unwrap().0, expected);
        }
    }

    #[test]
    fn flat_minimum_cluster_lambda_min() {
        // A deadbeat (FIR) plant g = (1, 0.4, 0.1): 2 Re ĝ(π + x) = 1.4 + 0.1 x⁴ + O(x⁶), a
        // quartic-flat minimum, so the smallest eigenvalues of G + Gᵀ crowd within ~1e−10 of
        // each other at N = 1500, where Krylov methods stall.
        let n = 1500;
        let mut g = vec![0.0; n];
        g[..3].copy_from_slice(&[1.0, 0.4, 0.1]);
        let op = LiftedOperator::from_markov(&g, Method::Fft).unwrap();
        let gm = lower_toeplitz(&g).unwrap();
        let sym = Mat::from_fn(n, n, |i, j| gm[(i, j)] + gm[(j, i)]);
        let eig = sym.self_adjoint_eigenvalues(Side::Lower).unwrap();
        let gap = eig[1] - eig[0];
        assert!(gap < 1e-10 && eig[5] - eig[0] < 1e-8, "not clustered: {:?}", &eig[..6]);
        let options = SpectralOptions { tol: 1e-12, ..matrix_free() };
        let m = spectral_bounds(&op, &options).unwrap();
        assert!(m.lambda_min.contains(eig[0]), "{:?} vs {}", m.lambda_min, eig[0]);
        // Resolves the smallest eigenvalue of the cluster, not just the cluster.
        assert!((m.lambda_min.estimate - eig[0]).abs() < 0.25 * gap, "{:?} vs {:?}", m, &eig[..3]);
        assert!(m.lambda_min.width() < 0.5 * gap, "{:?}", m.lambda_min);
        assert_eq!(m.definiteness, Definiteness::Positive);
    }

    #[test]
    fn bad_input_is_refused() {
        let op = LiftedOperator::from_markov(&[0.0; 8], Method::Fft).unwrap();
        assert!(matches!(spectral_bounds(&op, &matrix_free()), Err(Error::Argument { .. })));
        assert!(matches!(dense_spectral_bounds(&[]), Err(Error::Argument { .. })));
        assert!(matches!(dense_spectral_bounds(&[1.0, f64::NAN]), Err(Error::Argument { .. })));
        let op = LiftedOperator::from_markov(&[1.0, 0.5], Method::Fft).unwrap();
        let bad = SpectralOptions { tol: 0.0, ..matrix_free() };
        assert!(matches!(spectral_bounds(&op, &bad), Err(Error::Argument { .. })));
    }
}

#[cfg(test)]
mod siso_records {
    //! SISO results recorded (as f64 bits) before the MIMO/LTV generalisation: the state-space
    //! path must reproduce them bit for bit; the Markov-only path too, except that S² now has
    //! a certified upper side (its estimate and lower side unchanged, its upper side tighter).
    use super::*;
    use crate::lifted::Method;

    type Record = (u64, &'static str, [u64; 9], Definiteness, usize, usize, usize, usize, Option<(usize, u64)>);

    const RECORDS: [Record; 6] = [
        (
            1,
            "plant",
            [
                0x3f78a3bd51dfd324,
                0x3f78a3bd51dfbcc5,
                0x3f78a3bd51dfe982,
                0xbfc123e0b0a62976,
                0xbfc123e0b0a6298f,
                0xbfc123e0b0a6295d,
                0x3fc3da39037f21e3,
                0x3fc3da39037f218e,
                0x3fc3da39037f2238,
            ],
            Definiteness::Indefinite,
            80,
            22,
            261,
            353,
            Some((0, 4602678819172646912)),
        ),
        (
            1,
            "markov",
            [
                0x3f78a3bd51dfe6c0,
                0x3f78a3bd51dfe4d3,
                0x3f78a4aa28a13286,
                0xbfc123e0b0a6259c,
                0xbfc123e0b0ad83d1,
                0xbfc123e0b0a6240f,
                0x3fc3da39037f221c,
                0x3fc3da39037f208f,
                0x3fc3da390387aa89,
            ],
            Definiteness::Indefinite,
            740,
            3,
            261,
            353,
            None,
        ),
        (
            2,
            "plant",
            [
                0x3fd54d27a9cf791e,
                0x3fd54d27a9cae726,
                0x3fd54d27a9d40b15,
                0xbfe9887a0b820201,
                0xbfe9887a0b877c6d,
                0xbfe9887a0b7c8795,
                0x3ff055673c246948,
                0x3ff055673c20e82b,
                0x3ff055673c27ea65,
            ],
            Definiteness::Indefinite,
            80,
            45,
            126,
            137,
            Some((339, 4602678819172646912)),
        ),
        (
            2,
            "markov",
            [
                0x3fd54d27a86e0494,
                0x3fd54d27a86e0260,
                0x3fd54d389b45f2f8,
                0xbfe9887a0b7c87ba,
                0xbfe9887a0b8782a0,
                0xbfe9887a0b7c845a,
                0x3ff055673c21f280,
                0x3ff055673c1e7163,
                0x3ff055673c25739d,
            ],
            Definiteness::Indefinite,
            1400,
            10,
            126,
            137,
            None,
        ),
        (
            3,
            "plant",
            [
                0x3fced4c31fca206a,
                0x3fced4c31fc97c22,
                0x3fced4c31fcac4b2,
                0xbf61984360616a09,
                0xbf61984360654f5f,
                0xbf619843605d84b3,
                0x3fef68ee0c6e4c5e,
                0x3fef68ee0c6bf574,
                0x3fef68ee0c70a347,
            ],
            Definiteness::Indefinite,
            80,
            29,
            54,
            168,
            Some((0, 4602678819172646912)),
        ),
        (
            3,
            "markov",
            [
                0x3fced4c31fca76b8,
                0x3fced4c31fca7407,
                0x3fced4d7976f2f9d,
                0xbf619843605d9ba2,
                0xbf619843605dc3dc,
                0xbf619843605d7368,
                0x3fef68ee0c6bc22a,
                0x3fef68ee0c6bbf6c,
                0x3fef68ee0c794295,
            ],
            Definiteness::Indefinite,
            1400,
            9,
            54,
            168,
            None,
        ),
    ];

    #[test]
    fn siso_results_are_bit_for_bit_the_recorded_ones() {
        let opts = SpectralOptions { method: SpectralMethod::MatrixFree, ..Default::default() };
        for (k, (seed, order, n, d)) in
            [(1u64, 2usize, 400usize, 0.0), (2, 3, 700, 0.3), (3, 6, 500, 0.0)].into_iter().enumerate()
        {
            let p = crate::plant::random_stable_plant(order, seed, d);
            let op = LiftedOperator::from_plant(&p, n).unwrap();
            let mk = LiftedOperator::from_markov(op.markov_blocks().unwrap(), Method::Fft).unwrap();
            for (j, o) in [&op, &mk].into_iter().enumerate() {
                let (rseed, name, bits, defi, apps, counts, neg, i1, sv) = RECORDS[2 * k + j];
                assert_eq!(rseed, seed);
                let r = spectral_bounds(o, &opts).unwrap();
                let got: Vec<u64> = [r.s2, r.lambda_min, r.lambda_max]
                    .iter()
                    .flat_map(|b| [b.estimate, b.lower, b.upper])
                    .map(f64::to_bits)
                    .collect();
                assert_eq!((r.definiteness, r.operator_applications, r.negative_eigenvalues), (defi, apps, Some(neg)));
                assert_eq!(r.zero_shift, 0.0);
                assert_eq!(symmetric_part_inertia(o, 0.1).unwrap().0, Inertia { negative: i1, shift: 0.1 });
                if name == "plant" {
                    assert_eq!(got, bits, "seed {seed}");
                    assert_eq!(r.inertia_counts, counts);
                    let (c, gamma) = singular_values_above(o, 0.5).unwrap();
                    assert_eq!(Some((c, gamma.to_bits())), sv);
                } else {
                    assert_eq!(got[3..], bits[3..], "seed {seed}: λ brackets");
                    // The certified S² bracket lies inside the old one [Ritz value, symbol]; where
                    // the old Ritz value was already inside it, the estimate is that Ritz value.
                    let old = Bracket {
                        estimate: f64::from_bits(bits[0]),
                        lower: f64::from_bits(bits[1]),
                        upper: f64::from_bits(bits[2]),
                    };
                    assert!(r.s2.upper < old.upper && r.s2.upper >= old.lower, "seed {seed}: {:?} vs {old:?}", r.s2);
                    assert!(r.s2.width() <= 1.01e-10 * r.s2.estimate, "seed {seed}: {:?}", r.s2);
                    if r.s2.contains(old.estimate) {
                        assert_eq!(got[..2], bits[..2], "seed {seed}: S² estimate and lower side");
                    }
                    assert!(r.inertia_counts > counts);
                }
            }
        }
    }
}
