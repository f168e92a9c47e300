//! The lane kernel: one block of samples of the fused trial (B1)–(B5) of [`super`] for
//! [`LANES`] runs at once, compiled for AVX-512 and AVX2 with run-time dispatch and as plain
//! code (the fallback). Every lane performs, with the same IEEE operations in the same order, the
//! arithmetic of the single-run path ([`crate::laws::updated_input`], [`crate::plant::dot`],
//! [`crate::plant::flush_tiny`], the sensor of [`crate::trials`]): those very functions are
//! called per lane, so the SIMD and the scalar builds give the same bits (Rust never contracts
//! a·b + c into a fused multiply-add).

use super::LANES;
use crate::laws::updated_input;
use crate::norm_optimal::SisoSweeps;
use crate::plant::{dot, flush_tiny, reals, SisoMatrices};

/// One f64 per lane.
pub(super) type Lanes = [f64; LANES];

/// L time-invariant single-input single-output realisations of order K (A, B, C_l, D_l of
/// [`crate::plant::LiftedRealization`]), coefficient-major, lane-minor.
#[derive(Debug, Clone, Copy)]
pub(super) struct Coefficients<const K: usize> {
    pub(super) a: [[Lanes; K]; K],
    pub(super) b: [Lanes; K],
    pub(super) c: [Lanes; K],
    pub(super) d: Lanes,
}

impl<const K: usize> Default for Coefficients<K> {
    fn default() -> Self {
        Coefficients { a: [[[0.0; LANES]; K]; K], b: [[0.0; LANES]; K], c: [[0.0; LANES]; K], d: [0.0; LANES] }
    }
}

impl<const K: usize> Coefficients<K> {
    /// Lane `lane` set to A (row-major K×K), B (K), C_l (K) and D_l; zeros for an idle lane.
    pub(super) fn set(&mut self, lane: usize, matrices: Option<SisoMatrices<'_>>) {
        let (a, b, c, d) = matrices.unwrap_or((&[0.0; 16][..K * K], &[0.0; 4][..K], &[0.0; 4][..K], 0.0));
        for r in 0..K {
            for k in 0..K {
                self.a[r][k][lane] = a[r * K + k];
            }
            self.b[r][lane] = b[r];
            self.c[r][lane] = c[r];
        }
        self.d[lane] = d;
    }
}

/// The per-trial constants of a block: β_{j+1} of each lane, the input box, the run-in length
/// (T1 of [`crate::trials`]).
#[derive(Debug, Clone, Copy)]
pub(super) struct TrialConstants {
    pub(super) beta: Lanes,
    pub(super) limit: Option<f64>,
    pub(super) skip: usize,
}

/// The carried state of a trial between blocks: the plants' states s(i), the norm-optimal
/// forward sweep's states (zero for the adaptive law) and the sums of e² over the run-in and
/// over the command samples.
#[derive(Debug, Clone, Copy)]
pub(super) struct Carry<const K: usize> {
    pub(super) state: [Lanes; K],
    pub(super) sweep: [Lanes; K],
    pub(super) head: Lanes,
    pub(super) sum: Lanes,
}

impl<const K: usize> Default for Carry<K> {
    fn default() -> Self {
        Carry { state: [[0.0; LANES]; K], sweep: [[0.0; LANES]; K], head: [0.0; LANES], sum: [0.0; LANES] }
    }
}

/// Samples `first … first + r.len()` of a trial for every lane; `u` and `e` (U_j and E_j on
/// entry, U_{j+1} and E_{j+1} on return), `d` and `r` are the block's samples, `noise` (when
/// given) the block's noise, lane-major with row stride `stride` (lane l's sample t at
/// `l·stride + t`).
pub(super) struct BlockSignals<'a> {
    pub(super) first: usize,
    pub(super) r: &'a [f64],
    pub(super) d: &'a [Lanes],
    pub(super) noise: Option<(&'a [f64], usize)>,
    pub(super) u: &'a mut [Lanes],
    pub(super) e: &'a mut [Lanes],
}

/// The adaptive law's block (B1)–(B5) for order `K` ≤ 4, in the widest SIMD the machine has.
#[multiversion::multiversion(targets("x86_64+avx512f+avx512dq+avx512vl", "x86_64+avx2"))]
pub(super) fn block_dyn<'s>(
    c: &CoefficientsAny,
    constants: &TrialConstants,
    carry: &mut CarryAny,
    signals: BlockSignals<'s>,
) {
    let axpy = Axpy(&constants.beta);
    match (c, carry) {
        (CoefficientsAny::K1(c), CarryAny::K1(s)) => block::<1>(c, constants, s, signals, &axpy),
        (CoefficientsAny::K2(c), CarryAny::K2(s)) => block::<2>(c, constants, s, signals, &axpy),
        (CoefficientsAny::K3(c), CarryAny::K3(s)) => block::<3>(c, constants, s, signals, &axpy),
        (CoefficientsAny::K4(c), CarryAny::K4(s)) => block::<4>(c, constants, s, signals, &axpy),
        _ => panic!("block_dyn: the coefficients and the carried state differ in order"),
    }
}

/// The norm-optimal law's block: (B1') of [`super`] (the forward sweep from `f`, the backward
/// sweep's f of every sample) and (B2)–(B5), for order `K` ≤ 4, in the widest SIMD the machine
/// has.
#[multiversion::multiversion(targets("x86_64+avx512f+avx512dq+avx512vl", "x86_64+avx2"))]
pub(super) fn norm_optimal_block_dyn<'s, 'w>(
    c: &CoefficientsAny,
    sweeps: &SweepsAny<'w>,
    f: &[Lanes],
    constants: &TrialConstants,
    carry: &mut CarryAny,
    signals: BlockSignals<'s>,
) {
    match (c, sweeps, carry) {
        (CoefficientsAny::K1(c), SweepsAny::K1(w), CarryAny::K1(s)) => block(c, constants, s, signals, &Pulled(w, f)),
        (CoefficientsAny::K2(c), SweepsAny::K2(w), CarryAny::K2(s)) => block(c, constants, s, signals, &Pulled(w, f)),
        (CoefficientsAny::K3(c), SweepsAny::K3(w), CarryAny::K3(s)) => block(c, constants, s, signals, &Pulled(w, f)),
        (CoefficientsAny::K4(c), SweepsAny::K4(w), CarryAny::K4(s)) => block(c, constants, s, signals, &Pulled(w, f)),
        _ => panic!("norm_optimal_block_dyn: the coefficients, the sweeps and the carried state differ in order"),
    }
}

/// The norm-optimal backward sweep (B0) of [`super`] of every lane over the whole horizon:
/// f(i) from U_j(i) = `u[i]` and E_j(i) = `e[i]`, i = N−1 … 0, in the widest SIMD the machine has.
#[multiversion::multiversion(targets("x86_64+avx512f+avx512dq+avx512vl", "x86_64+avx2"))]
pub(super) fn backward_dyn<'w>(sweeps: &SweepsAny<'w>, u: &[Lanes], e: &[Lanes], f: &mut [Lanes]) {
    match sweeps {
        SweepsAny::K1(w) => backward(w, u, e, f),
        SweepsAny::K2(w) => backward(w, u, e, f),
        SweepsAny::K3(w) => backward(w, u, e, f),
        SweepsAny::K4(w) => backward(w, u, e, f),
    }
}

/// [`backward_dyn`] for order K: each lane runs [`SisoSweeps::backward`], the single run's step.
#[inline(always)]
fn backward<const K: usize>(sweeps: &SisoSweeps<'_, K>, u: &[Lanes], e: &[Lanes], f: &mut [Lanes]) {
    assert!(u.len() == f.len() && e.len() == f.len());
    let mut costate = [[0.0; LANES]; K];
    for (i, ((fi, ui), ei)) in f.iter_mut().zip(u).zip(e).enumerate().rev() {
        *fi = sweeps.backward(&sweeps.step(i), i, &mut costate, *ei, *ui);
    }
}

/// The norm-optimal sweeps of a batch, of the model's order.
#[derive(Clone, Copy)]
pub(super) enum SweepsAny<'a> {
    K1(SisoSweeps<'a, 1>),
    K2(SisoSweeps<'a, 2>),
    K3(SisoSweeps<'a, 3>),
    K4(SisoSweeps<'a, 4>),
}

impl<'a> SweepsAny<'a> {
    /// `update`'s sweeps when its model is SISO, time-invariant, of order 1 … 4.
    pub(super) fn new(update: &'a crate::norm_optimal::NormOptimalUpdate) -> Option<Self> {
        match update.realization().order() {
            1 => SisoSweeps::new(update).map(SweepsAny::K1),
            2 => SisoSweeps::new(update).map(SweepsAny::K2),
            3 => SisoSweeps::new(update).map(SweepsAny::K3),
            4 => SisoSweeps::new(update).map(SweepsAny::K4),
            _ => None,
        }
    }
}

/// (B1) of each lane: U_{j+1}(i) from U_j(i), E_j(i) and the box, as [`block`] asks for it
/// (sample i, in increasing i; `sweep` the law's own carried state).
trait NextInput<const K: usize> {
    fn next(&self, i: usize, u: &Lanes, e: &Lanes, limit: Option<f64>, sweep: &mut [Lanes; K]) -> Lanes;
}

/// The adaptive law's U_j + β_{j+1} E_j (eq. 8), β of each lane.
struct Axpy<'a>(&'a Lanes);

impl<const K: usize> NextInput<K> for Axpy<'_> {
    #[inline(always)]
    fn next(&self, _: usize, u: &Lanes, e: &Lanes, limit: Option<f64>, _: &mut [Lanes; K]) -> Lanes {
        lanes(|l| updated_input(u[l], self.0[l], e[l], limit))
    }
}

/// The norm-optimal U_j + Δ (N9, N10), Δ from the forward sweep of the f of every sample, then
/// the box: the single run's pulled forward sweep and its clamp, lane by lane.
struct Pulled<'a, 'w, const K: usize>(&'a SisoSweeps<'w, K>, &'a [Lanes]);

impl<const K: usize> NextInput<K> for Pulled<'_, '_, K> {
    #[inline(always)]
    fn next(&self, i: usize, u: &Lanes, _: &Lanes, limit: Option<f64>, sweep: &mut [Lanes; K]) -> Lanes {
        let Pulled(sweeps, f) = *self;
        let delta = sweeps.forward(&sweeps.step(i), sweep, f[i]);
        lanes(|l| {
            let v = u[l] + delta[l];
            limit.map_or(v, |m| v.clamp(-m, m))
        })
    }
}

/// [`Coefficients`] of the orders the kernel is built for. One lives in each batch (never in a
/// collection), so its variants' sizes differ without cost.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, Copy)]
pub(super) enum CoefficientsAny {
    K1(Coefficients<1>),
    K2(Coefficients<2>),
    K3(Coefficients<3>),
    K4(Coefficients<4>),
}

/// [`Carry`] of the orders the kernel is built for.
#[derive(Debug, Clone, Copy)]
pub(super) enum CarryAny {
    K1(Carry<1>),
    K2(Carry<2>),
    K3(Carry<3>),
    K4(Carry<4>),
}

/// Applies `$body` to the `Coefficients<K>` inside `$any` (bound to `$c`).
macro_rules! with_order {
    ($any:expr, $c:ident => $body:expr) => {
        match $any {
            CoefficientsAny::K1($c) => $body,
            CoefficientsAny::K2($c) => $body,
            CoefficientsAny::K3($c) => $body,
            CoefficientsAny::K4($c) => $body,
        }
    };
}

impl CoefficientsAny {
    /// Zero coefficients of order `order` (1 … 4), or `None`.
    pub(super) fn zeros(order: usize) -> Option<Self> {
        Some(match order {
            1 => CoefficientsAny::K1(Coefficients::default()),
            2 => CoefficientsAny::K2(Coefficients::default()),
            3 => CoefficientsAny::K3(Coefficients::default()),
            4 => CoefficientsAny::K4(Coefficients::default()),
            _ => return None,
        })
    }

    /// [`Coefficients::set`].
    pub(super) fn set(&mut self, lane: usize, matrices: Option<SisoMatrices<'_>>) {
        with_order!(self, c => c.set(lane, matrices))
    }

    /// The zero state and sums of a trial's start, of this order.
    pub(super) fn start(&self) -> CarryAny {
        match self {
            CoefficientsAny::K1(_) => CarryAny::K1(Carry::default()),
            CoefficientsAny::K2(_) => CarryAny::K2(Carry::default()),
            CoefficientsAny::K3(_) => CarryAny::K3(Carry::default()),
            CoefficientsAny::K4(_) => CarryAny::K4(Carry::default()),
        }
    }
}

impl CarryAny {
    /// (‖E‖² over the whole horizon, ‖E‖²_cmd) of lane `lane` at the end of a trial, as the
    /// single-run sensor sums them: (head + sum, sum).
    pub(super) fn norms(&self, lane: usize) -> (f64, f64) {
        let (head, sum) = match self {
            CarryAny::K1(c) => (c.head[lane], c.sum[lane]),
            CarryAny::K2(c) => (c.head[lane], c.sum[lane]),
            CarryAny::K3(c) => (c.head[lane], c.sum[lane]),
            CarryAny::K4(c) => (c.head[lane], c.sum[lane]),
        };
        (head + sum, sum)
    }
}

/// One value per lane, `f(l)` for lane l (a loop over the lanes, which the compiler turns into
/// one vector instruction per operation).
#[inline(always)]
fn lanes(f: impl FnMut(usize) -> f64) -> Lanes {
    reals(f)
}

/// (B1)–(B5) of [`super`] over one block, lane by lane: exactly the single-run fused trial
/// (`measure_updated` of [`crate::trials`] through `forward_run` of
/// [`crate::plant::LiftedRealization`]). The input box and the noise are matched here, so that
/// each instance of [`samples`] sees them as constants (no branch inside the lanes).
#[inline(always)]
fn block<const K: usize>(
    c: &Coefficients<K>,
    constants: &TrialConstants,
    carry: &mut Carry<K>,
    signals: BlockSignals<'_>,
    input: &impl NextInput<K>,
) {
    let len = signals.r.len();
    assert!(signals.d.len() == len && signals.u.len() == len && signals.e.len() == len);
    if let Some((q, stride)) = signals.noise {
        assert!(stride >= len && q.len() >= (LANES - 1) * stride + len);
    }
    // The samples of the run-in (T1) among this block's.
    let split = constants.skip.saturating_sub(signals.first).min(len);
    match (constants.limit, signals.noise) {
        (None, None) => samples(c, input, None, None, split, carry, signals),
        (Some(m), None) => samples(c, input, Some(m), None, split, carry, signals),
        (None, Some(q)) => samples(c, input, None, Some(q), split, carry, signals),
        (Some(m), Some(q)) => samples(c, input, Some(m), Some(q), split, carry, signals),
    }
}

/// The samples of [`block`]: the first `split` in the run-in.
#[inline(always)]
fn samples<const K: usize>(
    c: &Coefficients<K>,
    input: &impl NextInput<K>,
    limit: Option<f64>,
    noise: Option<(&[f64], usize)>,
    split: usize,
    carry: &mut Carry<K>,
    signals: BlockSignals<'_>,
) {
    let BlockSignals { first, r, d, u, e, .. } = signals;
    let Carry { mut state, mut sweep, mut head, mut sum } = *carry;
    for t in 0..r.len() {
        // (B1) U_{j+1}(i) = clamp(U_j(i) + β E_j(i)) (or (B1') U_j(i) + Δ_i), in place.
        let ui = input.next(first + t, &u[t], &e[t], limit, &mut sweep);
        u[t] = ui;
        // (B2) G-part of the output, D_l u + C_l s.
        let g = lanes(|l| {
            let s: [f64; K] = reals(|k| state[k][l]);
            let cl: [f64; K] = reals(|k| c.c[k][l]);
            dot(&[c.d[l]], &[ui[l]]) + dot(&cl, &s)
        });
        // (B3) y = G u + d (+ Q), e = r − y, in place.
        let ri = r[t];
        let ei = lanes(|l| {
            let v = g[l] + d[t][l];
            let y = match noise {
                Some((q, stride)) => v + q[l * stride + t],
                None => v,
            };
            ri - y
        });
        e[t] = ei;
        // (B4) ‖E‖² over the run-in and over the command samples (T1).
        if t < split {
            head = lanes(|l| head[l] + ei[l] * ei[l]);
        } else {
            sum = lanes(|l| sum[l] + ei[l] * ei[l]);
        }
        // (B5) s(i+1) = flush(A s + B u).
        let mut next = [[0.0; LANES]; K];
        for (row, next) in next.iter_mut().enumerate() {
            *next = lanes(|l| {
                let s: [f64; K] = reals(|k| state[k][l]);
                let a: [f64; K] = reals(|k| c.a[row][k][l]);
                flush_tiny(dot(&a, &s) + dot(&[c.b[row][l]], &[ui[l]]))
            });
        }
        state = next;
    }
    *carry = Carry { state, sweep, head, sum };
}
