//! The filtered learning update (F1), U_{j+1} = Q (U_j + L E_j), its shorthands, and the lifted
//! maps (F2) that decide its convergence.
//!
//! The shorthands, each a choice of L in (F1) with Q optional:
//!
//! * **P-type** (Arimoto, Kawamura & Miyazaki, "Bettering operation of robots by learning",
//!   J. Robotic Systems 1(2), 1984): L(z) = k_p, advanced by `lead`:
//!   u_{j+1}(t) = u_j(t) + k_p e_j(t + lead).
//! * **PD-type**, the law of the MathWorks Simulink Control Design "Iterative Learning Control"
//!   block (model-free configuration, R2024b documentation):
//!   u_{k+1}(t) = Q(q)(u_k(t) + γ_p e_k(t+1) + γ_d (e_k(t+1) − e_k(t))). Here
//!
//!   ```text
//!   u_{j+1}(t) = u_j(t) + k_p E_j(t + lead) + k_d (E_j(t + lead) − E_j(t + lead − 1)),    (P1)
//!   L(z) = k_p + k_d (1 − z⁻¹) = ((k_p + k_d) z − k_d) / z,   advanced by `lead`,
//!   ```
//!
//!   with E_j(−1) = 0 (the filter's zero initial state) and, by (L2), the last `lead` samples of
//!   L E_j zero. In the crate E_j(t) is already the error at y(t + l) (eq. 12), so the block's
//!   e_k(t+1) for its relative-degree-one plant is E_j(t) here: the block's law is (P1) with
//!   lead = 0, and its e_k(0) = r(0) − y_k(0), zero when each trial starts on the reference,
//!   is the E_j(−1) = 0 above.
//! * **Inverse-model**: L = γ G⁻¹ ([`super::inverse`]).
//! * **Fixed-step gradient**: L = β Gᵀ ([`super::gradient`]).
//!
//! The maps of (F2): with the model Y = G U + d and Q a lifted filter,
//! U_{j+1} = Q (I − L G) U_j + Q L (r − d), so the inputs converge monotonically in the 2-norm
//! when ‖Q (I − L G)‖₂ < 1 ([`InputMap`]; Bristow et al. 2006, and Norrlöf & Gunnarsson,
//! "Time and frequency domain convergence properties in iterative learning control",
//! Int. J. Control 75(14), 2002). Without Q the error obeys E_{j+1} = (I − G L) E_j exactly
//! ([`ErrorMap`]).

use crate::error::{all_finite, ensure_len, Error, Result};
use crate::lifted::{LiftedOperator, LinearOperator};
use crate::plant::{Inputs, LiftedRealization};

use super::filter::{BackwardChecked, Filter, FilterMode, FilterOperator, Identity, Pass, Step};
use super::gradient::{Adjoint, Scaled};
use super::inverse::InverseModel;

/// The L(z) of the PD-type law (P1) as transfer-function coefficients in descending powers of
/// z: L(z) = ((k_p + k_d) z − k_d) / z. Errors name `kp` or `kd` when not finite.
pub fn pd_coefficients(kp: f64, kd: f64) -> Result<([f64; 2], [f64; 2])> {
    crate::error::ensure_finite("kp", &[kp])?;
    crate::error::ensure_finite("kd", &[kd])?;
    Ok(([kp + kd, -kd], [1.0, 0.0]))
}

/// (F1) over a horizon of N samples: a learning operator L (any [`LinearOperator`]) and an
/// optional Q filter. A step allocates nothing.
///
/// When L is a filter or γ G⁻¹ (both recursions forward in time) and Q is causal or the
/// zero-phase Fᵀ F of (L3), a step is fused: one forward pass runs L, adds U_j and runs Q's
/// forward recursion sample by sample, and (zero-phase) one backward pass runs Fᵀ in place and
/// checks the result — the same arithmetic in the same order as the separate passes (the
/// generic route, kept for any other L or Q), so the iterates are bit for bit the same.
pub struct FilteredUpdate {
    l: Box<dyn LinearOperator>,
    q: Option<FilterOperator>,
    /// L as a recursion the fused step can run (filter or inverse laws).
    stepped: Option<Stepped>,
}

/// A learning operator whose recursion runs sample by sample, forward in time.
#[derive(Debug, Clone)]
enum Stepped {
    /// A filter advanced by `lead` samples (L2).
    Filter { filter: Filter, lead: usize },
    /// γ G⁻¹ (I1).
    Inverse { model: InverseModel, gain: f64 },
}

/// `factor ·` a stepper: the γ of the inverse law, as [`Scaled`] applies it (after the recursion).
struct ScaledStep<S> {
    inner: S,
    factor: f64,
}

impl<S: Step> Step for ScaledStep<S> {
    #[inline(always)]
    fn step(&mut self, x: f64) -> f64 {
        self.inner.step(x) * self.factor
    }
}

/// A pass handed a stepper scaled by `factor` ([`ScaledStep`]).
struct ScaledPass<P> {
    pass: P,
    factor: f64,
}

impl<P: Pass> Pass for ScaledPass<P> {
    fn run(self, stepper: impl Step) {
        self.pass.run(ScaledStep { inner: stepper, factor: self.factor });
    }
}

/// The forward pass of a fused step: `out(t) = Q_f(u(t) + (L e)(t))`, L advanced by `lead`
/// (L2: the last `lead` samples of L e are 0) and Q_f the causal filter `q` (the identity when
/// `None`); `finite` says whether every `out(t)` is finite. [`Pass::run`] takes L's stepper.
struct UpdateForward<'b> {
    e: &'b [f64],
    u: &'b [f64],
    out: &'b mut [f64],
    lead: usize,
    q: Option<&'b Filter>,
    finite: &'b mut bool,
}

impl UpdateForward<'_> {
    /// The loop with both steppers: the arithmetic of L's pass ([`FilterMode::Lead`]), the
    /// `+= u` and Q's forward pass, in their order, one sample at a time.
    #[inline(always)]
    fn run_with(self, mut l: impl Step, mut q: impl Step) {
        let (e, u, k) = (self.e, self.u, self.lead);
        let len = e.len();
        let mut finite = true;
        for &v in &e[..k.min(len)] {
            l.step(v);
        }
        for i in k..len {
            let v = q.step(l.step(e[i]) + u[i - k]);
            self.out[i - k] = v;
            finite &= v.is_finite();
        }
        let tail = len - k.min(len);
        for (out, &ut) in self.out[tail..len].iter_mut().zip(&u[tail..len]) {
            let v = q.step(0.0 + ut);
            *out = v;
            finite &= v.is_finite();
        }
        *self.finite = finite;
    }
}

/// [`UpdateForward`] holding L's stepper, run with Q's.
struct WithLearning<'b, S> {
    update: UpdateForward<'b>,
    l: S,
}

impl<S: Step> Pass for WithLearning<'_, S> {
    fn run(self, q: impl Step) {
        self.update.run_with(self.l, q);
    }
}

/// The forward-only step pulled one entry at a time: `consumer` gets `input(t)` = entry t of
/// `u + L e` through the causal `q` (or none), valid when called once for each t in increasing
/// order — the same stepper calls in the same order as [`UpdateForward`], so the same values.
struct UpdatePulled<'b> {
    e: &'b [f64],
    u: &'b [f64],
    lead: usize,
    q: Option<&'b Filter>,
    // A consumer that pulls the input (the plant's recursion): a named alias would have to fix
    // the inner closure's lifetimes, which the callers' closures leave higher-ranked.
    #[allow(clippy::type_complexity)]
    consumer: &'b mut dyn FnMut(&mut dyn FnMut(usize) -> f64),
}

impl UpdatePulled<'_> {
    #[inline(always)]
    fn run_with(self, mut l: impl Step, mut q: impl Step) {
        let (e, u, k) = (self.e, self.u, self.lead);
        let len = e.len();
        for &v in &e[..k.min(len)] {
            l.step(v);
        }
        let mut input = |t: usize| {
            let lv = if t + k < len { l.step(e[t + k]) } else { 0.0 };
            q.step(lv + u[t])
        };
        (self.consumer)(&mut input);
    }
}

struct PulledWithLearning<'b, S> {
    update: UpdatePulled<'b>,
    l: S,
}

impl<S: Step> Pass for PulledWithLearning<'_, S> {
    fn run(self, q: impl Step) {
        self.update.run_with(self.l, q);
    }
}

impl Pass for UpdatePulled<'_> {
    fn run(self, l: impl Step) {
        match self.q {
            None => self.run_with(l, Identity),
            Some(q) => q.dispatch(PulledWithLearning { update: self, l }),
        }
    }
}

impl Pass for UpdateForward<'_> {
    fn run(self, l: impl Step) {
        match self.q {
            None => self.run_with(l, Identity),
            Some(q) => q.dispatch(WithLearning { update: self, l }),
        }
    }
}

/// The Q filter of the shorthands in `q_mode` (causal `Lead(0)`, or zero-phase in either
/// order), over `dim` samples.
pub fn q_operator(q: Option<Filter>, q_mode: FilterMode, dim: usize) -> Result<Option<FilterOperator>> {
    q.map(|f| FilterOperator::new(f, q_mode, dim)).transpose()
}

impl FilteredUpdate {
    /// (F1) from its parts; `q` must have L's dimension.
    pub fn new(l: Box<dyn LinearOperator>, q: Option<FilterOperator>) -> Result<Self> {
        if let Some(q) = &q {
            if q.cols() != l.cols() || l.rows() != l.cols() {
                return Err(Error::argument(
                    "Q",
                    format!("acts on {} samples but L on {}; both need the horizon N", q.cols(), l.cols()),
                ));
            }
        }
        Ok(FilteredUpdate { l, q, stepped: None })
    }

    /// The filter law: L a filter advanced by `lead` samples (L2), Q in `q_mode`.
    pub fn filtered(l: Filter, lead: usize, q: Option<Filter>, q_mode: FilterMode, dim: usize) -> Result<Self> {
        let stepped = Stepped::Filter { filter: l.clone(), lead };
        let l = FilterOperator::new(l, FilterMode::Lead(lead), dim)?;
        Ok(FilteredUpdate { stepped: Some(stepped), ..FilteredUpdate::new(Box::new(l), q_operator(q, q_mode, dim)?)? })
    }

    /// P-type: L(z) = k_p, advanced by `lead`.
    pub fn p_type(kp: f64, lead: usize, q: Option<Filter>, q_mode: FilterMode, dim: usize) -> Result<Self> {
        FilteredUpdate::filtered(Filter::gain("kp", kp)?, lead, q, q_mode, dim)
    }

    /// PD-type (P1): L(z) = ((k_p + k_d) z − k_d) / z, advanced by `lead`.
    pub fn pd_type(kp: f64, kd: f64, lead: usize, q: Option<Filter>, q_mode: FilterMode, dim: usize) -> Result<Self> {
        let (num, den) = pd_coefficients(kp, kd)?;
        let l = Filter::transfer_function("kd", &num, &den)?;
        FilteredUpdate::filtered(l, lead, q, q_mode, dim)
    }

    /// Inverse-model ILC (I1): L = γ G⁻¹ (refuses a non-minimum-phase model, naming `model`).
    pub fn inverse_model(
        model: &LiftedRealization,
        gain: f64,
        q: Option<Filter>,
        q_mode: FilterMode,
        dim: usize,
    ) -> Result<Self> {
        let l = Scaled::positive("gain", gain, InverseModel::new(model, dim)?)?;
        let stepped = Stepped::Inverse { model: l.inner().clone(), gain };
        Ok(FilteredUpdate { stepped: Some(stepped), ..FilteredUpdate::new(Box::new(l), q_operator(q, q_mode, dim)?)? })
    }

    /// Fixed-step gradient ILC (G1): L = β Gᵀ through the model's `apply_transpose`.
    pub fn gradient(model: LiftedOperator, step: f64, q: Option<Filter>, q_mode: FilterMode) -> Result<Self> {
        let dim = model.cols();
        let l = Scaled::positive("step", step, Adjoint(model))?;
        FilteredUpdate::new(Box::new(l), q_operator(q, q_mode, dim)?)
    }

    /// The horizon N.
    pub fn dim(&self) -> usize {
        self.l.cols()
    }

    /// The learning operator L.
    pub fn learning(&self) -> &dyn LinearOperator {
        self.l.as_ref()
    }

    /// The Q filter, if any.
    pub fn q(&self) -> Option<&FilterOperator> {
        self.q.as_ref()
    }

    /// `next = Q (u + L e)` (F1). Errors name `u`, `e` or `next` on a wrong length, and are
    /// [`Error::Numerical`] when the result is not finite.
    pub fn step(&self, u: &[f64], e: &[f64], next: &mut [f64]) -> Result<()> {
        let n = self.dim();
        ensure_len("u", u, n)?;
        ensure_len("e", e, n)?;
        ensure_len("next", next, n)?;
        let finite = match self.fused_step(u, e, next) {
            Some(finite) => finite,
            None => {
                self.l.apply(e, next);
                next.iter_mut().zip(u).for_each(|(v, ui)| *v += ui);
                if let Some(q) = &self.q {
                    q.apply_in_place(next);
                }
                all_finite(next)
            }
        };
        if finite {
            Ok(())
        } else {
            Err(Error::Numerical("the learning update overflowed to a non-finite input".into()))
        }
    }

    /// Whether [`Self::chunked_step`] applies: L = γ G⁻¹.
    pub(crate) fn chunks(&self) -> bool {
        matches!(self.stepped, Some(Stepped::Inverse { .. }))
    }

    /// (I1) with G⁻¹ by the chunked recursion ([`InverseModel::solve_chunked`]) when
    /// [`Self::chunks`]: next = Q (G⁻¹ e · γ + u), the fused step's formula sample by sample
    /// and Q after it, chunked too where it can be ([`FilterOperator::apply_into`], through
    /// `scratch`, N entries), within rounding of the fused step; `Some(every entry finite)`,
    /// `None` (nothing written) otherwise.
    pub(crate) fn chunked_step(&self, u: &[f64], e: &[f64], next: &mut [f64], scratch: &mut [f64]) -> Option<bool> {
        let Some(Stepped::Inverse { model, gain }) = &self.stepped else { return None };
        assert!(u.len() == next.len() && e.len() == next.len() && scratch.len() == next.len());
        match &self.q {
            None => model.solve_chunked(e, |i: usize, v: f64| next[i] = v * gain + u[i]),
            Some(q) => {
                model.solve_chunked(e, |i: usize, v: f64| scratch[i] = v * gain + u[i]);
                q.apply_into(scratch, next, true);
            }
        }
        Some(all_finite(next))
    }

    /// L's stepper and lead, Q's forward filter (`None`: no Q) and whether a backward pass
    /// follows (zero-phase Q), when the step can be fused; `None` otherwise.
    #[allow(clippy::type_complexity)]
    fn fusable(&self) -> Option<(&Stepped, usize, Option<&Filter>, bool)> {
        let stepped = self.stepped.as_ref()?;
        let (q_forward, zero_phase) = match &self.q {
            None => (None, false),
            Some(q) => match q.mode() {
                FilterMode::Lead(0) => (Some(q.filter()), false),
                FilterMode::ZeroPhase => (Some(q.filter()), true),
                FilterMode::Lead(_) | FilterMode::ZeroPhaseReversed => return None,
            },
        };
        let lead = match stepped {
            Stepped::Filter { lead, .. } => *lead,
            Stepped::Inverse { .. } => 0,
        };
        Some((stepped, lead, q_forward, zero_phase))
    }

    /// True when a step is one forward pass (L a filter or γ G⁻¹, Q none or causal), so that
    /// [`Self::stream`] can run it inside another forward recursion.
    pub fn streams(&self) -> bool {
        self.fusable().is_some_and(|(_, _, _, zero_phase)| !zero_phase)
    }

    /// What computes the streamed inputs ([`Self::streams`]): the inverse model's recursion
    /// has the model's order, a filter L is short.
    pub(crate) fn streamed_inputs(&self) -> Inputs {
        match self.stepped {
            Some(Stepped::Inverse { .. }) => Inputs::Recursive,
            _ => Inputs::Cheap,
        }
    }

    /// A forward-only step ([`Self::streams`]) pulled entry by entry: `consumer` is handed
    /// `input(t)` = entry t of Q (u + L e), which it must call once for each t in increasing
    /// order (as [`crate::plant::LiftedRealization::stream`] calls its input) — the arithmetic of
    /// [`Self::step`], value for value. Returns false (consumer not called) when the step does
    /// not stream. Lengths are the caller's to check.
    #[allow(clippy::type_complexity)] // the consumer's type, as in `UpdatePulled`
    pub fn stream(&self, u: &[f64], e: &[f64], consumer: &mut dyn FnMut(&mut dyn FnMut(usize) -> f64)) -> bool {
        let Some((stepped, lead, q, false)) = self.fusable() else { return false };
        let pulled = UpdatePulled { e, u, lead, q, consumer };
        match stepped {
            Stepped::Filter { filter, .. } => filter.dispatch(pulled),
            Stepped::Inverse { model, gain } => model.dispatch(ScaledPass { pass: pulled, factor: *gain }),
        }
        true
    }

    /// The fused step (struct docs) when L and Q allow it: `Some(every entry finite)`, with
    /// `next` written; `None` otherwise (nothing written).
    fn fused_step(&self, u: &[f64], e: &[f64], next: &mut [f64]) -> Option<bool> {
        let (stepped, lead, q_forward, zero_phase) = self.fusable()?;
        let mut finite = true;
        let forward = UpdateForward { e, u, out: &mut *next, lead, q: q_forward, finite: &mut finite };
        match stepped {
            Stepped::Filter { filter, .. } => filter.dispatch(forward),
            Stepped::Inverse { model, gain } => model.dispatch(ScaledPass { pass: forward, factor: *gain }),
        }
        if let (true, Some(q)) = (zero_phase, q_forward) {
            // (L3): Fᵀ of the forward pass's F x, in place, checked on the way.
            q.dispatch(BackwardChecked(next, &mut finite));
        }
        Some(finite)
    }

    /// M = Q (I − L G) of (F2) for the model `g`, as an operator.
    pub fn input_map<'a>(&'a self, g: &'a dyn LinearOperator) -> Result<InputMap<'a>> {
        self.check_model(g)?;
        Ok(InputMap { g, l: self.l.as_ref(), q: self.q.as_ref() })
    }

    /// I − G L of (F2), the exact error map when there is no Q; refused with a Q, whose error
    /// recursion does not close (use [`FilteredUpdate::input_map`]).
    pub fn error_map<'a>(&'a self, g: &'a dyn LinearOperator) -> Result<ErrorMap<'a>> {
        self.check_model(g)?;
        if self.q.is_some() {
            return Err(Error::argument(
                "Q",
                "with a Q filter the error of trial j+1 is not a function of E_j alone; analyse the input \
                 map Q (I − L G) instead",
            ));
        }
        Ok(ErrorMap { g, l: self.l.as_ref() })
    }

    fn check_model(&self, g: &dyn LinearOperator) -> Result<()> {
        if (g.rows(), g.cols()) == (self.dim(), self.dim()) {
            Ok(())
        } else {
            Err(Error::argument("model", format!("has N = {}, but the law was built for N = {}", g.cols(), self.dim())))
        }
    }
}

/// x ↦ Q (x − L G x) and its transpose z ↦ (I − Gᵀ Lᵀ) Qᵀ z. Each product allocates two
/// N-vectors of scratch.
pub struct InputMap<'a> {
    g: &'a dyn LinearOperator,
    l: &'a dyn LinearOperator,
    q: Option<&'a FilterOperator>,
}

impl LinearOperator for InputMap<'_> {
    fn rows(&self) -> usize {
        self.g.rows()
    }
    fn cols(&self) -> usize {
        self.g.cols()
    }
    fn apply(&self, x: &[f64], y: &mut [f64]) {
        let mut gx = vec![0.0; x.len()];
        self.g.apply(x, &mut gx);
        self.l.apply(&gx, y);
        y.iter_mut().zip(x).for_each(|(v, xi)| *v = xi - *v);
        if let Some(q) = self.q {
            q.apply_in_place(y);
        }
    }
    fn apply_transpose(&self, z: &[f64], y: &mut [f64]) {
        let mut w = z.to_vec();
        if let Some(q) = self.q {
            q.apply_transpose_in_place(&mut w);
        }
        let mut ltw = vec![0.0; z.len()];
        self.l.apply_transpose(&w, &mut ltw);
        self.g.apply_transpose(&ltw, y);
        y.iter_mut().zip(&w).for_each(|(v, wi)| *v = wi - *v);
    }
}

/// e ↦ e − G L e and its transpose z ↦ z − Lᵀ Gᵀ z. Each product allocates one N-vector.
pub struct ErrorMap<'a> {
    g: &'a dyn LinearOperator,
    l: &'a dyn LinearOperator,
}

impl LinearOperator for ErrorMap<'_> {
    fn rows(&self) -> usize {
        self.g.rows()
    }
    fn cols(&self) -> usize {
        self.g.cols()
    }
    fn apply(&self, e: &[f64], y: &mut [f64]) {
        let mut le = vec![0.0; e.len()];
        self.l.apply(e, &mut le);
        self.g.apply(&le, y);
        y.iter_mut().zip(e).for_each(|(v, ei)| *v = ei - *v);
    }
    fn apply_transpose(&self, z: &[f64], y: &mut [f64]) {
        let mut gtz = vec![0.0; z.len()];
        self.g.apply_transpose(z, &mut gtz);
        self.l.apply_transpose(&gtz, y);
        y.iter_mut().zip(z).for_each(|(v, zi)| *v = zi - *v);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::filters::filter::tests::{assert_close, random_filter};
    use crate::filters::inverse::tests::plant_from_tf;
    use crate::plant::random_stable_plant;
    use faer::Mat;
    use rand::rngs::StdRng;
    use rand::{Rng, SeedableRng};

    fn mv(m: &Mat<f64>, x: &[f64]) -> Vec<f64> {
        (0..m.nrows()).map(|i| (0..m.ncols()).map(|j| m[(i, j)] * x[j]).sum()).collect()
    }

    fn mtv(m: &Mat<f64>, x: &[f64]) -> Vec<f64> {
        (0..m.ncols()).map(|j| (0..m.nrows()).map(|i| m[(i, j)] * x[i]).sum()).collect()
    }

    #[test]
    fn filtered_step_is_the_dense_formula() {
        let mut rng = StdRng::seed_from_u64(2015);
        for trial in 0..60 {
            let n = rng.random_range(2..50usize);
            let (ln, ld) = random_filter(&mut rng);
            let (qn, qd) = random_filter(&mut rng);
            let lead = rng.random_range(0..n);
            let q = (trial % 3 != 0).then(|| Filter::transfer_function("Q", &qn, &qd).unwrap());
            let zero_phase = trial % 2 == 0;
            let lf = Filter::transfer_function("L", &ln, &ld).unwrap();
            let qmode = if zero_phase { FilterMode::ZeroPhase } else { FilterMode::Lead(0) };
            let law = FilteredUpdate::filtered(lf.clone(), lead, q.clone(), qmode, n).unwrap();
            let l_dense = FilterOperator::new(lf, FilterMode::Lead(lead), n).unwrap().to_dense().unwrap();
            let u: Vec<f64> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
            let e: Vec<f64> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
            let le = mv(&l_dense, &e);
            let inner: Vec<f64> = u.iter().zip(&le).map(|(a, b)| a + b).collect();
            let want = match &q {
                None => inner,
                Some(qf) => mv(&FilterOperator::new(qf.clone(), qmode, n).unwrap().to_dense().unwrap(), &inner),
            };
            let mut next = vec![0.0; n];
            law.step(&u, &e, &mut next).unwrap();
            assert_close(&next, &want, 1e-12, &format!("trial {trial}"));
        }
    }

    #[test]
    fn streamed_and_fused_steps_equal_the_separate_passes_bit_for_bit() {
        // The fused step and the pulled stream against the generic route (L, + u, Q, check)
        // of the same operators, for filters of every order kernel, leads, each Q mode and
        // the inverse law.
        let mut rng = StdRng::seed_from_u64(4242);
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        for trial in 0..80 {
            let n = rng.random_range(1..60usize);
            let (ln, ld) = random_filter(&mut rng);
            let (qn, qd) = random_filter(&mut rng);
            let q = (trial % 4 != 0).then(|| Filter::transfer_function("Q", &qn, &qd).unwrap());
            let qmode = [FilterMode::Lead(0), FilterMode::ZeroPhase, FilterMode::ZeroPhaseReversed][trial % 3];
            let q_op = || q_operator(q.clone(), qmode, n).unwrap();
            let (law, generic) = if trial % 5 == 4 {
                let realization = plant_from_tf(&[1.0, -0.4], &[1.0, -0.9, 0.2]).lifted_realization().unwrap();
                let inverse = Scaled::positive("gain", 0.8, InverseModel::new(&realization, n).unwrap()).unwrap();
                let law = FilteredUpdate::inverse_model(&realization, 0.8, q.clone(), qmode, n).unwrap();
                (law, FilteredUpdate::new(Box::new(inverse), q_op()).unwrap())
            } else {
                let (lf, lead) = (Filter::transfer_function("L", &ln, &ld).unwrap(), rng.random_range(0..n));
                let l = FilterOperator::new(lf.clone(), FilterMode::Lead(lead), n).unwrap();
                let law = FilteredUpdate::filtered(lf, lead, q.clone(), qmode, n).unwrap();
                (law, FilteredUpdate::new(Box::new(l), q_op()).unwrap())
            };
            let u: Vec<f64> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
            let e: Vec<f64> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
            let (mut want, mut got) = (vec![0.0; n], vec![0.0; n]);
            generic.step(&u, &e, &mut want).unwrap();
            law.step(&u, &e, &mut got).unwrap();
            assert_eq!(bits(&got), bits(&want), "fused, trial {trial}");
            let mut pulled = Vec::new();
            let streamed = law.stream(&u, &e, &mut |input| pulled = (0..n).map(&mut *input).collect());
            assert_eq!(streamed, law.streams(), "trial {trial}");
            if streamed {
                assert_eq!(bits(&pulled), bits(&want), "streamed, trial {trial}");
            }
        }
    }

    #[test]
    fn pd_type_is_the_mathworks_formula() {
        let (kp, kd, n) = (0.7, 0.3, 12);
        let e: Vec<f64> = (0..n).map(|i| ((i * 37) % 11) as f64 - 5.0).collect();
        let u: Vec<f64> = (0..n).map(|i| 0.1 * i as f64).collect();
        for lead in [0, 1, 3] {
            let law = FilteredUpdate::pd_type(kp, kd, lead, None, FilterMode::Lead(0), n).unwrap();
            let mut next = vec![0.0; n];
            law.step(&u, &e, &mut next).unwrap();
            let at = |t: isize| if t >= 0 && (t as usize) < n { e[t as usize] } else { 0.0 };
            for t in 0..n {
                let s = (t + lead) as isize;
                let want = if t + lead < n { u[t] + kp * at(s) + kd * (at(s) - at(s - 1)) } else { u[t] };
                assert!((next[t] - want).abs() < 1e-14, "lead {lead} t {t}: {} vs {want}", next[t]);
            }
        }
        let p = FilteredUpdate::p_type(0.5, 1, None, FilterMode::Lead(0), 4).unwrap();
        let mut next = vec![0.0; 4];
        p.step(&[1.0; 4], &[2.0, 4.0, 6.0, 8.0], &mut next).unwrap();
        assert_eq!(next, vec![3.0, 4.0, 5.0, 1.0]);
    }

    #[test]
    fn inverse_and_gradient_updates_are_their_formulas() {
        let plant = plant_from_tf(&[1.0, -0.4], &[1.0, -0.9, 0.2]);
        let n = 40;
        let g = LiftedOperator::from_plant(&plant, n).unwrap();
        let gd = g.to_dense().unwrap();
        let u: Vec<f64> = (0..n).map(|i| (0.2 * i as f64).sin()).collect();
        let e: Vec<f64> = (0..n).map(|i| (0.13 * i as f64).cos()).collect();
        let mut next = vec![0.0; n];
        // Inverse: G (next − u) = γ e.
        let inv =
            FilteredUpdate::inverse_model(&plant.lifted_realization().unwrap(), 0.8, None, FilterMode::Lead(0), n)
                .unwrap();
        inv.step(&u, &e, &mut next).unwrap();
        let du: Vec<f64> = next.iter().zip(&u).map(|(a, b)| a - b).collect();
        let ge: Vec<f64> = e.iter().map(|v| 0.8 * v).collect();
        assert_close(&mv(&gd, &du), &ge, 1e-12, "γ G⁻¹");
        // Gradient: next = u + β Gᵀ e.
        let grad =
            FilteredUpdate::gradient(LiftedOperator::from_plant(&plant, n).unwrap(), 0.3, None, FilterMode::Lead(0))
                .unwrap();
        grad.step(&u, &e, &mut next).unwrap();
        let want: Vec<f64> = u.iter().zip(mtv(&gd, &e)).map(|(a, b)| a + 0.3 * b).collect();
        assert_close(&next, &want, 1e-12, "β Gᵀ");
        // With the exact model the inverse law contracts the error by (1 − γ).
        let map = inv.error_map(&g).unwrap();
        let mut y = vec![0.0; n];
        map.apply(&e, &mut y);
        assert_close(&y, &e.iter().map(|v| 0.2 * v).collect::<Vec<_>>(), 1e-12, "(1 − γ) E");
    }

    #[test]
    fn convergence_maps_match_their_dense_products() {
        let mut rng = StdRng::seed_from_u64(77);
        for trial in 0..30 {
            let n = rng.random_range(2..40usize);
            let plant = random_stable_plant(rng.random_range(1..5), trial, 0.0);
            let g = LiftedOperator::from_plant(&plant, n).unwrap();
            let gd = g.to_dense().unwrap();
            let (ln, ld) = random_filter(&mut rng);
            let (qn, qd) = random_filter(&mut rng);
            let lead = rng.random_range(0..n);
            let lf = Filter::transfer_function("L", &ln, &ld).unwrap();
            let ldn = FilterOperator::new(lf.clone(), FilterMode::Lead(lead), n).unwrap().to_dense().unwrap();
            let zero_phase = trial % 2 == 1;
            let qf = Filter::transfer_function("Q", &qn, &qd).unwrap();
            let qmode = if zero_phase { FilterMode::ZeroPhase } else { FilterMode::Lead(0) };
            let qdn = FilterOperator::new(qf.clone(), qmode, n).unwrap().to_dense().unwrap();
            let with_q = FilteredUpdate::filtered(lf.clone(), lead, Some(qf), qmode, n).unwrap();
            let without_q = FilteredUpdate::filtered(lf, lead, None, FilterMode::Lead(0), n).unwrap();
            let lg = &ldn * &gd;
            let eye = Mat::<f64>::identity(n, n);
            let m_dense = &qdn * &(&eye - &lg);
            let e_dense = &eye - &(&gd * &ldn);
            let x: Vec<f64> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
            let mut y = vec![0.0; n];
            let m = with_q.input_map(&g).unwrap();
            m.apply(&x, &mut y);
            assert_close(&y, &mv(&m_dense, &x), 1e-12, "Q (I − L G)");
            m.apply_transpose(&x, &mut y);
            assert_close(&y, &mtv(&m_dense, &x), 1e-12, "(Q (I − L G))ᵀ");
            let em = without_q.error_map(&g).unwrap();
            em.apply(&x, &mut y);
            assert_close(&y, &mv(&e_dense, &x), 1e-12, "I − G L");
            em.apply_transpose(&x, &mut y);
            assert_close(&y, &mtv(&e_dense, &x), 1e-12, "(I − G L)ᵀ");
            assert!(with_q.error_map(&g).err().unwrap().to_string().starts_with("Q:"));
        }
    }

    #[test]
    fn bad_arguments_are_named() {
        let msg = |r: Result<FilteredUpdate>| r.err().unwrap().to_string();
        assert!(msg(FilteredUpdate::p_type(1.0, 5, None, FilterMode::Lead(0), 5)).starts_with("lead:"));
        assert!(msg(FilteredUpdate::p_type(f64::NAN, 0, None, FilterMode::Lead(0), 5)).starts_with("kp:"));
        assert!(msg(FilteredUpdate::pd_type(1.0, f64::INFINITY, 0, None, FilterMode::Lead(0), 5)).starts_with("kd:"));
        let plant = plant_from_tf(&[1.0, -0.4], &[1.0, -0.9, 0.2]);
        let r = plant.lifted_realization().unwrap();
        assert!(msg(FilteredUpdate::inverse_model(&r, 0.0, None, FilterMode::Lead(0), 5)).starts_with("gain:"));
        let nmp = plant_from_tf(&[1.0, -2.0], &[1.0, -0.9, 0.2]).lifted_realization().unwrap();
        assert!(msg(FilteredUpdate::inverse_model(&nmp, 1.0, None, FilterMode::Lead(0), 5)).starts_with("model:"));
        let g = || LiftedOperator::from_plant(&plant, 5).unwrap();
        assert!(msg(FilteredUpdate::gradient(g(), -1.0, None, FilterMode::Lead(0))).starts_with("step:"));
        let q = FilterOperator::new(Filter::gain("Q", 1.0).unwrap(), FilterMode::ZeroPhase, 6).unwrap();
        assert!(msg(FilteredUpdate::new(Box::new(g()), Some(q))).starts_with("Q:"));
        let law = FilteredUpdate::p_type(1.0, 0, None, FilterMode::Lead(0), 5).unwrap();
        let mut next = vec![0.0; 5];
        assert!(law.step(&[0.0; 4], &[0.0; 5], &mut next).unwrap_err().to_string().starts_with("u:"));
        assert!(law.step(&[0.0; 5], &[0.0; 6], &mut next).unwrap_err().to_string().starts_with("e:"));
        let big = LiftedOperator::from_plant(&plant, 6).unwrap();
        assert!(law.input_map(&big).err().unwrap().to_string().starts_with("model:"));
        let overflow = law.step(&[f64::MAX; 5], &[f64::MAX; 5], &mut next).unwrap_err();
        assert!(matches!(overflow, Error::Numerical(_)));
    }
}
