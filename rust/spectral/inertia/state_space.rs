//! Exact inertia of G + Gᵀ − σI and of γ²I − GᵀG from the plant's state-space realisation, in
//! O(N n³) time and O(n²) memory: the O(N) counterpart of [`super::levinson`] for plants given
//! by (A, B, C, D).
//!
//! **Why it is O(N).** With the recursion of [`LiftedRealization`] (x(i+1) = A x(i) + B u_i,
//! Y_i = C_l x(i) + g_l u_i), the strictly lower part of G is G_ij = C_l A^{i−j−1} B: G is
//! semiseparable of order n, and so is G + Gᵀ. The LDLᵀ factor of such a matrix is again
//! L_ij = C_l A^{i−j−1} w_j, and the factorisation of M − σI (M_ij = c A^{i−j−1} b below the
//! diagonal δ) is the Riccati-like recursion, P_1 = 0,
//!
//! ```text
//! h = P cᵀ,   d_j = δ − σ − c h,   v = b − A h,   P ← A P Aᵀ + v vᵀ / d_j,
//! ```
//!
//! with P = Σ_{k<j} A^{j−1−k} w_k d_k w_kᵀ (A^{j−1−k})ᵀ. The d_j are the pivots: the ratios of
//! consecutive leading principal minors, the same numbers Levinson's recursion produces (a test
//! checks both against dense eigenvalues), so by Sylvester's law of inertia their negative signs
//! count the eigenvalues of M below σ.
//!
//! **Singular values.** The number of eigenvalues of GᵀG above γ² is the number of negative
//! eigenvalues of γ²I − GᵀG, the Schur complement of I in K = [I G; Gᵀ γ²I] (so inertia(K) =
//! (N, 0, 0) + inertia(γ²I − GᵀG), Haynsworth). Ordered (y_1, u_1, y_2, u_2, …), K is block
//! semiseparable with 2×2 diagonal blocks [1 g_l; g_l γ²] and lower blocks [C_l; 0] A^{i−j−1}
//! [0 B], and the same recursion runs over the scalar pivots of each block:
//!
//! ```text
//! h = P C_lᵀ,  p₁ = 1 − C_l h,  p₂ = γ² − g_l²/p₁,  w = B + (g_l/p₁) A h,
//! P ← A P Aᵀ + (A h)(A h)ᵀ/p₁ + w wᵀ/p₂.
//! ```
//!
//! **Blocks: several inputs and outputs, time-varying coefficients.** With the per-sample
//! recursion x(i+1) = A_i x(i) + B_i u_i, Y_i = C_l(i) x(i) + D_l(i) u_i
//! ([`LiftedRealization::at`]), block (i, k), i > k, of G is C_l(i) Φ(i, k+1) B_k with
//! Φ(i, k+1) = A_{i−1} ⋯ A_{k+1}, and its diagonal blocks are D_l(i). Both matrices counted
//! here have that shape: lower blocks c̃_i Φ(i, k+1) b̃_k and symmetric diagonal blocks δ̃_i,
//!
//! * s(G + Gᵀ) − σI (m = p): c̃_i = s C_l(i), b̃_k = B_k, δ̃_i = s(D_l(i) + D_l(i)ᵀ) − σI (p×p);
//! * K = [I G; Gᵀ γ²I] ordered per sample (y_i, u_i) (the scalar case above is p = m = 1):
//!   c̃_i = [C_l(i); 0], b̃_k = [0 B_k], δ̃_i = [I D_l(i); D_l(i)ᵀ γ²I] ((p+m)×(p+m)).
//!
//! The block LDLᵀ factor is again L_ik = c̃_i Φ(i, k+1) w_k, and with
//! P_i = Σ_{k<i} Φ(i, k+1) w_k D_k w_kᵀ Φ(i, k+1)ᵀ (P_0 = 0) the block pivots follow from
//!
//! ```text
//! H = P c̃_iᵀ,   D_i = δ̃_i − c̃_i H,   V = b̃_i − A_i H,   P ← A_i P A_iᵀ + V D_i⁻¹ Vᵀ,
//! ```
//!
//! (L_ik D_k = M_ik − Σ_{j<k} L_ij D_j L_kjᵀ = c̃_i Φ(i, k+1) (b̃_k − A_k P_k c̃_kᵀ), since
//! Φ(i, j+1) = Φ(i, k+1) A_k Φ(k, j+1)). The scalar pivots are those of an unpivoted LDLᵀ of
//! each D_i, in channel order — the scalar pivots of M itself in its time-major ordering — and
//! V D_i⁻¹ Vᵀ is accumulated pivot by pivot (V L_i⁻ᵀ column by column), so the recursion runs
//! over p (or p + m) scalar pivots a sample, each judged against the size of the terms it came
//! from (|δ̃_rr| + |c̃_r| |P| |c̃_r|ᵀ plus the |D_rq|²/|d_q| of the pivots before it in the
//! block). With one input and one output and constant coefficients this is the scalar
//! recursion above, which keeps its own kernels (its arithmetic is unchanged); the block kernel
//! has the state order fixed at compile time (n ≤ [`MAX_COUNTED_ORDER`]) and the block width
//! dynamic, and reads A_i, B_i, C_l(i), D_l(i) once a sample for a time-varying plant.
//!
//! Run in [`Jet`] arithmetic (values with their first two σ-derivatives), the same recursions
//! give Laguerre's sums S₁, S₂ (module docs of [`super`]) for the refinement of
//! [`super::refine_min_eigenvalue`], at about 3.5–4 times the cost of a count (`cargo bench
//! --bench spectral`, the `_laguerre` rows: 345 against 95 µs for G + Gᵀ at N = 5000, 559 against
//! 148 µs for K, one run under a load of 3), the plant's coefficients entering by
//! [`Field::scale`].
//!
//! A pivot counts as zero when it is within [`super::PIVOT_ZERO_FACTOR`]·ε of the size of the terms it
//! came from (δ − σ and |C_l| |P| |C_l|ᵀ; γ² and g_l²/|p₁|); the count is then repeated at a
//! nudged shift ([`InertiaCount::count`]). Like Levinson's, the recursion has no pivoting; it is
//! checked against dense eigenvalues on random plants and on the HSSV models (tests).

use std::ops::{Add, Div, Mul, Sub};

use super::{pivot_is_trusted, InertiaCount, Jet};
use crate::error::{Error, Result};
use crate::plant::LiftedRealization;

/// Largest plant order with a state-space count (fixed-size kernels); higher orders use the
/// Levinson count on the Markov parameters.
pub const MAX_COUNTED_ORDER: usize = 8;

/// The generators of a (signed) symmetric part: M = s (G + Gᵀ), strictly lower part
/// c A^{i−j−1} b with c = s C_l, diagonal δ = 2 s g_l.
#[derive(Debug, Clone)]
struct Generators {
    order: usize,
    len: usize,
    a: Vec<f64>,
    b: Vec<f64>,
    c: Vec<f64>,
    g_l: f64,
}

impl Generators {
    fn new(realization: &LiftedRealization, len: usize) -> Result<Self> {
        let order = realization.order();
        if order == 0 || order > MAX_COUNTED_ORDER {
            return Err(Error::argument(
                "G",
                format!("state-space inertia counts need 1 ≤ n ≤ {MAX_COUNTED_ORDER} states, got {order}"),
            ));
        }
        if len == 0 {
            return Err(Error::argument("G", "is empty (N = 0)"));
        }
        let (a, b, c, g_l) = realization.siso_matrices("G", "the state-space inertia count")?;
        Ok(Generators { order, len, a: a.to_vec(), b: b.to_vec(), c: c.to_vec(), g_l })
    }

    /// (A, B, s C_l) as fixed-size arrays: constants of the recursion, multiplied into it by
    /// [`Field::scale`].
    fn fixed<const K: usize>(&self, sign: f64) -> ([[f64; K]; K], [f64; K], [f64; K]) {
        (
            std::array::from_fn(|r| std::array::from_fn(|j| self.a[r * K + j])),
            std::array::from_fn(|r| self.b[r]),
            std::array::from_fn(|r| sign * self.c[r]),
        )
    }
}

/// The arithmetic the sweeps run in: `f64` for a count, [`Jet`] for a count that carries the
/// first two σ-derivatives (Laguerre's sums).
pub(crate) trait Field:
    Copy + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self> + Div<Output = Self>
{
    fn constant(x: f64) -> Self;
    fn value(self) -> f64;
    fn zero() -> Self {
        Self::constant(0.0)
    }
    /// Every component below `limit` in magnitude set to zero (see
    /// [`super::levinson::FLUSH_TO_ZERO`]).
    fn flushed(self, limit: f64) -> Self;
    /// `self · a` for a constant `a` (a coefficient of the plant). For a [`Jet`] this is the
    /// product with the constant jet (a, 0, 0) without its terms that are zero: the same
    /// numbers up to the sign of a zero derivative, at a third of the multiplications.
    fn scale(self, a: f64) -> Self;
}

#[inline(always)]
fn flush_below(x: f64, limit: f64) -> f64 {
    if x.abs() < limit {
        0.0
    } else {
        x
    }
}

impl Field for f64 {
    #[inline(always)]
    fn constant(x: f64) -> Self {
        x
    }
    #[inline(always)]
    fn value(self) -> f64 {
        self
    }
    #[inline(always)]
    fn flushed(self, limit: f64) -> Self {
        flush_below(self, limit)
    }
    #[inline(always)]
    fn scale(self, a: f64) -> Self {
        self * a
    }
}

impl Field for Jet {
    #[inline(always)]
    fn constant(x: f64) -> Self {
        Jet { v: x, d: 0.0, dd: 0.0 }
    }
    #[inline(always)]
    fn value(self) -> f64 {
        self.v
    }
    #[inline(always)]
    fn flushed(self, limit: f64) -> Self {
        Jet { v: flush_below(self.v, limit), d: flush_below(self.d, limit), dd: flush_below(self.dd, limit) }
    }
    #[inline(always)]
    fn scale(self, a: f64) -> Self {
        Jet { v: self.v * a, d: self.d * a, dd: self.dd * a }
    }
}

/// Σ_k c_k x_k in increasing k, from zero, for constant coefficients c.
#[inline(always)]
fn dot<const K: usize, T: Field>(c: &[f64; K], x: &[T; K]) -> T {
    let mut s = T::zero();
    for i in 0..K {
        s = s + x[i].scale(c[i]);
    }
    s
}

/// |c| |P| |c|ᵀ: the size of the terms of c P cᵀ.
#[inline(always)]
fn abs_quadratic<const K: usize, T: Field>(p: &[[T; K]; K], c: &[f64; K]) -> f64 {
    let mut s = 0.0;
    for i in 0..K {
        let mut row = 0.0;
        for j in 0..K {
            row += p[i][j].value().abs() * c[j].abs();
        }
        s += c[i].abs() * row;
    }
    s
}

/// A P Aᵀ.
#[inline(always)]
fn congruence<const K: usize, T: Field>(a: &[[f64; K]; K], p: &[[T; K]; K]) -> [[T; K]; K] {
    let ap: [[T; K]; K] = std::array::from_fn(|i| {
        std::array::from_fn(|j| {
            let mut s = T::zero();
            for k in 0..K {
                s = s + p[k][j].scale(a[i][k]);
            }
            s
        })
    });
    std::array::from_fn(|i| std::array::from_fn(|j| dot(&a[j], &ap[i])))
}

/// A x for a constant A.
#[inline(always)]
fn mat_vec<const K: usize, T: Field>(a: &[[f64; K]; K], x: &[T; K]) -> [T; K] {
    std::array::from_fn(|i| dot(&a[i], x))
}

/// P c for a constant c.
#[inline(always)]
fn times_constant<const K: usize, T: Field>(p: &[[T; K]; K], c: &[f64; K]) -> [T; K] {
    std::array::from_fn(|i| dot(c, &p[i]))
}

/// The LDLᵀ pivots of s(G + Gᵀ) − σI in order, each passed to `pivot` with the size of the
/// terms it came from; stops (returning false) when `pivot` returns false.
#[inline(always)]
fn symmetric_pivots<const K: usize, T: Field>(
    gen: &Generators,
    sign: f64,
    sigma: T,
    mut pivot: impl FnMut(T, f64) -> bool,
) -> bool {
    let (a, b, c) = gen.fixed::<K>(sign);
    let delta = T::constant(2.0 * sign * gen.g_l) - sigma;
    let mut p = [[T::zero(); K]; K];
    for _ in 0..gen.len {
        let h = times_constant(&p, &c);
        let d = delta - dot(&c, &h);
        if !pivot(d, delta.value().abs() + abs_quadratic(&p, &c)) {
            return false;
        }
        let inv = T::constant(1.0) / d;
        let ah = mat_vec(&a, &h);
        let v: [T; K] = std::array::from_fn(|i| T::constant(b[i]) - ah[i]);
        let apa = congruence(&a, &p);
        let v_over_d: [T; K] = std::array::from_fn(|i| v[i] * inv);
        p = std::array::from_fn(|i| std::array::from_fn(|j| apa[i][j] + v_over_d[i] * v[j]));
    }
    true
}

/// The LDLᵀ pivots of K = [I G; Gᵀ γ²I] (interleaved, module docs) with γ² = −σ, two per
/// sample, passed to `pivot` as in [`symmetric_pivots`].
#[inline(always)]
fn gram_pivots<const K: usize, T: Field>(gen: &Generators, sigma: T, mut pivot: impl FnMut(T, f64) -> bool) -> bool {
    let (a, b, c) = gen.fixed::<K>(1.0);
    let g = T::constant(gen.g_l);
    let gamma2 = T::zero() - sigma;
    let one = T::constant(1.0);
    let mut p = [[T::zero(); K]; K];
    for _ in 0..gen.len {
        let h = times_constant(&p, &c);
        let p1 = one - dot(&c, &h);
        if !pivot(p1, 1.0 + abs_quadratic(&p, &c)) {
            return false;
        }
        let inv1 = one / p1;
        let ratio = g * inv1;
        let p2 = gamma2 - g * ratio;
        if !pivot(p2, gamma2.value().abs() + (g * ratio).value().abs()) {
            return false;
        }
        let inv2 = one / p2;
        let ah = mat_vec(&a, &h);
        let w: [T; K] = std::array::from_fn(|i| T::constant(b[i]) + ratio * ah[i]);
        let (ah1, w2): ([T; K], [T; K]) = (std::array::from_fn(|i| ah[i] * inv1), std::array::from_fn(|i| w[i] * inv2));
        let apa = congruence(&a, &p);
        p = std::array::from_fn(|i| std::array::from_fn(|j| apa[i][j] + ah1[i] * ah[j] + w2[i] * w[j]));
    }
    true
}

/// Counts negative pivots (stopping at an untrusted one).
#[derive(Default)]
struct NegativePivots {
    negative: usize,
}

impl NegativePivots {
    #[inline(always)]
    fn visit(&mut self, d: f64, scale: f64) -> bool {
        self.negative += usize::from(d < 0.0);
        pivot_is_trusted(d, scale)
    }
}

/// Laguerre's sums S₁ = −Σ (log d)′, S₂ = −Σ (log d)″ over the pivots d (module docs of
/// [`super`]), stopping at a pivot that is not trusted and positive.
#[derive(Default)]
struct LaguerreSums {
    s1: f64,
    s2: f64,
}

impl LaguerreSums {
    #[inline(always)]
    fn visit(&mut self, d: Jet, scale: f64) -> bool {
        let r = d.d / d.v;
        self.s1 -= r;
        self.s2 += r * r - d.dd / d.v;
        d.v > 0.0 && pivot_is_trusted(d.v, scale)
    }

    fn result(self, complete: bool) -> Option<(f64, f64)> {
        let ok = complete && self.s1.is_finite() && self.s2.is_finite() && self.s1 > 0.0 && self.s2 > 0.0;
        ok.then_some((self.s1, self.s2))
    }
}

fn symmetric_sweep<const K: usize>(gen: &Generators, sign: f64, sigma: f64) -> Option<usize> {
    let mut c = NegativePivots::default();
    symmetric_pivots::<K, f64>(gen, sign, sigma, |d, s| c.visit(d, s)).then_some(c.negative)
}

fn symmetric_laguerre<const K: usize>(gen: &Generators, sign: f64, sigma: f64) -> Option<(f64, f64)> {
    let mut sums = LaguerreSums::default();
    let complete = symmetric_pivots::<K, Jet>(gen, sign, Jet::variable(sigma), |d, s| sums.visit(d, s));
    sums.result(complete)
}

fn gram_sweep<const K: usize>(gen: &Generators, sigma: f64) -> Option<usize> {
    let mut c = NegativePivots::default();
    gram_pivots::<K, f64>(gen, sigma, |d, s| c.visit(d, s)).then_some(c.negative)
}

fn gram_laguerre<const K: usize>(gen: &Generators, sigma: f64) -> Option<(f64, f64)> {
    let mut sums = LaguerreSums::default();
    let complete = gram_pivots::<K, Jet>(gen, Jet::variable(sigma), |d, s| sums.visit(d, s));
    sums.result(complete)
}

/// Runs `$kernel::<K>` for the generators' order K (1 ≤ K ≤ [`MAX_COUNTED_ORDER`], checked at
/// construction).
macro_rules! by_order {
    ($gen:expr, $kernel:ident ( $($arg:expr),* )) => {
        match $gen.order {
            1 => $kernel::<1>($gen, $($arg),*),
            2 => $kernel::<2>($gen, $($arg),*),
            3 => $kernel::<3>($gen, $($arg),*),
            4 => $kernel::<4>($gen, $($arg),*),
            5 => $kernel::<5>($gen, $($arg),*),
            6 => $kernel::<6>($gen, $($arg),*),
            7 => $kernel::<7>($gen, $($arg),*),
            8 => $kernel::<8>($gen, $($arg),*),
            _ => unreachable!("order checked in Generators::new"),
        }
    };
}

/// The matrix M whose eigenvalues a [`StateSpaceCount`] counts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CountedMatrix {
    /// M = G + Gᵀ, for λ_min(G + Gᵀ).
    SymmetricPart,
    /// M = −(G + Gᵀ), for λ_max(G + Gᵀ) = −λ_min(M).
    NegatedSymmetricPart,
    /// M = −GᵀG: its eigenvalues below σ are the squared singular values of G above γ² = −σ,
    /// so λ_min(M) = −S² (eq. 28).
    NegatedGram,
}

impl CountedMatrix {
    /// The sign s of M = s (G + Gᵀ) (the symmetric parts only).
    fn sign(self) -> f64 {
        if self == CountedMatrix::NegatedSymmetricPart {
            -1.0
        } else {
            1.0
        }
    }
}

/// The generators of the block recursion (module docs): any (n ≤ [`MAX_COUNTED_ORDER`], m, p),
/// time-invariant or time-varying; `len` samples of `width` scalar pivots each (p for the
/// symmetric parts, p + m for K).
#[derive(Debug, Clone)]
struct BlockGenerators {
    order: usize,
    len: usize,
    width: usize,
    /// The rows of c̃ that can be nonzero (the first p).
    c_rows: usize,
    matrix: CountedMatrix,
    realization: LiftedRealization,
}

/// The coefficients of one sample of the block recursion: A, the `width` rows of c̃ and
/// columns of b̃ (each an n-vector), and δ̃ − σE (width × width, row-major).
struct BlockCoefficients<const K: usize, T> {
    a: [[f64; K]; K],
    c: Vec<[f64; K]>,
    b: Vec<[T; K]>,
    delta: Vec<T>,
}

impl BlockGenerators {
    fn new(realization: &LiftedRealization, len: usize, matrix: CountedMatrix) -> Result<Self> {
        let order = realization.order();
        if order == 0 || order > MAX_COUNTED_ORDER {
            return Err(Error::argument(
                "G",
                format!("state-space inertia counts need 1 ≤ n ≤ {MAX_COUNTED_ORDER} states, got {order}"),
            ));
        }
        if len == 0 {
            return Err(Error::argument("G", "is empty (N = 0)"));
        }
        if let Some(h) = realization.horizon() {
            if h != len {
                return Err(Error::argument("G", format!("has {len} samples, the time-varying horizon is {h}")));
            }
        }
        let (m, p) = (realization.inputs(), realization.outputs());
        let width = match matrix {
            CountedMatrix::NegatedGram => p + m,
            _ if m != p => return Err(not_square("G", "G + Gᵀ", m, p)),
            _ => p,
        };
        Ok(BlockGenerators { order, len, width, c_rows: p, matrix, realization: realization.clone() })
    }

    /// Loads sample `i` (module docs): for s(G + Gᵀ), c̃ = s C_l(i), b̃ = B_i,
    /// δ̃ = s(D_l(i) + D_l(i)ᵀ) − σI; for K, c̃ = [C_l(i); 0], b̃ = [0 B_i],
    /// δ̃ = [I D_l(i); D_l(i)ᵀ γ²I] with γ² = −σ.
    fn load<const K: usize, T: Field>(&self, i: usize, sigma: T, out: &mut BlockCoefficients<K, T>) {
        let s = self.realization.at(i);
        let (m, p, w) = (self.realization.inputs(), self.realization.outputs(), self.width);
        out.a = std::array::from_fn(|r| std::array::from_fn(|j| s.a[r * K + j]));
        let b_col = |col: usize| -> [T; K] { std::array::from_fn(|r| T::constant(s.b[r * m + col])) };
        let identity = |r: usize, q: usize| if r == q { 1.0 } else { 0.0 };
        match self.matrix {
            CountedMatrix::NegatedGram => {
                for r in 0..w {
                    out.c[r] = if r < p { std::array::from_fn(|j| s.c_l[r * K + j]) } else { [0.0; K] };
                    out.b[r] = if r < p { [T::zero(); K] } else { b_col(r - p) };
                    for q in 0..w {
                        out.delta[r * w + q] = match (r < p, q < p) {
                            (true, true) => T::constant(identity(r, q)),
                            (true, false) => T::constant(s.d_l[r * m + q - p]),
                            (false, true) => T::constant(s.d_l[q * m + r - p]),
                            (false, false) => T::constant(0.0) - sigma * T::constant(identity(r, q)),
                        };
                    }
                }
            }
            matrix => {
                let sign = matrix.sign();
                for r in 0..w {
                    out.c[r] = std::array::from_fn(|j| sign * s.c_l[r * K + j]);
                    out.b[r] = b_col(r);
                    for q in 0..w {
                        out.delta[r * w + q] = T::constant(sign * (s.d_l[r * m + q] + s.d_l[q * m + r]))
                            - sigma * T::constant(identity(r, q));
                    }
                }
            }
        }
    }
}

/// The scalar LDLᵀ pivots of the block matrix (the symmetric part or K, by the generators),
/// `width` a sample in the order of the module docs, passed to `pivot` with the size of the
/// terms each came from (as in [`symmetric_pivots`]); stops (false) when `pivot` returns false.
#[inline(always)]
fn block_pivots<const K: usize, T: Field>(
    gen: &BlockGenerators,
    sigma: T,
    mut pivot: impl FnMut(T, f64) -> bool,
) -> bool {
    let w = gen.width;
    let mut co = BlockCoefficients::<K, T> {
        a: [[0.0; K]; K],
        c: vec![[0.0; K]; w],
        b: vec![[T::zero(); K]; w],
        delta: vec![T::zero(); w * w],
    };
    let varying = gen.realization.horizon().is_some();
    gen.load(0, sigma, &mut co);
    let mut p = [[T::zero(); K]; K];
    let mut h = vec![[T::zero(); K]; w];
    let mut v = vec![[T::zero(); K]; w];
    let mut dm = vec![T::zero(); w * w];
    let mut scale = vec![0.0; w];
    for i in 0..gen.len {
        if varying && i > 0 {
            gen.load(i, sigma, &mut co);
        }
        // Only the first `rows` rows of c̃ are nonzero (p of K's p + m): H, c̃ H and A H vanish
        // beyond them.
        let rows = gen.c_rows;
        for (hr, cr) in h.iter_mut().zip(&co.c).take(rows) {
            *hr = times_constant(&p, cr);
        }
        for r in 0..w {
            for q in 0..w {
                dm[r * w + q] =
                    if r < rows && q < rows { co.delta[r * w + q] - dot(&co.c[r], &h[q]) } else { co.delta[r * w + q] };
            }
            scale[r] = co.delta[r * w + r].value().abs() + if r < rows { abs_quadratic(&p, &co.c[r]) } else { 0.0 };
        }
        for r in 0..w {
            if r < rows {
                let ah = mat_vec(&co.a, &h[r]);
                v[r] = std::array::from_fn(|k| co.b[r][k] - ah[k]);
            } else {
                v[r] = co.b[r];
            }
        }
        p = congruence(&co.a, &p);
        for r in 0..w {
            let d = dm[r * w + r];
            if !pivot(d, scale[r]) {
                return false;
            }
            let inv = T::constant(1.0) / d;
            let vr = v[r];
            for q in r + 1..w {
                let f = dm[r * w + q] * inv;
                scale[q] += dm[r * w + q].value().abs() * f.value().abs();
                for t in r + 1..w {
                    dm[q * w + t] = dm[q * w + t] - f * dm[r * w + t];
                }
                v[q] = std::array::from_fn(|k| v[q][k] - f * vr[k]);
            }
            let vd: [T; K] = std::array::from_fn(|k| vr[k] * inv);
            p = std::array::from_fn(|a| std::array::from_fn(|b| p[a][b] + vd[a] * vr[b]));
        }
    }
    true
}

fn block_sweep<const K: usize>(gen: &BlockGenerators, sigma: f64) -> Option<usize> {
    let mut c = NegativePivots::default();
    block_pivots::<K, f64>(gen, sigma, |d, s| c.visit(d, s)).then_some(c.negative)
}

fn block_laguerre<const K: usize>(gen: &BlockGenerators, sigma: f64) -> Option<(f64, f64)> {
    let mut sums = LaguerreSums::default();
    let complete = block_pivots::<K, Jet>(gen, Jet::variable(sigma), |d, s| sums.visit(d, s));
    sums.result(complete)
}

/// The error for λ(G + Gᵀ) of a non-square G (m inputs, p outputs).
pub(crate) fn not_square(argument: &str, what: &str, inputs: usize, outputs: usize) -> Error {
    Error::argument(
        argument,
        format!(
            "{what} needs a square plant (as many inputs as outputs); this one has m = {inputs} input(s) and \
             p = {outputs} output(s) (S² alone is defined: use s2_bounds)"
        ),
    )
}

/// ‖G‖₂ ≤ Σ_k ‖g_k‖_F for the block lower-triangular Toeplitz G of the p×m Markov matrices in
/// `markov` (G = Σ_k S^k ⊗ g_k with ‖S^k‖ ≤ 1); Σ|g_k| = ‖G‖₁ for one input and one output.
pub fn block_norm_bound(markov: &[f64], outputs: usize, inputs: usize) -> f64 {
    markov.chunks_exact(outputs * inputs).map(|g| g.iter().map(|v| v * v).sum::<f64>().sqrt()).sum()
}

#[derive(Debug, Clone)]
enum Kernel {
    /// One input, one output, time-invariant: the scalar recursion, two (K) or one pivot a sample.
    Scalar(Generators),
    /// Anything else: the block recursion.
    Block(BlockGenerators),
}

/// Counts of M − σI from the realisation, M one of [`CountedMatrix`].
#[derive(Debug, Clone)]
pub struct StateSpaceCount {
    kernel: Kernel,
    matrix: CountedMatrix,
    norm: f64,
    dim: usize,
}

impl StateSpaceCount {
    /// The count of `matrix` over N = `markov.len()` samples of the G whose first column is
    /// `markov`; a bound on ‖M‖ sizes the shift nudges: ‖G + Gᵀ‖₁ = 2 Σ|g_k|, and
    /// ‖G‖₁² ≥ ‖GᵀG‖.
    ///
    /// A plant with several inputs or outputs goes to the block recursion with
    /// [`block_norm_bound`] for ‖G‖ (`markov` holding N Markov matrices of p×m).
    pub fn new(realization: &LiftedRealization, markov: &[f64], matrix: CountedMatrix) -> Result<Self> {
        if !realization.is_siso_invariant() {
            let (m, p) = (realization.inputs(), realization.outputs());
            if markov.len() % (m * p) != 0 {
                return Err(Error::argument("G", format!("{} entries are not whole {p}×{m} blocks", markov.len())));
            }
            return StateSpaceCount::blocks(
                realization,
                markov.len() / (m * p),
                block_norm_bound(markov, p, m),
                matrix,
            );
        }
        let norm = match matrix {
            CountedMatrix::SymmetricPart | CountedMatrix::NegatedSymmetricPart => 2.0 * norm1(markov),
            CountedMatrix::NegatedGram => norm1(markov).powi(2),
        };
        let gen = Generators::new(realization, markov.len())?;
        let dim = gen.len;
        Ok(StateSpaceCount { kernel: Kernel::Scalar(gen), matrix, norm, dim })
    }

    /// The count of `matrix` by the block recursion over `len` samples (the horizon of a
    /// time-varying realisation), any m, p (m = p for the symmetric parts); `g_norm` estimates
    /// ‖G‖₂ (it only sizes the shift nudges: ‖G + Gᵀ‖ ≤ 2‖G‖, ‖GᵀG‖ = ‖G‖²).
    pub fn blocks(realization: &LiftedRealization, len: usize, g_norm: f64, matrix: CountedMatrix) -> Result<Self> {
        let gen = BlockGenerators::new(realization, len, matrix)?;
        let (norm, dim) = match matrix {
            CountedMatrix::NegatedGram => (g_norm * g_norm, len * realization.inputs()),
            _ => (2.0 * g_norm, len * realization.outputs()),
        };
        Ok(StateSpaceCount { kernel: Kernel::Block(gen), matrix, norm, dim })
    }
}

/// ‖G‖₁ = Σ|g_k| of the lower-triangular Toeplitz G with first column `markov`.
fn norm1(markov: &[f64]) -> f64 {
    markov.iter().map(|v| v.abs()).sum()
}

impl InertiaCount for StateSpaceCount {
    fn describe(&self) -> &'static str {
        match self.matrix {
            CountedMatrix::SymmetricPart => "the state-space inertia count of G + Gᵀ − σI",
            CountedMatrix::NegatedSymmetricPart => "the state-space inertia count of −(G + Gᵀ) − σI",
            CountedMatrix::NegatedGram => "the state-space count of the singular values of G above γ",
        }
    }

    fn dim(&self) -> usize {
        self.dim
    }

    fn norm(&self) -> f64 {
        self.norm
    }

    fn sweep(&mut self, sigma: f64) -> Option<usize> {
        match (&self.kernel, self.matrix) {
            (Kernel::Block(gen), _) => by_order!(gen, block_sweep(sigma)),
            (Kernel::Scalar(gen), CountedMatrix::NegatedGram) => by_order!(gen, gram_sweep(sigma)),
            (Kernel::Scalar(gen), m) => by_order!(gen, symmetric_sweep(m.sign(), sigma)),
        }
    }

    fn laguerre_sums(&mut self, sigma: f64) -> Option<(f64, f64)> {
        match (&self.kernel, self.matrix) {
            (Kernel::Block(gen), _) => by_order!(gen, block_laguerre(sigma)),
            (Kernel::Scalar(gen), CountedMatrix::NegatedGram) => by_order!(gen, gram_laguerre(sigma)),
            (Kernel::Scalar(gen), m) => by_order!(gen, symmetric_laguerre(m.sign(), sigma)),
        }
    }
}

/// Whether the realisation has a state-space count ([`MAX_COUNTED_ORDER`]).
pub fn has_state_space_count(realization: &LiftedRealization) -> bool {
    (1..=MAX_COUNTED_ORDER).contains(&realization.order())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lifted::{lower_toeplitz, LinearOperator};
    use crate::plant::StateSpace;
    use crate::spectral::inertia::levinson::{toeplitz_norm1, ToeplitzCount};
    use crate::spectral::inertia::InertiaCount;
    use faer::{Mat, Side};

    fn plant(order: usize, seed: u64, d: f64) -> StateSpace {
        crate::plant::random_stable_plant(order, seed, d)
    }

    /// Sorted eigenvalues of G + Gᵀ and squared singular values of G (dense, faer).
    fn dense(g: &[f64]) -> (Vec<f64>, Vec<f64>) {
        let n = g.len();
        let gm = lower_toeplitz(g).unwrap();
        let sym = Mat::from_fn(n, n, |i, j| gm[(i, j)] + gm[(j, i)]);
        let mut eig = sym.self_adjoint_eigenvalues(Side::Lower).unwrap();
        eig.sort_by(f64::total_cmp);
        let mut sv: Vec<f64> = gm.singular_values().unwrap().iter().map(|s| s * s).collect();
        sv.sort_by(f64::total_cmp);
        (eig, sv)
    }

    /// Shifts between consecutive values (and beyond both ends), skipping near-ties; placed at
    /// 0.3 of each gap, not the middle, where a symmetric 2×2 has a zero pivot.
    fn separating_shifts(values: &[f64]) -> Vec<f64> {
        let n = values.len();
        let spread = values[n - 1] - values[0] + 1.0;
        let mut out = vec![values[0] - 0.1 * spread, values[n - 1] + 0.1 * spread];
        for i in 1..n {
            if values[i] - values[i - 1] > 1e-7 * spread {
                out.push(0.7 * values[i - 1] + 0.3 * values[i]);
            }
        }
        out
    }

    /// How many of `values` lie below `x`.
    fn below(values: &[f64], x: f64) -> usize {
        values.iter().filter(|&&v| v < x).count()
    }

    #[test]
    fn symmetric_counts_match_dense_eigenvalues_and_levinson() {
        for seed in 0..40u64 {
            let order = 1 + seed as usize % MAX_COUNTED_ORDER;
            let n = [1usize, 2, 7, 40, 150][seed as usize % 5];
            let p = plant(order, seed, if seed % 3 == 0 { 0.4 } else { 0.0 });
            let op = crate::lifted::LiftedOperator::from_plant(&p, n).unwrap();
            let real = op.realization().unwrap();
            let g = op.markov_blocks().unwrap();
            let (eig, _) = dense(g);
            let t = crate::spectral::symmetric_part_column(g);
            let norm = toeplitz_norm1(&t);
            let mut lower = StateSpaceCount::new(real, g, CountedMatrix::SymmetricPart).unwrap();
            let mut upper = StateSpaceCount::new(real, g, CountedMatrix::NegatedSymmetricPart).unwrap();
            let mut levinson = ToeplitzCount::new(&t).unwrap();
            for sigma in separating_shifts(&eig) {
                let c = lower.count(sigma).unwrap();
                assert!((c.shift - sigma).abs() <= 1e-9 * norm, "seed {seed}: nudged far");
                assert_eq!(c.negative, below(&eig, c.shift), "seed {seed} n {n} order {order} σ {sigma}");
                let l = levinson.count(sigma).unwrap();
                assert_eq!(l.negative, below(&eig, l.shift), "seed {seed}: Levinson");
                // −(G + Gᵀ) has as many eigenvalues below −σ as G + Gᵀ has above σ.
                let u = upper.count(-sigma).unwrap();
                assert_eq!(u.negative, n - below(&eig, -u.shift), "seed {seed}: negated");
            }
        }
    }

    #[test]
    fn gram_counts_match_dense_singular_values() {
        for seed in 0..40u64 {
            let order = 1 + seed as usize % MAX_COUNTED_ORDER;
            let n = [1usize, 3, 8, 50, 120][seed as usize % 5];
            let p = plant(order, seed + 1000, if seed % 2 == 0 { -0.7 } else { 0.0 });
            let op = crate::lifted::LiftedOperator::from_plant(&p, n).unwrap();
            let (_, sv) = dense(op.markov_blocks().unwrap());
            let mut count = StateSpaceCount::new(
                op.realization().unwrap(),
                op.markov_blocks().unwrap(),
                CountedMatrix::NegatedGram,
            )
            .unwrap();
            for gamma2 in separating_shifts(&sv) {
                let c = count.count(-gamma2).unwrap();
                // Squared singular values above γ² = −shift.
                assert_eq!(c.negative, n - below(&sv, -c.shift), "seed {seed} n {n} order {order} γ² {gamma2}");
            }
        }
    }

    #[test]
    fn laguerre_sums_match_dense_eigenvalues() {
        // S₁ = Σ 1/(λ_i − σ), S₂ = Σ 1/(λ_i − σ)² below λ_min, for G + Gᵀ, −(G + Gᵀ), −GᵀG.
        for seed in 0..16u64 {
            let order = 1 + seed as usize % MAX_COUNTED_ORDER;
            let n = [5usize, 30, 90][seed as usize % 3];
            let p = plant(order, seed + 77, if seed % 2 == 0 { 0.3 } else { 0.0 });
            let op = crate::lifted::LiftedOperator::from_plant(&p, n).unwrap();
            let real = op.realization().unwrap();
            let (eig, sv) = dense(op.markov_blocks().unwrap());
            let neg_eig: Vec<f64> = eig.iter().rev().map(|v| -v).collect();
            let neg_sv: Vec<f64> = sv.iter().rev().map(|v| -v).collect();
            let mut counters: [(Box<dyn InertiaCount>, &[f64]); 3] = [
                (
                    Box::new(
                        StateSpaceCount::new(real, op.markov_blocks().unwrap(), CountedMatrix::SymmetricPart).unwrap(),
                    ),
                    &eig,
                ),
                (
                    Box::new(
                        StateSpaceCount::new(real, op.markov_blocks().unwrap(), CountedMatrix::NegatedSymmetricPart)
                            .unwrap(),
                    ),
                    &neg_eig,
                ),
                (
                    Box::new(
                        StateSpaceCount::new(real, op.markov_blocks().unwrap(), CountedMatrix::NegatedGram).unwrap(),
                    ),
                    &neg_sv,
                ),
            ];
            for (counter, values) in counters.iter_mut() {
                let spread = values[n - 1] - values[0] + 1.0;
                for sigma in [values[0] - 0.3 * spread, values[0] - 1e-3 * spread] {
                    let (s1, s2) = counter.laguerre_sums(sigma).expect("below λ_min");
                    let e1: f64 = values.iter().map(|l| 1.0 / (l - sigma)).sum();
                    let e2: f64 = values.iter().map(|l| (l - sigma).powi(-2)).sum();
                    assert!((s1 - e1).abs() <= 1e-8 * e1, "seed {seed} {}: S₁ {s1} vs {e1}", counter.describe());
                    assert!((s2 - e2).abs() <= 1e-8 * e2, "seed {seed} {}: S₂ {s2} vs {e2}", counter.describe());
                }
                // Above λ_min some pivot is negative: no sums.
                assert!(counter.laguerre_sums(0.5 * (values[0] + values[n - 1])).is_none(), "seed {seed}");
            }
        }
    }

    /// Sorted eigenvalues of G + Gᵀ (when square) and squared singular values of any dense G.
    fn dense_of(gm: &Mat<f64>) -> (Option<Vec<f64>>, Vec<f64>) {
        let eig = (gm.nrows() == gm.ncols()).then(|| {
            let n = gm.nrows();
            let sym = Mat::from_fn(n, n, |i, j| gm[(i, j)] + gm[(j, i)]);
            let mut eig = sym.self_adjoint_eigenvalues(Side::Lower).unwrap();
            eig.sort_by(f64::total_cmp);
            eig
        });
        let mut sv: Vec<f64> = gm.singular_values().unwrap().iter().map(|s| s * s).collect();
        sv.resize(gm.ncols(), 0.0); // GᵀG has ncols eigenvalues; the missing ones are 0
        sv.sort_by(f64::total_cmp);
        (eig, sv)
    }

    /// Random MIMO (m, p ≤ 3, n ≤ 6, with and without D) and time-varying operators.
    fn block_operators() -> Vec<(String, crate::lifted::LiftedOperator)> {
        use crate::lifted::{LiftedOperator, Method};
        use crate::plant::{random_stable_mimo, TimeVaryingStateSpace};
        let mut out = Vec::new();
        for seed in 0..18u64 {
            let (n, m, p) = (1 + seed as usize % 6, 1 + (seed as usize / 2) % 3, 1 + (seed as usize / 3) % 3);
            if m == 1 && p == 1 {
                continue;
            }
            let samples = [1usize, 4, 17, 40][seed as usize % 4];
            let plant = random_stable_mimo(n, m, p, seed + 500, seed % 2 == 0);
            out.push((
                format!("mimo seed {seed} n {n} m {m} p {p} N {samples}"),
                LiftedOperator::from_plant(&plant, samples).unwrap(),
            ));
        }
        for seed in 0..8u64 {
            let (n, m, p) = (1 + seed as usize % 4, 1 + seed as usize % 3, 1 + (seed as usize / 2) % 3);
            let ltv = TimeVaryingStateSpace::random_stable(n, m, p, 6 + 7 * seed as usize, seed + 40);
            out.push((
                format!("ltv seed {seed} n {n} m {m} p {p}"),
                LiftedOperator::from_time_varying(&ltv, Method::Recursion).unwrap(),
            ));
        }
        out
    }

    fn block_count(op: &crate::lifted::LiftedOperator, matrix: CountedMatrix) -> StateSpaceCount {
        let real = op.realization().unwrap();
        match op.markov_blocks() {
            Some(g) => StateSpaceCount::new(real, g, matrix).unwrap(),
            None => StateSpaceCount::blocks(real, op.horizon(), 1.0, matrix).unwrap(),
        }
    }

    #[test]
    fn block_counts_match_dense_mimo_and_time_varying() {
        for (name, op) in block_operators() {
            let (eig, sv) = dense_of(&op.to_dense().unwrap());
            let mut gram = block_count(&op, CountedMatrix::NegatedGram);
            assert_eq!(gram.dim(), op.cols());
            for gamma2 in separating_shifts(&sv) {
                let c = gram.count(-gamma2).unwrap();
                assert_eq!(c.negative, op.cols() - below(&sv, -c.shift), "{name}: γ² {gamma2}");
            }
            let Some(eig) = eig.filter(|_| op.inputs() == op.outputs()) else {
                let real = op.realization().unwrap();
                let err = StateSpaceCount::blocks(real, op.horizon(), 1.0, CountedMatrix::SymmetricPart).unwrap_err();
                assert!(err.to_string().contains(&format!("m = {}", op.inputs())), "{name}: {err}");
                continue;
            };
            let mut lower = block_count(&op, CountedMatrix::SymmetricPart);
            let mut upper = block_count(&op, CountedMatrix::NegatedSymmetricPart);
            let dim = op.rows();
            for sigma in separating_shifts(&eig) {
                let c = lower.count(sigma).unwrap();
                assert_eq!(c.negative, below(&eig, c.shift), "{name}: σ {sigma}");
                let u = upper.count(-sigma).unwrap();
                assert_eq!(u.negative, dim - below(&eig, -u.shift), "{name}: negated σ {sigma}");
            }
        }
    }

    #[test]
    fn block_laguerre_sums_match_dense() {
        for (name, op) in block_operators().into_iter().filter(|(_, op)| op.horizon() > 1) {
            let (eig, sv) = dense_of(&op.to_dense().unwrap());
            let neg_sv: Vec<f64> = sv.iter().rev().map(|v| -v).collect();
            let mut cases: Vec<(StateSpaceCount, Vec<f64>)> =
                vec![(block_count(&op, CountedMatrix::NegatedGram), neg_sv)];
            if let Some(eig) = eig.filter(|_| op.inputs() == op.outputs()) {
                cases.push((block_count(&op, CountedMatrix::SymmetricPart), eig));
            }
            for (mut counter, values) in cases {
                let n = values.len();
                let spread = values[n - 1] - values[0] + 1.0;
                let sigma = values[0] - 0.2 * spread;
                let (s1, s2) = counter.laguerre_sums(sigma).expect("below λ_min");
                let e1: f64 = values.iter().map(|l| 1.0 / (l - sigma)).sum();
                let e2: f64 = values.iter().map(|l| (l - sigma).powi(-2)).sum();
                assert!((s1 - e1).abs() <= 1e-8 * e1 && (s2 - e2).abs() <= 1e-8 * e2, "{name}: {s1} {s2} vs {e1} {e2}");
            }
        }
    }

    #[test]
    fn orders_beyond_the_kernels_are_refused() {
        let p = plant(MAX_COUNTED_ORDER + 1, 3, 0.0);
        let op = crate::lifted::LiftedOperator::from_plant(&p, 10).unwrap();
        let real = op.realization().unwrap();
        assert!(!has_state_space_count(real));
        assert!(matches!(
            StateSpaceCount::new(real, op.markov_blocks().unwrap(), CountedMatrix::SymmetricPart),
            Err(Error::Argument { .. })
        ));
    }
}
