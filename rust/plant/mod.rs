//! The discrete plants of the lifted model, eq. 3 of the paper generalised to m inputs and p
//! outputs:
//!
//! ```text
//! x(t+1) = A x(t) + B u(t),   y(t) = C x(t) + D u(t),   x(0) = x0,
//! ```
//!
//! with A n×n, B n×m, C p×n, D p×m — constant ([`StateSpace`]) or one set per sample
//! ([`TimeVaryingStateSpace`]). Each has a relative degree l (eq. 6: the least lag with a
//! nonzero Markov matrix, the same for every channel), a free response d (eq. 12) and the
//! lifted simulation Y = G U + d (eq. 12) with time-major stacked signals
//! `U = [u(0); …; u(N−1)]` (N·m entries) and `Y = [y(l); …; y(l+N−1)]` (N·p entries). Both
//! reduce to a [`LiftedRealization`], the recursion that every product, law and bound runs on.
//!
//! **Channels with different relative degrees.** l is the least lag at which *any* channel
//! responds. An output channel that responds only later has zero rows in the leading block
//! g_l, so G is singular (rank deficient) there; laws that need G + Gᵀ > 0 or an invertible G
//! then fail their own checks, while the gradient and norm-optimal laws still converge on the
//! reachable part. A plant whose every Markov matrix is zero has no lifted model and is refused.

mod chunked;
mod realization;
mod time_varying;

pub(crate) use chunked::{chunk, segment_lengths, Lanes, CHUNKS};
pub use chunked::{Inputs, Simulation, CHUNKED_MIN_SAMPLES};
pub(crate) use realization::{
    dispatch, dot, dot_real, fixed_rows, flush_tiny, reals, sum_real, AnySize, Fixed, FixedSize, Kernel, Real,
};
pub use realization::{Input, LiftedRealization, Output, Sample, SisoMatrices, STATE_FLUSH};
pub use time_varying::TimeVaryingStateSpace;

use nalgebra::DMatrix;

use crate::error::{all_finite, ensure_finite, Error, Result};

/// A Markov matrix `C A^(s-1) B` counts as zero in [`StateSpace::relative_degree`] when
/// `‖C A^(s-1) B‖_F <= RELATIVE_DEGREE_RTOL * ‖C‖_F ‖A^(s-1) B‖_F` (for one input and one
/// output: when the cosine of the angle between `Cᵀ` and `A^(s-1) B` is below this tolerance).
/// `D` counts as zero only when exactly 0.
pub const RELATIVE_DEGREE_RTOL: f64 = 1e-12;

/// [`StateSpace::from_continuous`] refuses `‖[A B]·dt‖₁` beyond this (about 2⁴⁰ times the
/// range where the ZOH series converges without squaring).
pub const ZOH_MAX_NORM: f64 = 1e12;

/// The dimensions (n states, m inputs, p outputs) of a plant.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Dimensions {
    pub states: usize,
    pub inputs: usize,
    pub outputs: usize,
}

impl Dimensions {
    /// n, m, p from the flat lengths of row-major A (n×n), B (n×m), C (p×n), D (p×m), with
    /// n = `states`; each mismatch is an error naming the matrix and the shapes.
    pub fn from_lengths(states: usize, a: usize, b: usize, c: usize, d: usize, inputs: usize) -> Result<Self> {
        let n = states;
        if n == 0 {
            return Err(Error::argument("A", "is empty; the plant needs at least one state"));
        }
        if inputs == 0 {
            return Err(Error::argument("B", "has no columns; the plant needs at least one input"));
        }
        if a != n * n {
            return Err(Error::argument("A", format!("has {a} entries, expected {n}×{n} = {}", n * n)));
        }
        if b != n * inputs {
            return Err(Error::argument("B", format!("has {b} entries, expected {n}×{inputs} = {}", n * inputs)));
        }
        if c == 0 || c % n != 0 {
            return Err(Error::argument("C", format!("has {c} entries, expected p×{n} for some p ≥ 1 (n = {n})")));
        }
        let outputs = c / n;
        if d != outputs * inputs {
            return Err(Error::argument(
                "D",
                format!("has {d} entries, expected {outputs}×{inputs} = {} (p outputs × m inputs)", outputs * inputs),
            ));
        }
        Ok(Dimensions { states: n, inputs, outputs })
    }
}

/// A discrete-time state-space model (eq. 3) with m inputs and p outputs.
#[derive(Debug, Clone, PartialEq)]
pub struct StateSpace {
    a: DMatrix<f64>,
    b: DMatrix<f64>,
    c: DMatrix<f64>,
    d: DMatrix<f64>,
    dt: Option<f64>,
}

pub(crate) fn check_dt(dt: Option<f64>) -> Result<()> {
    match dt {
        Some(v) if !(v.is_finite() && v > 0.0) => {
            Err(Error::argument("dt", format!("must be a finite positive sampling time, got {v}")))
        }
        _ => Ok(()),
    }
}

impl StateSpace {
    /// Builds the plant from row-major `a` (n×n), `b` (n×m), `c` (p×n) and `d` (p×m), with
    /// n = `states` and m = `inputs` (p follows from `c`).
    pub fn new(a: &[f64], b: &[f64], c: &[f64], d: &[f64], inputs: usize, dt: Option<f64>) -> Result<Self> {
        let states = (a.len() as f64).sqrt().round() as usize;
        if states * states != a.len() {
            return Err(Error::argument("A", format!("has {} entries, which is not n×n for any n", a.len())));
        }
        let dims = Dimensions::from_lengths(states, a.len(), b.len(), c.len(), d.len(), inputs)?;
        ensure_finite("A", a)?;
        ensure_finite("B", b)?;
        ensure_finite("C", c)?;
        ensure_finite("D", d)?;
        check_dt(dt)?;
        let Dimensions { states: n, inputs: m, outputs: p } = dims;
        Ok(StateSpace {
            a: DMatrix::from_row_slice(n, n, a),
            b: DMatrix::from_row_slice(n, m, b),
            c: DMatrix::from_row_slice(p, n, c),
            d: DMatrix::from_row_slice(p, m, d),
            dt,
        })
    }

    /// The single-input single-output plant of eq. 3: `a` row-major n×n, `b` and `c` of
    /// length n, `d` a scalar.
    pub fn siso(a: &[f64], b: &[f64], c: &[f64], d: f64, dt: Option<f64>) -> Result<Self> {
        if b.is_empty() {
            return Err(Error::argument("B", "is empty; the plant needs at least one state"));
        }
        if c.len() != b.len() {
            return Err(Error::argument("C", format!("has {} entries, expected {}", c.len(), b.len())));
        }
        StateSpace::new(a, b, c, &[d], 1, dt)
    }

    /// Zero-order-hold discretisation of the continuous model ẋ = A x + B u, y = C x + D u:
    /// `[[Ad, Bd], [0, I]] = exp([[A, B], [0, 0]] dt)`, C and D unchanged. Arguments as in
    /// [`StateSpace::new`].
    pub fn from_continuous(a: &[f64], b: &[f64], c: &[f64], d: &[f64], inputs: usize, dt: f64) -> Result<Self> {
        check_dt(Some(dt))?;
        let continuous = StateSpace::new(a, b, c, d, inputs, None)?;
        let (n, m) = (continuous.order(), continuous.inputs());
        let mut augmented = DMatrix::<f64>::zeros(n + m, n + m);
        augmented.view_mut((0, 0), (n, n)).copy_from(&(&continuous.a * dt));
        augmented.view_mut((0, n), (n, m)).copy_from(&(&continuous.b * dt));
        // Guard the exponential: a non-finite or enormous A·dt is a units mistake, and
        // nalgebra's scaling and squaring does not terminate on such input (found by fuzzing).
        let norm1 = (0..n + m).map(|j| augmented.column(j).iter().map(|v| v.abs()).sum::<f64>()).fold(0.0, f64::max);
        if norm1.is_nan() || norm1 > ZOH_MAX_NORM {
            return Err(Error::argument(
                "dt",
                format!(
                    "‖[A B]·dt‖₁ = {norm1:e} exceeds {ZOH_MAX_NORM:e}: the sampling time is far too \
                     long for these dynamics (or A, B are in the wrong units)"
                ),
            ));
        }
        let phi = augmented.exp();
        if phi.iter().any(|v| !v.is_finite()) {
            return Err(Error::Numerical(
                "the matrix exponential of [[A, B], [0, 0]]·dt overflowed; A·dt is too large".into(),
            ));
        }
        let ad = row_major(&phi.view((0, 0), (n, n)).into_owned());
        let bd = row_major(&phi.view((0, n), (n, m)).into_owned());
        StateSpace::new(&ad, &bd, c, d, m, Some(dt))
    }

    /// [`StateSpace::from_continuous`] for one input and one output: `a` row-major n×n, `b`
    /// and `c` of length n, `d` a scalar.
    pub fn siso_from_continuous(a: &[f64], b: &[f64], c: &[f64], d: f64, dt: f64) -> Result<Self> {
        StateSpace::from_continuous(a, b, c, &[d], 1, dt)
    }

    /// Number of states n.
    pub fn order(&self) -> usize {
        self.a.nrows()
    }

    /// Number of inputs m.
    pub fn inputs(&self) -> usize {
        self.b.ncols()
    }

    /// Number of outputs p.
    pub fn outputs(&self) -> usize {
        self.c.nrows()
    }

    /// (n, m, p).
    pub fn dimensions(&self) -> Dimensions {
        Dimensions { states: self.order(), inputs: self.inputs(), outputs: self.outputs() }
    }

    /// The sampling time, if one was given.
    pub fn dt(&self) -> Option<f64> {
        self.dt
    }

    /// A, B, C, D as nalgebra matrices.
    pub fn matrices(&self) -> (&DMatrix<f64>, &DMatrix<f64>, &DMatrix<f64>, &DMatrix<f64>) {
        (&self.a, &self.b, &self.c, &self.d)
    }

    /// Relative degree l of eq. 6: 0 when D ≠ 0, else the least s ≥ 1 with C A^(s-1) B ≠ 0
    /// (see [`RELATIVE_DEGREE_RTOL`]). By Cayley–Hamilton s ≤ n when it exists; when
    /// C A^(s-1) B = 0 for s = 1 … n the transfer function is zero and this is an error.
    pub fn relative_degree(&self) -> Result<usize> {
        if self.d.iter().any(|v| *v != 0.0) {
            return Ok(0);
        }
        let c_norm = self.c.norm();
        let mut v = self.b.clone(); // A^(s-1) B
        for s in 1..=self.order() {
            let g = &self.c * &v;
            if g.iter().any(|x| !x.is_finite()) {
                return Err(Error::Numerical(format!("C A^{} B is not finite", s - 1)));
            }
            if g.norm() > RELATIVE_DEGREE_RTOL * c_norm * v.norm() {
                return Ok(s);
            }
            v = &self.a * v;
        }
        Err(zero_transfer(self.order()))
    }

    /// The realisation that generates the lifted map of eq. 12 sample by sample.
    pub fn lifted_realization(&self) -> Result<LiftedRealization> {
        let l = self.relative_degree()?;
        let (c_l, d_l) = if l == 0 {
            (self.c.clone(), self.d.clone())
        } else {
            let c_lm1 = &self.c * self.a.pow((l - 1) as u32);
            let d_l = &c_lm1 * &self.b;
            (&c_lm1 * &self.a, d_l)
        };
        let c_l = row_major(&c_l);
        ensure_finite("plant", &c_l)?;
        Ok(LiftedRealization::invariant(
            self.dimensions(),
            l,
            row_major(&self.a),
            row_major(&self.b),
            c_l,
            row_major(&d_l),
        ))
    }

    /// g_l … g_(l+count-1), the first block column of G (eq. 14): `count` Markov matrices,
    /// each p×m row-major.
    pub fn markov_parameters(&self, count: usize) -> Result<Vec<f64>> {
        positive("n", count)?;
        self.lifted_realization()?.markov_parameters(count)
    }

    /// d of eq. 12: y(t) for t = l … l+count-1 from the initial state `x0` with zero input
    /// (count·p entries, time-major).
    pub fn free_response(&self, x0: &[f64], count: usize) -> Result<Vec<f64>> {
        positive("n", count)?;
        self.lifted_realization()?.free_response(x0, count)
    }

    /// Y = G U + d of eq. 12: the outputs y(l) … y(l+N-1) for the inputs u(0) … u(N-1)
    /// (time-major, N·m entries in, N·p out).
    pub fn simulate(&self, u: &[f64], x0: &[f64]) -> Result<Vec<f64>> {
        self.lifted_realization()?.simulate(u, x0)
    }
}

/// The row-major entries of `m`.
pub(crate) fn row_major(m: &DMatrix<f64>) -> Vec<f64> {
    m.transpose().as_slice().to_vec()
}

pub(crate) fn zero_transfer(order: usize) -> Error {
    Error::argument(
        "plant",
        format!(
            "has no relative degree: D = 0 and C A^(s-1) B = 0 for s = 1 … {order} (the transfer \
             function is zero), so the lifted matrix G of eq. 14 is zero"
        ),
    )
}

pub(crate) fn positive(argument: &str, value: usize) -> Result<()> {
    if value == 0 {
        Err(Error::argument(argument, "must be a positive number of samples, got 0"))
    } else {
        Ok(())
    }
}

pub(crate) fn ensure_output_finite(y: &[f64]) -> Result<()> {
    if all_finite(y) {
        Ok(())
    } else {
        Err(Error::Numerical("the simulation overflowed: the plant is unstable over this horizon".into()))
    }
}

/// A tiny deterministic generator for the crate's unit tests (xorshift, uniform in [−1, 1]).
#[cfg(test)]
pub(crate) fn test_rng(seed: u64) -> impl FnMut() -> f64 {
    let mut s = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
    move || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    }
}

/// A stable A for tests: uniform entries scaled to a Gershgorin bound of 0.5–0.95.
#[cfg(test)]
pub(crate) fn random_stable_a(order: usize, next: &mut impl FnMut() -> f64) -> Vec<f64> {
    let mut a: Vec<f64> = (0..order * order).map(|_| next()).collect();
    let rowsum = (0..order).map(|i| (0..order).map(|j| a[i * order + j].abs()).sum::<f64>()).fold(0.0, f64::max);
    let target = 0.5 + 0.45 * (next() + 1.0) / 2.0;
    a.iter_mut().for_each(|v| *v *= target / rowsum);
    a
}

/// Random stable plants for the crate's unit tests: A scaled to a Gershgorin bound of
/// 0.5–0.95 (so spectral radius < 1), B, C uniform in [−1, 1], D = `d`; deterministic in `seed`.
#[cfg(test)]
pub(crate) fn random_stable_plant(order: usize, seed: u64, d: f64) -> StateSpace {
    let mut next = test_rng(seed);
    let a = random_stable_a(order, &mut next);
    let b: Vec<f64> = (0..order).map(|_| next()).collect();
    let c: Vec<f64> = (0..order).map(|_| next()).collect();
    StateSpace::siso(&a, &b, &c, d, None).unwrap()
}

/// Random stable MIMO plants for the crate's unit tests (as [`random_stable_plant`]; D uniform
/// in [−1, 1] when `feedthrough`, else zero).
#[cfg(test)]
pub(crate) fn random_stable_mimo(
    order: usize,
    inputs: usize,
    outputs: usize,
    seed: u64,
    feedthrough: bool,
) -> StateSpace {
    let mut next = test_rng(seed);
    let a = random_stable_a(order, &mut next);
    let b: Vec<f64> = (0..order * inputs).map(|_| next()).collect();
    let c: Vec<f64> = (0..outputs * order).map(|_| next()).collect();
    let d: Vec<f64> = (0..outputs * inputs).map(|_| if feedthrough { next() } else { 0.0 }).collect();
    StateSpace::new(&a, &b, &c, &d, inputs, None).unwrap()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn second_order() -> StateSpace {
        StateSpace::siso(&[0.9, 0.1, -0.2, 0.8], &[0.0, 1.0], &[1.0, 0.0], 0.0, Some(0.01)).unwrap()
    }

    #[test]
    fn relative_degree_follows_eq_6() {
        assert_eq!(second_order().relative_degree().unwrap(), 2); // CB = 0, CAB = 0.1
        let direct = StateSpace::siso(&[0.5], &[1.0], &[1.0], 2.0, None).unwrap();
        assert_eq!(direct.relative_degree().unwrap(), 0);
        let zero = StateSpace::siso(&[0.5, 0.0, 0.0, 0.5], &[1.0, 0.0], &[0.0, 1.0], 0.0, None).unwrap();
        assert!(matches!(zero.relative_degree(), Err(Error::Argument { .. })));
    }

    #[test]
    fn mimo_relative_degree_is_the_least_responding_lag() {
        // Input 1 reaches output 1 after one step, input 2 reaches output 2 after two.
        let a = [0.5, 0.0, 0.0, 0.0, 0.3, 1.0, 0.0, 0.0, 0.2];
        let b = [1.0, 0.0, 0.0, 0.0, 0.0, 1.0];
        let c = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0];
        let p = StateSpace::new(&a, &b, &c, &[0.0; 4], 2, None).unwrap();
        assert_eq!((p.inputs(), p.outputs()), (2, 2));
        assert_eq!(p.relative_degree().unwrap(), 1);
        let g = p.markov_parameters(2).unwrap();
        assert_eq!(&g[..4], &[1.0, 0.0, 0.0, 0.0]); // g_1 = C B: output 2 does not respond yet
        assert_eq!(&g[4..], &[0.5, 0.0, 0.0, 1.0]); // g_2 = C A B
    }

    #[test]
    fn markov_parameters_are_c_a_power_b() {
        let p = second_order();
        let g = p.markov_parameters(4).unwrap();
        // g_2 = C A B, g_3 = C A² B, ...
        let (a, b, c, _) = p.matrices();
        for (k, gk) in g.iter().enumerate() {
            let expected = (c * a.pow((k + 1) as u32) * b)[(0, 0)];
            assert!((gk - expected).abs() < 1e-15, "{k}: {gk} vs {expected}");
        }
        let mimo = random_stable_mimo(3, 2, 3, 7, true);
        let g = mimo.markov_parameters(5).unwrap();
        let (a, b, c, d) = mimo.matrices();
        for k in 0..5 {
            let expected = if k == 0 { d.clone() } else { c * a.pow((k - 1) as u32) * b };
            for (x, y) in g[k * 6..(k + 1) * 6].iter().zip(row_major(&expected)) {
                assert!((x - y).abs() < 1e-14, "{k}: {x} vs {y}");
            }
        }
    }

    #[test]
    fn zoh_of_integrator_is_exact() {
        let p = StateSpace::from_continuous(&[0.0], &[1.0], &[1.0], &[0.0], 1, 0.5).unwrap();
        let (a, b, _, _) = p.matrices();
        assert!((a[(0, 0)] - 1.0).abs() < 1e-15);
        assert!((b[(0, 0)] - 0.5).abs() < 1e-15);
        // Two integrators side by side, two inputs: Bd = dt·I.
        let p =
            StateSpace::from_continuous(&[0.0; 4], &[1.0, 0.0, 0.0, 1.0], &[1.0, 0.0], &[0.0, 0.0], 2, 0.5).unwrap();
        assert_eq!(row_major(p.matrices().1), vec![0.5, 0.0, 0.0, 0.5]);
    }

    #[test]
    fn absurd_sampling_times_are_refused_not_looped_on() {
        // The fuzzer's case: A·dt ≈ 1e169 made the exponential spin.
        let err = StateSpace::from_continuous(
            &[-3e-294, 1.4e46, -1.7e306, 1e-309],
            &[-1.6e-293, -5.8e303],
            &[1.0, 0.0],
            &[0.0],
            1,
            1.3e-137,
        )
        .unwrap_err();
        assert!(err.to_string().starts_with("dt:"), "{err}");
        let err = StateSpace::from_continuous(&[-1.0], &[1.0], &[1.0], &[0.0], 1, 1e300).unwrap_err();
        assert!(err.to_string().starts_with("dt:"), "{err}");
    }

    #[test]
    fn bad_input_is_named() {
        let err = StateSpace::siso(&[1.0], &[1.0, 2.0], &[1.0, 1.0], 0.0, None).unwrap_err();
        assert!(err.to_string().starts_with("B:"), "{err}");
        let err = StateSpace::siso(&[1.0, 2.0], &[1.0], &[1.0], 0.0, None).unwrap_err();
        assert!(err.to_string().starts_with("A:"), "{err}");
        let err = StateSpace::siso(&[f64::NAN], &[1.0], &[1.0], 0.0, None).unwrap_err();
        assert!(err.to_string().starts_with("A:"), "{err}");
        let err = StateSpace::siso(&[1.0], &[1.0], &[1.0], 0.0, Some(0.0)).unwrap_err();
        assert!(err.to_string().starts_with("dt:"), "{err}");
        let err = StateSpace::new(&[1.0], &[1.0, 2.0], &[1.0, 1.0], &[0.0], 2, None).unwrap_err();
        assert!(err.to_string().starts_with("D:") && err.to_string().contains("2×2"), "{err}");
        let err = StateSpace::new(&[1.0, 0.0, 0.0, 1.0], &[1.0, 2.0], &[1.0, 1.0, 1.0], &[0.0], 1, None).unwrap_err();
        assert!(err.to_string().starts_with("C:"), "{err}");
    }
}
