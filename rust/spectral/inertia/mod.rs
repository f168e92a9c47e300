//! Eigenvalues located by inertia counts.
//!
//! By Sylvester's law of inertia, the number of negative pivots d_1 … d_N of an LDLᵀ
//! factorisation of M − σI (no pivoting; d_j is the ratio of consecutive leading principal
//! minors) is the number of eigenvalues of M below σ. Two counts of this kind live here, both
//! O(N) memory and without forming M:
//!
//! * [`levinson`]: any symmetric Toeplitz matrix (G + Gᵀ from Markov parameters alone),
//!   O(N²) time;
//! * [`state_space`]: G + Gᵀ and γ²I − GᵀG of a plant given by its state-space realisation,
//!   O(N n³) time.
//!
//! **Laguerre's sums.** det(M − σI) = Π_j d_j(σ) = Π_i (λ_i − σ), so for σ < λ_min
//!
//! ```text
//! S₁ = Σ_i 1/(λ_i − σ) = −Σ_j (log d_j)′,     S₂ = Σ_i 1/(λ_i − σ)² = −Σ_j (log d_j)″,
//! ```
//!
//! which a count gets by running its sweep in [`Jet`] arithmetic (every quantity with its first
//! two σ-derivatives). They drive Laguerre's method in [`refine_min_eigenvalue`].
//!
//! This module holds what the counts share: the [`InertiaCount`] trait (a sweep at σ, moved
//! down a little when a pivot comes out too close to zero to trust its sign), [`Jet`], the
//! certification of a Ritz value into a [`Bracket`] ([`certify_min_eigenvalue`]), and the
//! refinement of λ_min to a tolerance ([`refine_min_eigenvalue`]). λ_max of M and of GᵀG are
//! λ_min of −M and of −GᵀG, so the counters for those matrices count the negated ones.

use std::ops::{Add, Div, Mul, Sub};

use super::Bracket;
use crate::error::{Error, Result};

pub mod levinson;
pub mod state_space;

/// A pivot p counts as zero (its sign untrustworthy) when `|p| ≤ PIVOT_ZERO_FACTOR · ε · s`,
/// s the size of the terms it was computed from (each counter documents its s).
pub const PIVOT_ZERO_FACTOR: f64 = 64.0;

/// On a near-zero pivot the shift σ is moved down by `SHIFT_NUDGE · (‖M‖ + |σ|) · 4^attempt`
/// (attempt = 0, 1, …, [`MAX_SHIFT_NUDGES`] − 1) and the count restarted; the shift actually
/// used is reported in [`Inertia::shift`].
pub const SHIFT_NUDGE: f64 = 1e-13;

/// Number of shift nudges tried before giving up with [`Error::Numerical`].
pub const MAX_SHIFT_NUDGES: usize = 8;

/// A count decides the sign of M − σI up to rounding, i.e. for a matrix within a few ε‖M‖ of
/// M; [`certify_min_eigenvalue`] widens the brackets it certifies by
/// `COUNT_ROUNDING_FACTOR · ε · ‖M‖₂` on each side (the Ritz side has its own allowance).
pub const COUNT_ROUNDING_FACTOR: f64 = 16.0;

/// Counts [`refine_min_eigenvalue`] may spend closing an isolated λ_min's bracket from above
/// before Laguerre's sweeps: each is a plain count at `hi − 0.999·tol`, and each that still finds
/// λ_min below it lowers `hi` by that much. The first is always tried; a further one only when
/// the square-root law through (hi, 1) and the counted point above puts λ_min within the
/// tolerance below `hi`. Laguerre converges only linearly where λ_min has close neighbours
/// above it (rate about 1 − 1/√m, m of them nearer than σ is to λ_min), at 3.5–4 times a count
/// a sweep: on the physical HSSV model (N = 5000; λ_min = 0.6038, three more eigenvalues within
/// 7e−10 of it) the first closing count left λ_min 2.4e−11 below `hi`, and Laguerre took seven
/// sweeps where a second closing count finished.
pub const CLOSING_COUNTS: usize = 3;

/// Cap on the counts and sweeps of one [`refine_min_eigenvalue`] (it needs a few dozen; the
/// cap only guards against a pathological rounding loop).
pub const MAX_REFINEMENT_SWEEPS: usize = 200;

/// The result of one inertia count of M − σI.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Inertia {
    /// Number of eigenvalues of M below `shift`.
    pub negative: usize,
    /// The σ actually used (the requested one, or nudged down after a near-zero pivot).
    pub shift: f64,
}

/// A symmetric matrix M (implicitly, N×N) whose inertia of M − σI can be counted (`Send`: the
/// counts below λ_min and above λ_max run on two threads).
pub trait InertiaCount: Send {
    /// What is counted, for error messages ("the Levinson count of G + Gᵀ − σI", …).
    fn describe(&self) -> &'static str;

    /// N, the dimension of M.
    fn dim(&self) -> usize;

    /// A bound on the spectral radius of M (sets the size of the nudges).
    fn norm(&self) -> f64;

    /// The number of negative pivots of M − σI at exactly this σ; `None` when a pivot is too
    /// close to zero (or not finite) for its sign to be trusted.
    fn sweep(&mut self, sigma: f64) -> Option<usize>;

    /// For σ < λ_min, Laguerre's sums S₁ = Σ 1/(λ_i − σ) and S₂ = Σ 1/(λ_i − σ)² (module
    /// docs), from the same sweep carrying σ-derivatives; `None` when some pivot is not safely
    /// positive (σ ≥ λ_min up to rounding).
    fn laguerre_sums(&mut self, sigma: f64) -> Option<(f64, f64)>;

    /// The number of eigenvalues of M below σ; σ is nudged down (see [`SHIFT_NUDGE`]) after a
    /// near-zero pivot, and the shift used is reported.
    fn count(&mut self, sigma: f64) -> Result<Inertia> {
        if !sigma.is_finite() {
            return Err(Error::argument("sigma", format!("must be finite, got {sigma}")));
        }
        let scale = (self.norm() + sigma.abs()).max(f64::MIN_POSITIVE);
        let mut shift = sigma;
        for attempt in 0..MAX_SHIFT_NUDGES {
            if let Some(negative) = self.sweep(shift) {
                return Ok(Inertia { negative, shift });
            }
            shift = sigma - SHIFT_NUDGE * scale * 4f64.powi(attempt as i32);
        }
        Err(Error::Numerical(format!(
            "{} met a near-zero pivot at σ = {sigma} and at {MAX_SHIFT_NUDGES} nudged shifts down \
             to {shift}",
            self.describe()
        )))
    }
}

/// Whether `pivot` is safely nonzero: finite and above `PIVOT_ZERO_FACTOR · ε · scale`.
#[inline(always)]
pub fn pivot_is_trusted(pivot: f64, scale: f64) -> bool {
    pivot.is_finite() && pivot.abs() > PIVOT_ZERO_FACTOR * f64::EPSILON * scale
}

/// A value with its first two derivatives in σ (truncated Taylor arithmetic).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Jet {
    pub v: f64,
    pub d: f64,
    pub dd: f64,
}

impl Jet {
    /// σ itself: value σ, derivative 1.
    pub fn variable(sigma: f64) -> Self {
        Jet { v: sigma, d: 1.0, dd: 0.0 }
    }
}

impl Add for Jet {
    type Output = Jet;
    #[inline(always)]
    fn add(self, o: Jet) -> Jet {
        Jet { v: self.v + o.v, d: self.d + o.d, dd: self.dd + o.dd }
    }
}

impl Sub for Jet {
    type Output = Jet;
    #[inline(always)]
    fn sub(self, o: Jet) -> Jet {
        Jet { v: self.v - o.v, d: self.d - o.d, dd: self.dd - o.dd }
    }
}

impl Mul for Jet {
    type Output = Jet;
    #[inline(always)]
    fn mul(self, o: Jet) -> Jet {
        Jet { v: self.v * o.v, d: self.d * o.v + self.v * o.d, dd: self.dd * o.v + 2.0 * self.d * o.d + self.v * o.dd }
    }
}

impl Div for Jet {
    type Output = Jet;
    #[inline(always)]
    fn div(self, o: Jet) -> Jet {
        // a/b = a · (1/b), (1/b)' = −b'/b², (1/b)'' = 2b'²/b³ − b''/b².
        let r = 1.0 / o.v;
        let inv = Jet { v: r, d: -o.d * r * r, dd: (2.0 * o.d * o.d * r - o.dd) * r * r };
        self * inv
    }
}

/// Growth factor of the downward search of [`certify_min_eigenvalue`].
const PROBE_GROWTH: f64 = 16.0;

/// Certifies λ_min of M from a Ritz value `ritz` (an upper bound up to `margin`) and a rigorous
/// lower bound `floor` (the symbol's): counts at ritz − margin − δ, δ = abs_tol, 16 abs_tol,
/// 256 abs_tol, … until one finds no eigenvalue below (a single count when Lanczos had
/// converged), then [`refine_min_eigenvalue`] on the last gap. `radius` estimates ‖M‖₂ (for
/// [`COUNT_ROUNDING_FACTOR`]). Returns the [`Bracket`] of λ_min and adds the counts run to
/// `counts`.
pub fn certify_min_eigenvalue<C: InertiaCount + ?Sized>(
    counter: &mut C,
    ritz: f64,
    margin: f64,
    floor: f64,
    abs_tol: f64,
    radius: f64,
    counts: &mut usize,
) -> Result<Bracket> {
    let rounding = COUNT_ROUNDING_FACTOR * f64::EPSILON * radius.abs();
    // Starting at the tolerance costs a few probes when Lanczos had not settled, but the nonzero
    // counts they return are what lets refine_min_eigenvalue's square-root law aim at λ_min.
    // (Never below rounding: a subnormal `abs_tol` would otherwise probe the same σ forever.)
    let mut delta = abs_tol.max(f64::EPSILON * (ritz.abs() + margin)).max(f64::MIN_POSITIVE);
    let upper = ritz + margin;
    // The lowest probe with eigenvalues below it, and the one before (σ, count).
    let mut counted: Option<(f64, usize)> = None;
    let mut above = None;
    for _ in 0..MAX_REFINEMENT_SWEEPS {
        let below = (ritz - margin - delta).max(floor);
        let probe = counter.count(below)?;
        *counts += 1;
        if probe.negative == 0 {
            let lower = probe.shift.max(floor);
            let Some(hi) = counted else {
                // Lanczos had converged: [count, Ritz value] is the bracket.
                let lower = (lower - rounding).max(floor);
                return Ok(Bracket { estimate: ritz.max(lower).min(upper), lower, upper });
            };
            let (lo, up, used) = refine_min_eigenvalue(counter, lower, hi, above, abs_tol)?;
            *counts += used;
            let (lo, up) = ((lo - rounding).max(floor), (up + rounding).min(upper));
            return Ok(Bracket { estimate: 0.5 * (lo + up), lower: lo, upper: up });
        }
        if below <= floor {
            return Err(Error::Numerical(format!(
                "{} contradicts the rigorous lower bound {floor} of λ_min",
                counter.describe()
            )));
        }
        above = counted;
        counted = Some((probe.shift, probe.negative));
        delta *= PROBE_GROWTH;
    }
    Err(Error::Numerical(format!("{} found no lower bound of λ_min", counter.describe())))
}

/// One count at σ that moves the end of the bracket [lo, hi] it decides (σ has no eigenvalue
/// below it: lo; it has some: hi); returns the count.
fn narrow<C: InertiaCount + ?Sized>(
    counter: &mut C,
    sigma: f64,
    lo: &mut f64,
    hi: &mut f64,
    work: &mut usize,
) -> Result<usize> {
    *work += 1;
    let count = counter.count(sigma)?;
    if count.negative == 0 {
        *lo = lo.max(count.shift);
    } else {
        *hi = hi.min(count.shift);
    }
    Ok(count.negative)
}

/// Refines λ_min from a counted bracket: no eigenvalue below `lo`, `hi.1 ≥ 1` below `hi.0`, and
/// optionally a second counted point `above` (σ > hi.0 with its count). Returns the bracket
/// (width ≤ `abs_tol`, or a few ε·|λ| when that is smaller than rounding allows) and the number
/// of counts and sweeps run.
///
/// While more than one eigenvalue lies below `hi`, plain counts split the bracket (one count
/// each): at the point the square-root law of eigenvalue counts near a quadratic extreme of the
/// symbol predicts for λ_min from the two lowest nonzero counts (n(σ) ≈ √((σ − λ_min)/c)),
/// safeguarded to the middle 90 % of the bracket, else at the midpoint. Once λ_min is alone
/// below `hi`, up to [`CLOSING_COUNTS`] counts just below `hi` may close the bracket; else
/// Laguerre's step σ + N/(S₁ + √((N−1)(N S₂ − S₁²))) ([`InertiaCount::laguerre_sums`]) from σ < λ_min stays
/// below λ_min (all roots of det(M − σI) are real) and converges to it, cubically once σ is
/// closer to λ_min than λ_min is to the next eigenvalue (linearly, at rate about 1 − 1/√m, with
/// m eigenvalues nearer than that: hence the counts first). Each sweep certifies
/// σ ≤ λ_min ≤ σ + min(N/S₁, √(N/S₂)), since S₁ ≥ 1/(λ_min − σ) and S₂ ≤ N/(λ_min − σ)².
pub fn refine_min_eigenvalue<C: InertiaCount + ?Sized>(
    counter: &mut C,
    lo: f64,
    hi: (f64, usize),
    above: Option<(f64, usize)>,
    abs_tol: f64,
) -> Result<(f64, f64, usize)> {
    let (mut lo, (mut hi, mut n_hi)) = (lo, hi);
    let mut above = above.filter(|&(s, c)| s > hi && c > n_hi);
    let abs_tol = abs_tol.max(4.0 * f64::EPSILON * lo.abs().max(hi.abs()));
    let mut work = 0usize;
    let mut laguerre_from = lo;
    let mut closings = 0usize;
    let nf = counter.dim() as f64;
    while hi - lo > abs_tol {
        work += 1;
        if work > MAX_REFINEMENT_SWEEPS {
            return Err(Error::Numerical("λ_min refinement did not converge".into()));
        }
        let width = hi - lo;
        if n_hi > 1 {
            let mid = 0.5 * (lo + hi);
            let sigma = match above {
                Some((s2, c2)) => {
                    // n² ≈ (σ − λ_min)/c through (hi, n_hi) and (s2, c2): λ_min ≈ hi − c n_hi²;
                    // aim just above it, where the count should drop to one.
                    let c = (s2 - hi) / ((c2 * c2 - n_hi * n_hi) as f64);
                    let guess = hi - c * ((n_hi * n_hi) as f64 - 1.0);
                    if guess.is_finite() {
                        guess.clamp(lo + 0.05 * width, hi - 0.05 * width)
                    } else {
                        mid
                    }
                }
                None => mid,
            };
            let count = counter.count(sigma)?;
            if count.negative == 0 {
                lo = lo.max(count.shift);
                laguerre_from = lo;
            } else if count.shift < hi {
                above = Some((hi, n_hi));
                (hi, n_hi) = (count.shift, count.negative);
            }
            continue;
        }
        // λ_min alone below hi. The split that isolated it aimed just above it, so first try
        // to close the bracket from above with a count, and again (up to CLOSING_COUNTS) while
        // the square-root law n² ≈ (σ − λ_min)/c through (hi, 1) and `above` puts λ_min within
        // the tolerance below hi (λ_min ≈ hi − c). A first closing count that finds λ_min below
        // it goes on to Laguerre's step in the same pass (the rule before there were more); a
        // later one goes back to the test of the loop. (Inside the loop hi − lo > abs_tol, so
        // the closing shift always lies above lo.)
        let near = || above.is_some_and(|(s2, c2)| (s2 - hi) / ((c2 * c2 - 1) as f64) < abs_tol);
        if closings < CLOSING_COUNTS && (closings == 0 || near()) {
            closings += 1;
            let below = narrow(counter, hi - 0.999 * abs_tol, &mut lo, &mut hi, &mut work)?;
            if below == 0 || closings > 1 {
                continue;
            }
        }
        // Laguerre from below.
        let sigma = if laguerre_from > lo && laguerre_from < hi { laguerre_from } else { lo };
        match counter.laguerre_sums(sigma) {
            Some((s1, s2)) => {
                lo = lo.max(sigma);
                hi = hi.min(sigma + (nf / s1).min((nf / s2).sqrt()));
                let spread = ((nf - 1.0) * (nf * s2 - s1 * s1)).max(0.0).sqrt();
                let step = nf / (s1 + spread);
                laguerre_from = sigma + step;
                if step < abs_tol && lo + 0.999 * abs_tol < hi {
                    // Laguerre never overshoots: a step below the tolerance means λ_min is
                    // probably within it, and one count just above `lo` closes the bracket.
                    narrow(counter, lo + 0.999 * abs_tol, &mut lo, &mut hi, &mut work)?;
                }
            }
            None => {
                // σ within rounding of λ_min (or at/above it): settle with counts on both sides.
                let negative = narrow(counter, sigma, &mut lo, &mut hi, &mut work)?;
                let closing = if negative == 0 { lo + 0.999 * abs_tol } else { hi - 0.999 * abs_tol };
                if closing > lo && closing < hi {
                    narrow(counter, closing, &mut lo, &mut hi, &mut work)?;
                }
                laguerre_from = 0.5 * (lo + hi);
            }
        }
        if hi < lo {
            return Err(Error::Numerical(format!("{} contradicts itself near σ = {sigma}", counter.describe())));
        }
    }
    Ok((lo, hi, work))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// M = diag(values): counts and Laguerre sums in closed form.
    struct Diagonal {
        values: Vec<f64>,
    }

    impl InertiaCount for Diagonal {
        fn describe(&self) -> &'static str {
            "the diagonal test matrix"
        }
        fn dim(&self) -> usize {
            self.values.len()
        }
        fn norm(&self) -> f64 {
            self.values.iter().fold(0.0, |m, v| m.max(v.abs()))
        }
        fn sweep(&mut self, sigma: f64) -> Option<usize> {
            Some(self.values.iter().filter(|&&v| v < sigma).count())
        }
        fn laguerre_sums(&mut self, sigma: f64) -> Option<(f64, f64)> {
            if self.values.iter().any(|&v| v <= sigma) {
                return None;
            }
            Some((
                self.values.iter().map(|v| 1.0 / (v - sigma)).sum(),
                self.values.iter().map(|v| (v - sigma).powi(-2)).sum(),
            ))
        }
    }

    #[test]
    fn certification_brackets_lambda_min_at_the_bottom_of_a_cluster() {
        // λ_min = 1 at the bottom of a cluster 1 + k²·1e−9 (a quadratic symbol minimum), and a
        // Ritz value far above it: probes, square-root-law splits, then Laguerre.
        let mut values: Vec<f64> = (0..400).map(|k| 1.0 + (k * k) as f64 * 1e-9).collect();
        values.extend((0..100).map(|k| 2.0 + k as f64));
        let mut m = Diagonal { values };
        let mut counts = 0;
        let b = certify_min_eigenvalue(&mut m, 1.01, 1e-14, -200.0, 1e-12, 101.0, &mut counts).unwrap();
        let rounding = COUNT_ROUNDING_FACTOR * f64::EPSILON * 101.0;
        assert!(b.lower <= 1.0 && 1.0 <= b.upper, "{b:?}");
        assert!(b.upper - b.lower <= 1e-12 + 2.0 * rounding, "{b:?}");
        assert!(counts <= 80, "{counts} counts");
    }

    /// [`Diagonal`], counting its Laguerre sweeps.
    struct CountingSums {
        diagonal: Diagonal,
        sums: usize,
    }

    impl InertiaCount for CountingSums {
        fn describe(&self) -> &'static str {
            self.diagonal.describe()
        }
        fn dim(&self) -> usize {
            self.diagonal.dim()
        }
        fn norm(&self) -> f64 {
            self.diagonal.norm()
        }
        fn sweep(&mut self, sigma: f64) -> Option<usize> {
            self.diagonal.sweep(sigma)
        }
        fn laguerre_sums(&mut self, sigma: f64) -> Option<(f64, f64)> {
            self.sums += 1;
            self.diagonal.laguerre_sums(sigma)
        }
    }

    #[test]
    fn an_isolated_lambda_min_just_below_hi_is_closed_by_counts_not_laguerre() {
        // λ_min = 1 alone below hi = 1 + 1.5 tol, three neighbours within 9 tol above it, the
        // lower end 1000 tol below: Laguerre from there sees a cluster of four and halves the
        // distance a sweep (rate 1 − 1/√4), while the square-root law through (hi, 1) and the
        // point above (count 4) puts λ_min within tol below hi. One closing count leaves λ_min
        // below it; the second closes the bracket.
        let tol = 1e-9;
        let mut values = vec![1.0, 1.0 + 3.0 * tol, 1.0 + 6.0 * tol, 1.0 + 9.0 * tol];
        values.extend((0..50).map(|k| 2.0 + k as f64));
        let mut m = CountingSums { diagonal: Diagonal { values }, sums: 0 };
        let (lo, hi) = (1.0 - 1000.0 * tol, 1.0 + 1.5 * tol);
        let (lower, upper, _) = refine_min_eigenvalue(&mut m, lo, (hi, 1), Some((1.0 + 9.5 * tol, 4)), tol).unwrap();
        assert!(lower <= 1.0 && 1.0 <= upper && upper - lower <= tol, "[{lower}, {upper}]");
        assert!(m.sums <= 1, "{} Laguerre sweeps", m.sums);
    }

    #[test]
    fn a_converged_ritz_value_needs_one_count() {
        let mut m = Diagonal { values: vec![0.5, 0.7, 3.0] };
        let mut counts = 0;
        let b = certify_min_eigenvalue(&mut m, 0.5, 1e-15, -10.0, 1e-9, 3.0, &mut counts).unwrap();
        assert_eq!(counts, 1);
        assert!(b.lower <= 0.5 && 0.5 <= b.upper && b.upper - b.lower < 2e-9, "{b:?}");
    }

    #[test]
    fn a_count_below_the_floor_is_an_error() {
        // The "rigorous" floor 1 is wrong (λ_min = 0): the counts contradict it.
        let mut m = Diagonal { values: vec![0.0, 2.0] };
        let mut counts = 0;
        assert!(matches!(
            certify_min_eigenvalue(&mut m, 2.0, 0.0, 1.0, 1e-9, 2.0, &mut counts),
            Err(Error::Numerical(_))
        ));
    }
}
